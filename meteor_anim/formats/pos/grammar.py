"""The ``.pos`` grammar as tables: value converters, the keys of every block with their
attribute and the game's spelling, column widths of the game's layout, and the limits."""
from __future__ import annotations

import math
import re
from typing import Callable, Dict, Tuple

from .._limits import MAX_ABS_FLOAT, MAX_INT

__all__ = ["MAX_FILE_BYTES", "MAX_DEPTH", "MAX_BONES"]


#: A .pos file is a few hundred KB; refuse anything absurdly larger before splitting it.
MAX_FILE_BYTES = 64 << 20
#: Deepest brace nesting accepted (real files nest 2 deep: pose -> block).
MAX_DEPTH = 64
#: Most bone names one Attack may list (real files list at most 6).
MAX_BONES = 1024


class _Bad(Exception):
    """A value did not convert; carries the reason (the line is added by the parser)."""


_INT_RE = re.compile(rb"[+-]?[0-9]+\Z")
_FLOAT_RE = re.compile(rb"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
_COLOR_RE = re.compile(rb"([0-9]{1,3}),([0-9]{1,3}),([0-9]{1,3})\Z")


def _int(tok: bytes) -> int:
    if not _INT_RE.match(tok):
        raise _Bad(f"expected an integer, found {_show(tok)}")
    if len(tok.lstrip(b"+-").lstrip(b"0")) > 10:
        raise _Bad(f"integer {_show(tok)} is out of range [{-MAX_INT}, {MAX_INT}]")
    v = int(tok)
    if not -MAX_INT <= v <= MAX_INT:
        raise _Bad(f"integer {_show(tok)} is out of range [{-MAX_INT}, {MAX_INT}]")
    return v


def _float(tok: bytes) -> float:
    if not _FLOAT_RE.match(tok) or len(tok) > 64:
        raise _Bad(f"expected a number, found {_show(tok)}")
    v = float(tok)
    if not math.isfinite(v) or abs(v) > MAX_ABS_FLOAT:
        raise _Bad(f"number {_show(tok)} is not a finite value within ±{MAX_ABS_FLOAT:g}")
    return v


def _text(tok: bytes) -> str:
    return tok.decode("latin-1")


def _color(tok: bytes) -> Tuple[int, int, int]:
    m = _COLOR_RE.match(tok)
    if not m:
        raise _Bad(f"expected a colour r,g,b, found {_show(tok)}")
    c = (int(m.group(1)), int(m.group(2)), int(m.group(3)))
    if max(c) > 255:
        raise _Bad(f"colour component out of range 0..255 in {_show(tok)}")
    return c


def _show(tok: bytes) -> str:
    s = tok[:40].decode("latin-1")
    return repr(s + ("..." if len(tok) > 40 else ""))


# canonical key -> (attribute, converter, default spelling)
_Spec = Dict[str, Tuple[str, Callable, str]]
_POSE_SPEC: _Spec = {
    "source": ("source", _int, "source"), "start": ("start", _int, "Start"),
    "end": ("end", _int, "End"), "loopstart": ("loop_start", _int, "LoopStart"),
    "loopend": ("loop_end", _int, "LoopEnd"), "effecttype": ("effect_type", _int, "EffectType"),
    "effectid": ("effect_id", _text, "EffectID"), "link": ("link", _int, "link"),
}
_BLEND_SPEC: _Spec = {"start": ("start", _int, "Start"), "end": ("end", _int, "End"),
                      "speed": ("speed", _float, "Speed")}
_ACTION_SPEC: _Spec = {"start": ("start", _int, "start"), "end": ("end", _int, "end"),
                       "speed": ("speed", _float, "speed")}
_ATTACK_SPEC: _Spec = {
    "start": ("start", _int, "Start"), "end": ("end", _int, "End"),
    "attacktype": ("attack_type", _int, "AttackType"),
    "checkfriend": ("check_friend", _int, "CheckFriend"),
    "defensevalue": ("defense_value", _float, "DefenseValue"),
    "defensemove": ("defense_move", _float, "DefenseMove"),
    "targetvalue": ("target_value", _float, "TargetValue"),
    "targetmove": ("target_move", _float, "TargetMove"),
    "targetpose": ("target_pose", _int, "TargetPose"),
    "targetposefront": ("target_pose_front", _int, "TargetPoseFront"),
    "targetposeback": ("target_pose_back", _int, "TargetPoseBack"),
    "targetposeleft": ("target_pose_left", _int, "TargetPoseLeft"),
    "targetposeright": ("target_pose_right", _int, "TargetPoseRight"),
}
_DRAG_SPEC: _Spec = {"start": ("start", _int, "Start"), "end": ("end", _int, "End"),
                     "time": ("time", _float, "Time"), "color": ("color", _color, "Color")}
_NEXT_SPEC: _Spec = {"start": ("start", _int, "start"), "end": ("end", _int, "end"),
                     "time": ("time", _float, "Time")}
# block keyword -> (kind, spec, default spelling)
_BLOCKS = {"blend": ("blend", _BLEND_SPEC, "Blend"), "action": ("action", _ACTION_SPEC, "Action"),
           "attack": ("attack", _ATTACK_SPEC, "Attack"), "drag": ("drag", _DRAG_SPEC, "Drag"),
           "nextpose": ("nextpose", _NEXT_SPEC, "NextPose")}
# attributes that name another pose: the game's files write them with 3 digits ("034")
_POSE_REFS = {"link", "target_pose", "target_pose_front", "target_pose_back",
              "target_pose_left", "target_pose_right"}
# key column widths of the game's layout, per block kind
_WIDTH = {"pose": 11, "blend": 6, "action": 6, "attack": 12, "drag": 7, "nextpose": 6}
_ATTACK_WIDE = {"defensevalue", "defensemove", "targetvalue", "targetmove", "targetpose",
                "targetposefront", "targetposeback", "targetposeleft", "targetposeright"}

_CAREFUL = re.compile(rb'"[^"]*"?|[{}]|[^\s{}"]+')
