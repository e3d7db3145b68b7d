"""Argument types and groups shared by the commands: one wording for every check.

Every numeric option is checked when the command line is parsed (finite, in range, the
range named in the message), so a bad value stops with argparse's one-line usage error
(exit 2) before any file is read.
"""
from __future__ import annotations

import argparse
import difflib
import math
import re
import sys
from pathlib import Path
from typing import Any, Callable, List, NoReturn, Optional, Sequence, Tuple

from ..errors import excerpt
from ..model.folder import LODS
from ..outputs.options import ALPHA_MODES, MAX_SCALE, MIN_SCALE, parse_pose_list
from ..play.modes import ROOT_MOTION_MODES

__all__ = ["number", "positive", "at_least_one", "pose_list", "CHARACTER", "PORT", "POSE_ID", "FRAME",
           "Parser", "needs", "excludes", "check_rules",
           "memory_size", "add_folder", "add_character", "add_lod", "add_poses", "add_root_motion", "add_alpha", "add_json",
           "weapon_spec", "add_weapon"]


def number(kind: type, lo: float, hi: float, what: str = "the value", *, lo_open: bool = False) -> Callable[[str], Any]:
    """An argparse type: a finite ``kind`` (int or float) in [lo, hi] (``lo_open``: lo itself
    excluded), the range named in the message.  The one numeric check of every command:
    NaN, inf, a huge or a negative value stop at parse time with one line and exit 2."""
    f = (lambda x: str(int(x))) if kind is int else (lambda x: f"{x:g}")
    span = f"greater than {f(lo)} and at most {f(hi)}" if lo_open else f"in {f(lo)}..{f(hi)}"
    noun = "a whole number" if kind is int else "a number"

    def parse(text: str) -> Any:
        shown = text if (text.isascii() and text.isprintable() and len(text) <= 40) else excerpt(text)
        t = text.strip()
        try:
            if "_" in t:          # int("1_0") == 10: not what anyone means on a command line
                raise ValueError
            v = kind(t)
        except (ValueError, OverflowError):
            raise argparse.ArgumentTypeError(f"{what} must be {noun} {span}, not {shown}") from None
        if not (math.isfinite(v) and (lo < v if lo_open else lo <= v) and v <= hi):
            raise argparse.ArgumentTypeError(f"{what} must be {span}, not {shown}")
        return v
    parse.__name__ = parse.__qualname__ = f"{kind.__name__}_in_range"
    return parse


def memory_size(text: str) -> int:
    """``--memory``: a size such as ``512M`` or ``4G`` (:func:`meteor_anim._budget.parse_size`)."""
    from .._budget import parse_size
    try:
        return parse_size(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"--memory: {e}") from None


#: Scales (metres or units per game unit): the game's unit is about a centimetre; 1e-6..1e6
#: keeps every position a normal float32 (``export --scale 1e-300`` wrote all zeros).
positive = number(float, MIN_SCALE, MAX_SCALE, "the scale")
#: Worker counts.
at_least_one = number(int, 1, 256, "the number of workers")
#: A character number, 0-9999 (the game's are 0..21; file names allow more digits).
CHARACTER = number(int, 0, 9999, "the character number")
#: A TCP port, 0-65535 (0: any free one).
PORT = number(int, 0, 65535, "the port")
#: A .pos pose id (a non-negative int32).
POSE_ID = number(int, 0, (1 << 31) - 1, "the pose id")
#: A raw .amb frame number (int32).
FRAME = number(int, 0, (1 << 31) - 1, "the frame number")


class LazyChoices(Sequence[str]):
    """``choices=`` for an option whose valid values live in a module that imports numpy:
    they are read on first use (when the option is parsed or its help shown), so building
    the parser for every command costs no import (``meteor-anim info FILE.pos`` starts
    without numpy)."""

    def __init__(self, load: Callable[[], Sequence[str]]) -> None:
        self._load = load
        self._values: Optional[Tuple[str, ...]] = None

    def _all(self) -> Tuple[str, ...]:
        if self._values is None:
            self._values = tuple(self._load())
        return self._values

    def __getitem__(self, i: Any) -> Any:
        return self._all()[i]

    def __len__(self) -> int:
        return len(self._all())

    def __contains__(self, value: object) -> bool:
        return value in self._all()


def _space_names() -> Sequence[str]:
    from ..spaces import SPACES
    return SPACES


#: the output spaces (``spaces.SPACES``), read when first needed
SPACE_CHOICES = LazyChoices(_space_names)


def did_you_mean(word: str, options: Sequence[str]) -> Optional[str]:
    """The option or command closest to a mistyped ``word`` (difflib's ratio >= 0.6), or None."""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return close[0] if close else None


_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)")


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error: ``meteor-anim render: error: argument --yaw: ...``
    (the usage block would make every mistake several lines; ``--help`` shows it), and a
    "did you mean" for a mistyped command, option or choice (``--formt`` -> ``--format``)."""

    _argv: Optional[List[str]] = None

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        self._argv = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def _command(self) -> Optional["Parser"]:
        """The sub-command's parser named on the command line, if any."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                for word in self._argv or ():
                    if word in action.choices:
                        sub = action.choices[word]
                        return sub if isinstance(sub, Parser) else None
        return None

    def _hint(self, line: str) -> Tuple[str, str]:
        """(a "did you mean" sentence or "", the prog to name) for an argparse message."""
        prog = self.prog
        m = _CHOICE.search(line)
        if m:
            options = [c.strip().strip("'\"") for c in m.group(2).split(",")]
            best = did_you_mean(m.group(1), options)
            return (f"; did you mean {best!r}?" if best else ""), prog
        if line.startswith("unrecognized arguments: "):
            owner = self._command() or self
            prog = owner.prog
            known = [o for a in owner._actions for o in a.option_strings if o.startswith("--")]
            pairs = []
            for word in line.split(": ", 1)[1].split():
                name = word.split("=", 1)[0]
                best = did_you_mean(name, known) if name.startswith("--") else None
                if best:
                    pairs.append((name, best))
            if len(pairs) == 1:
                return f"; did you mean {pairs[0][1]}?", prog
            if pairs:
                return "; did you mean " + ", ".join(f"{a} -> {b}" for a, b in pairs) + "?", prog
        return "", prog

    def error(self, message: str) -> NoReturn:
        line = message.splitlines()[0] if message else message
        # argparse says "argument --yaw: --yaw must be ..." when the check names its option
        line = re.sub(r"^argument (\S+): \1 ", r"\1 ", line)
        hint, prog = self._hint(line)
        self.exit(2, f"{prog}: error: {line}{hint} (see {prog} --help)\n")


Rule = Callable[[argparse.Namespace], Optional[str]]


def needs(option: str, *others: str, dest: Optional[str] = None) -> Rule:
    """``option`` (default None when absent) is given only together with one of ``others``
    (option strings; ``--x=v`` means --x with the value v)."""
    d = dest or option.lstrip("-").replace("-", "_")

    def rule(args: argparse.Namespace) -> Optional[str]:
        if getattr(args, d, None) is None or getattr(args, d) is False:
            return None
        for o in others:
            name, _, want = o.partition("=")
            v = getattr(args, name.lstrip("-").replace("-", "_"), None)
            if (str(v) == want) if want else (v is not None and v is not False):
                return None
        return f"{option} needs {' or '.join(others)}"
    return rule


def excludes(option: str, *others: str) -> Rule:
    """``option`` and any of ``others`` cannot be given together."""
    d = option.lstrip("-").replace("-", "_")

    def rule(args: argparse.Namespace) -> Optional[str]:
        if getattr(args, d, None) is None or getattr(args, d) is False:
            return None
        for o in others:
            v = getattr(args, o.lstrip("-").replace("-", "_"), None)
            if v is not None and v is not False:
                return f"{option} cannot be used with {o}"
        return None
    return rule


def check_rules(args: argparse.Namespace) -> Optional[str]:
    """The first broken rule of the command's ``rules`` default, as a message, or None."""
    for rule in getattr(args, "rules", ()) or ():
        msg = rule(args)
        if msg:
            return msg
    return None


def pose_list(text: str) -> List[int]:
    """``0,3,10-20`` as sorted pose ids (:func:`meteor_anim.outputs.parse_pose_list`)."""
    try:
        return parse_pose_list(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_folder(p: argparse.ArgumentParser, help: str = "game folder") -> None:
    p.add_argument("folder", type=Path, help=help)


def add_character(p: Any, *, required: bool = True, default: Optional[int] = None,
                  help: str = "character number") -> None:
    """``-c/--character N`` on a parser or a mutually exclusive group."""
    p.add_argument("-c", "--character", type=CHARACTER, required=required, default=default, metavar="N", help=help)


def add_lod(p: argparse.ArgumentParser, help: str = "mesh detail (default: the most detailed found)") -> None:
    p.add_argument("--lod", choices=LODS, default=None, help=help)


def add_poses(p: argparse.ArgumentParser, help: str = "pose ids like 0,3,10-20 (default: every playable pose)"
              ) -> None:
    p.add_argument("--poses", type=pose_list, default=None, metavar="LIST", help=help)


def add_root_motion(p: argparse.ArgumentParser, help: str = "d_base motion, as for export (default keep)") -> None:
    p.add_argument("--root-motion", choices=ROOT_MOTION_MODES, default="keep", help=help)


def add_alpha(p: argparse.ArgumentParser,
              help: str = "\"ALPHA\" materials: mask = alpha test at 0.5 (default), blend = glTF BLEND") -> None:
    p.add_argument("--alpha", choices=ALPHA_MODES, default="mask", help=help)


#: a weapon spec: default / none / a model name (w7_15, W8_0l) or item id (541, item:541)
_WEAPON_RE = re.compile(r"^(?:default|none|item:\d{1,6}|\d{1,6}|[A-Za-z0-9_.-]{1,64})$", re.IGNORECASE)


def weapon_spec(text: str) -> str:
    """An argparse type for ``--weapon``: checked for form at parse time (whether the
    folder holds it is checked when the folder is read)."""
    t = text.strip()
    if not _WEAPON_RE.match(t):
        raise argparse.ArgumentTypeError(
            f"--weapon {text!r}: expected default, none, a model name like w7_15 or an item id like 541")
    return t


def add_weapon(p: argparse.ArgumentParser, default: str = "default",
               help: str = "the weapon in the hands: default = the character's own (the remake's tables; none "
                           "when they give none), none = empty hands, or a model name (w7_15, any case; one "
                           "of a pair brings both hands) or weapon-item id (541)") -> None:
    p.add_argument("--weapon", type=weapon_spec, default=default, metavar="NAME|default|none", help=help)


def add_json(p: argparse.ArgumentParser, help: str = "print JSON for scripts") -> None:
    p.add_argument("--json", action="store_true", help=help)
