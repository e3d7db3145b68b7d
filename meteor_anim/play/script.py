"""The ``simulate`` script: a public JSON contract, read and checked here.

::

    {"dt": 0.0333, "duration": 3.0, "integrator": "exact",
     "start": {"position": [x, y, z], "facing_deg": 0},
     "commands": [{"t": 0, "play": 900, "blend": 0.1, "mode": "freeze"},
                  {"t": 0.5, "queue": 901},
                  {"t": 1.5, "face_deg": 90}]}

A command has a time ``t`` and exactly one action (a key of :data:`ACTIONS`); ``blend``
(seconds; the game's rule when absent) and ``mode`` go with ``play`` and ``queue``.  The
schema is JSON Schema (checked with the ``jsonschema`` package), strict about unknown keys
so a misspelt field is named instead of ignored; a bad script raises :class:`ScriptError`
with one line naming the file and the field (``S.json: commands[1].t: -1 is less than the
minimum of 0``).  ``jump`` (take-off speed, optional ``direction``: forward, back, left or
right for the game's horizontal jump speed), ``target`` (``[x, y, z]`` or null),
``wall_kick`` (``true``) and ``move`` (the stick for walking and running: forward, back, left,
right, ``[right, forward]`` or null; optional ``speed``) are character motion's;
:mod:`meteor_anim.motion.simulate` handles them, and reads ``integrator`` (optional:
``"exact"``, the default, integrates gravity exactly within a tick; ``"game"`` is the game's
per-frame order; see docs/motion.md).
"""
from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from ..errors import FormatError, MeteorError

__all__ = ["ScriptError", "Script", "Command", "ACTIONS", "MODES", "INTEGRATORS", "script_schema",
           "read_script", "parse_script", "MAX_TICKS", "MAX_SCRIPT_BYTES", "MAX_COMMANDS", "MAX_DEPTH"]

#: blend modes of ``play``/``queue`` (see meteor_anim.play.blend)
MODES = ("freeze", "crossfade", "inertialize")
#: how character motion integrates gravity (meteor_anim.motion.rules.INTEGRATORS, which a test
#: keeps equal to this; the player's layer cannot import motion)
INTEGRATORS = ("exact", "game")
#: longest simulation a script may ask for (ticks; 100,000 is 55 minutes at 30 ticks/s), and
#: the largest script file read.  Sized so the output stays bounded (issue 27): the tick
#: rows are kept and printed, ~270 bytes of JSON and ~6 KB of memory a tick (measured on the
#: sample character), so 100,000 ticks print ~27 MB; the old 1,000,000 ran 381 s, 286 MB
MAX_TICKS = 100_000
MAX_SCRIPT_BYTES = 16 * 1024 * 1024
#: most commands one script may hold (each is schema-checked: ~50 us; 100,000 take ~5 s)
MAX_COMMANDS = 100_000
#: limits of the numbers a script holds (game units, seconds)
MAX_COORD = 1.0e7
MAX_SECONDS = 86_400.0
MAX_POSE_ID = 100_000

_NUM = {"type": "number"}
_POSE = {"type": "integer", "minimum": 0, "maximum": MAX_POSE_ID}
_BLEND = {"type": "number", "minimum": 0, "maximum": 60}
_MODE = {"enum": list(MODES)}
_ANGLE = {"type": "number", "minimum": -36_000, "maximum": 36_000}
#: the character-motion actions (handled by meteor_anim.motion.simulate): a jump's take-off
#: speed (units/s, at most the game's speed cap), and a target point or null to drop it
_SPEED = {"type": "number", "minimum": 0, "maximum": 500}
_TARGET = {"oneOf": [{"type": "null"},
                     {"type": "array", "items": {"type": "number", "minimum": -MAX_COORD, "maximum": MAX_COORD},
                      "minItems": 3, "maxItems": 3}]}

#: the stick held for ground movement: a direction, (right, forward) in [-1, 1], or null
_MOVE = {"oneOf": [{"type": "null"}, {"enum": ["forward", "back", "left", "right"]},
                   {"type": "array", "items": {"type": "number", "minimum": -1, "maximum": 1},
                    "minItems": 2, "maxItems": 2}]}

#: action name -> (schema of its value, the other keys it allows beside ``t``)
ACTIONS: Dict[str, Tuple[Dict[str, Any], Dict[str, Dict[str, Any]]]] = {
    "play": (_POSE, {"blend": _BLEND, "mode": _MODE}),
    "queue": (_POSE, {"blend": _BLEND, "mode": _MODE}),
    "face_deg": (_ANGLE, {}),
    "jump": (_SPEED, {"direction": {"enum": ["forward", "back", "left", "right"]}}),
    "target": (_TARGET, {}),
    "wall_kick": ({"const": True}, {}),
    "move": (_MOVE, {"speed": {"type": "number", "minimum": 0, "maximum": 100_000}}),
}


class ScriptError(MeteorError, ValueError):
    """A simulate script is not valid JSON or does not follow the schema."""


def script_schema() -> Dict[str, Any]:
    """The JSON Schema of a script, built from :data:`ACTIONS`."""
    variants = []
    for name, (value, extra) in ACTIONS.items():
        props = {"t": {"type": "number", "minimum": 0, "maximum": MAX_SECONDS}, name: value, **extra}
        variants.append({"type": "object", "required": ["t", name], "properties": props,
                         "additionalProperties": False})
    vec3 = {"type": "array", "items": {"type": "number", "minimum": -MAX_COORD, "maximum": MAX_COORD},
            "minItems": 3, "maxItems": 3}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "type": "object",
        "required": ["dt", "duration"],
        "additionalProperties": False,
        "properties": {
            "dt": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
            "duration": {"type": "number", "minimum": 0, "maximum": MAX_SECONDS},
            "integrator": {"enum": list(INTEGRATORS)},
            "start": {"type": "object", "additionalProperties": False,
                      "properties": {"position": vec3, "facing_deg": _ANGLE}},
            "commands": {"type": "array", "maxItems": MAX_COMMANDS, "items": {"type": "object", "oneOf": variants}},
        },
    }


@dataclass(frozen=True)
class Command:
    """One scripted action at time ``t``: ``action`` is a key of :data:`ACTIONS`."""

    t: float
    action: str
    value: Any
    blend: Optional[float] = None
    mode: str = "freeze"
    extra: Dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Script:
    dt: float
    duration: float
    position: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    facing_deg: float = 0.0
    commands: Tuple[Command, ...] = ()
    integrator: str = "exact"

    @property
    def num_ticks(self) -> int:
        """Ticks ``0 .. duration/dt`` inclusive: tick i is at ``t = i * dt``."""
        return int(math.floor(self.duration / self.dt + 1e-9)) + 1


def _where(path: Sequence[Union[str, int]]) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "script"


def _no_constants(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def _no_duplicates(pairs: List[Tuple[str, Any]]) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"key {k!r} appears twice")
        out[k] = v
    return out


def parse_script(text: Union[str, bytes], where: str = "<script>") -> Script:
    """Check and read a script from JSON text; :class:`ScriptError` names ``where`` and the field."""
    try:
        doc = json.loads(text, parse_constant=_no_constants, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as e:
        raise ScriptError(f"{where}: line {e.lineno} column {e.colno}: not valid JSON: {e.msg}") from None
    except RecursionError:
        raise ScriptError(f"{where}: not valid JSON: nested too deeply") from None
    except ValueError as e:
        raise ScriptError(f"{where}: not valid JSON: {e}") from None
    return check_script(doc, where)


#: deepest nesting of arrays/objects a script may hold (a script needs 4: the document, the
#: command list, a command, a vector); deeper is refused before the schema check recurses
MAX_DEPTH = 32
#: estimated bytes of Python objects per byte of script JSON (measured: 7.8 MB of commands
#: -> ~190 MB after json.loads, ~24x), for the memory budget
SCRIPT_BYTES_FACTOR = 32
#: estimated bytes the simulation keeps per tick (its tick rows and the JSON of them;
#: measured ~6 KB on the sample character)
BYTES_PER_TICK = 8192


def _depth_problem(doc: Any) -> Optional[List[Union[str, int]]]:
    """The path to a value nested deeper than :data:`MAX_DEPTH`, or None (iterative: a deep
    document cannot exhaust the stack here; the path is worked out only for a failure)."""
    return _deep_path(doc) if _too_deep(doc, MAX_DEPTH) else None


def _deep_path(doc: Any) -> List[Union[str, int]]:
    path: List[Union[str, int]] = []
    value = doc
    while len(path) <= MAX_DEPTH:
        items = list(value.items()) if isinstance(value, dict) else list(enumerate(value)) \
            if isinstance(value, list) else []
        nested = [(k, v) for k, v in items if isinstance(v, (dict, list))]
        deep = [(k, v) for k, v in nested if _too_deep(v, MAX_DEPTH - len(path) - 1)]
        if not deep:
            break
        path.append(deep[0][0])
        value = deep[0][1]
    return path


def _too_deep(doc: Any, limit: int) -> bool:
    """Whether ``doc`` nests deeper than ``limit``."""
    stack: List[Tuple[Any, int]] = [(doc, 0)]
    while stack:
        value, depth = stack.pop()
        if depth > limit:
            return True
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)
    return False


@functools.lru_cache(maxsize=1)
def _validators() -> Tuple[Any, Dict[str, Any]]:
    """A validator of the script without its commands' contents, and one per action (a command
    is checked against the variant its action key names: one check, not seven)."""
    import jsonschema
    schema = script_schema()
    top = dict(schema, properties=dict(schema["properties"], commands={"type": "array", "maxItems": MAX_COMMANDS}))
    per_action = {}
    for i, variant in enumerate(schema["properties"]["commands"]["items"]["oneOf"]):
        per_action[list(ACTIONS)[i]] = jsonschema.Draft202012Validator(variant)
    return jsonschema.Draft202012Validator(top), per_action


def _first_error(validator: Any, doc: Any, prefix: Sequence[Union[str, int]] = ()) -> Optional[Tuple[str, str]]:
    """(where, message) of the best of the errors of ``doc``, or None.  Errors are collected
    for one value only (a command, or the top level): a file of 12,000 bad commands stops at
    the first one instead of ranking all of them."""
    from jsonschema.exceptions import best_match
    err = best_match(validator.iter_errors(doc))
    if err is None:
        return None
    if err.validator == "maxItems":     # the message would quote the whole list
        msg = f"holds {len(err.instance)} items; at most {err.validator_value} are allowed"
    else:
        msg = err.message if len(err.message) <= 160 else err.message[:157] + "..."
    return _where(list(prefix) + list(err.absolute_path)), msg


@functools.lru_cache(maxsize=1)
def _object_validator() -> Any:
    import jsonschema
    return jsonschema.Draft202012Validator({"type": "object"})


def check_script(doc: Any, where: str = "<script>") -> Script:
    """Validate a parsed JSON document against :func:`script_schema` and build the Script.

    Bounded in time and memory by the first error: the top level is checked, then each
    command against its own action's variant, and the first bad one is reported."""
    from .._budget import check as budget_check
    deep = _depth_problem(doc)
    if deep is not None:
        raise ScriptError(f"{where}: {_where(deep[:3])}...: nested more than {MAX_DEPTH} deep")
    top, per_action = _validators()
    found = _first_error(top, doc)
    if found is None:
        for i, c in enumerate(doc.get("commands", [])):
            if not isinstance(c, dict):
                found = _first_error(_object_validator(), c, ["commands", i])
                break
            keys = [k for k in c if k in ACTIONS]
            if not keys:
                found = (f"commands[{i}]", f"needs one action: {', '.join(ACTIONS)}")
            elif len(keys) > 1:
                found = (f"commands[{i}]", f"has {len(keys)} actions ({', '.join(keys)}); give one per command")
            else:
                found = _first_error(per_action[keys[0]], c, ["commands", i])
            if found is not None:
                break
    if found is not None:
        raise ScriptError(f"{where}: {found[0]}: {found[1]}")
    dt, duration = float(doc["dt"]), float(doc["duration"])
    if duration / dt > MAX_TICKS:
        raise ScriptError(f"{where}: duration: {duration:g} s at dt {dt:g} s is {duration / dt:.0f} ticks; "
                          f"at most {MAX_TICKS} are allowed")
    budget_check((duration / dt + 1) * BYTES_PER_TICK, f"{where}: {duration / dt + 1:.0f} ticks",
                 "duration or raise dt in the script")
    start = doc.get("start", {})
    pos = tuple(float(v) for v in start.get("position", (0.0, 0.0, 0.0)))
    cmds = []
    for c in doc.get("commands", []):
        action = next(k for k in c if k in ACTIONS)
        extra = {k: v for k, v in c.items() if k not in ("t", action, "blend", "mode")}
        cmds.append(Command(float(c["t"]), action, c[action],
                            None if c.get("blend") is None else float(c["blend"]), c.get("mode", "freeze"), extra))
    # a stable sort: commands at one time run in file order
    cmds.sort(key=lambda c: c.t)
    return Script(dt, duration, (pos[0], pos[1], pos[2]), float(start.get("facing_deg", 0.0)), tuple(cmds),
                  str(doc.get("integrator", "exact")))


def read_script(path: Union[str, "os.PathLike[str]"]) -> Script:
    """Read and check a script file (at most :data:`MAX_SCRIPT_BYTES`)."""
    p = Path(path)
    try:
        if not p.is_file():
            raise ScriptError(f"{p}: " + ("is a folder, not a file" if p.is_dir() else "file not found"))
        size = p.stat().st_size
        if size > MAX_SCRIPT_BYTES:
            raise ScriptError(f"{p}: {size} bytes; a script may have at most {MAX_SCRIPT_BYTES}")
        from .._budget import check as budget_check
        budget_check(size * SCRIPT_BYTES_FACTOR, f"{p}: a {size}-byte script", "the script's size")
        from ..formats.files import read_bytes
        raw = read_bytes(p, MAX_SCRIPT_BYTES)       # a regular file (a FIFO would block), size-bounded
    except FormatError as e:
        raise ScriptError(str(e)) from None
    except OSError as e:
        raise ScriptError(f"{p}: cannot read: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ScriptError(f"{p}: byte {e.start}: not UTF-8 text") from None
    return parse_script(text, str(p))
