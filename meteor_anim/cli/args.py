"""Argument types and groups shared by the commands: one wording for every check.

Every numeric option is checked when the command line is parsed (finite, in range, the
range named in the message), so a bad value stops with argparse's one-line usage error
(exit 2) before any file is read.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any, Callable, List, Optional

from ..model.folder import LODS
from ..outputs.options import ALPHA_MODES, parse_pose_list
from ..play.root_motion import ROOT_MOTION_MODES

__all__ = ["number", "positive", "at_least_one", "pose_list", "CHARACTER", "PORT", "add_folder", "add_character",
           "add_lod", "add_poses", "add_root_motion", "add_alpha", "add_json"]


def number(kind: type, lo: float, hi: float, what: str) -> Callable[[str], Any]:
    """An argparse type: a finite ``kind`` in [lo, hi], the range named in the message."""
    def parse(text: str) -> Any:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number in {lo:g}..{hi:g}, not {text!r}") from None
        if not (math.isfinite(v) and lo <= v <= hi):
            raise argparse.ArgumentTypeError(f"{what} must be in {lo:g}..{hi:g}, not {text}")
        return v
    return parse


def positive(text: str) -> float:
    """A finite number > 0 (scales)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive number, not {text}")
    return v


def at_least_one(text: str) -> int:
    """A whole number >= 1 (worker counts)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return v


def pose_list(text: str) -> List[int]:
    """``0,3,10-20`` as sorted pose ids (:func:`meteor_anim.outputs.parse_pose_list`)."""
    try:
        return parse_pose_list(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def CHARACTER(text: str) -> int:
    """A character number, 0-9999 (the game's are 0..21; file names allow more digits)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if not 0 <= n <= 9999:
        raise argparse.ArgumentTypeError(f"character number {n} is outside 0-9999")
    return n


def PORT(text: str) -> int:
    """A TCP port, 0-65535 (0: any free one)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= n <= 65535:
        raise argparse.ArgumentTypeError(f"port {n} is outside 0-65535")
    return n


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


def add_json(p: argparse.ArgumentParser, help: str = "print JSON for scripts") -> None:
    p.add_argument("--json", action="store_true", help=help)
