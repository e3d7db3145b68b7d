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

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from ..errors import MeteorError

__all__ = ["ScriptError", "Script", "Command", "ACTIONS", "MODES", "INTEGRATORS", "script_schema",
           "read_script", "parse_script", "MAX_TICKS", "MAX_SCRIPT_BYTES"]

#: blend modes of ``play``/``queue`` (see meteor_anim.play.blend)
MODES = ("freeze", "crossfade", "inertialize")
#: how character motion integrates gravity (meteor_anim.motion.rules.INTEGRATORS, which a test
#: keeps equal to this; the player's layer cannot import motion)
INTEGRATORS = ("exact", "game")
#: longest simulation a script may ask for (ticks), and largest script file read
MAX_TICKS = 1_000_000
MAX_SCRIPT_BYTES = 16 * 1024 * 1024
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
            "commands": {"type": "array", "items": {"type": "object", "oneOf": variants}},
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


def _best_error(errors: List[Any]) -> Any:
    """The most useful error: for a command matching no variant, the one of the variant
    named by the command's action key."""
    from jsonschema.exceptions import best_match
    err = best_match(errors)
    if err is not None and err.validator == "oneOf" and isinstance(err.instance, dict):
        keys = [k for k in err.instance if k in ACTIONS]
        if len(keys) == 1:
            idx = list(ACTIONS).index(keys[0])
            sub = [e for e in err.context if e.relative_schema_path and e.relative_schema_path[0] == idx]
            if sub:
                return _best_error(sub)
        elif not keys:
            return _Msg(list(err.absolute_path), f"needs one action: {', '.join(ACTIONS)}")
        else:
            return _Msg(list(err.absolute_path), f"has {len(keys)} actions ({', '.join(keys)}); give one per command")
    return err


@dataclass
class _Msg:
    absolute_path: List[Union[str, int]]
    message: str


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
    except (ValueError, RecursionError) as e:
        raise ScriptError(f"{where}: not valid JSON: {e}") from None
    return check_script(doc, where)


def check_script(doc: Any, where: str = "<script>") -> Script:
    """Validate a parsed JSON document against :func:`script_schema` and build the Script."""
    import jsonschema
    validator = jsonschema.Draft202012Validator(script_schema())
    errors = list(validator.iter_errors(doc))
    if errors:
        err = _best_error(errors)
        msg = err.message if len(err.message) <= 160 else err.message[:157] + "..."
        raise ScriptError(f"{where}: {_where(list(err.absolute_path))}: {msg}")
    dt, duration = float(doc["dt"]), float(doc["duration"])
    if duration / dt > MAX_TICKS:
        raise ScriptError(f"{where}: duration: {duration:g} s at dt {dt:g} s is {duration / dt:.0f} ticks; "
                          f"at most {MAX_TICKS} are allowed")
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
        raw = p.read_bytes()
    except OSError as e:
        raise ScriptError(f"{p}: cannot read: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ScriptError(f"{p}: byte {e.start}: not UTF-8 text") from None
    return parse_script(text, str(p))
