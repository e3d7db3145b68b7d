"""Timed events of the action player, as flat records.

A tick of a crowd emits few events (a pose starts, a window opens) among thousands of
characters, so they are collected as a structured array, one row per event: which
character, when (player seconds, exact to the clock's key times, not rounded to the tick),
what, and the pose it concerns.  :class:`Event` is the readable form of one row.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Sequence

import numpy as np

from ..model.input_gate import REASONS

__all__ = ["KINDS", "EVENT_DTYPE", "Event", "EventLog", "kind_code", "rows_for", "describe"]

#: event kinds, in the order they are listed when two happen at the same time
KINDS = (
    "attack_off", "next_pose_close", "drag_off",     # windows of the pose being left close first
    "pose_finished", "pose_started", "blend_done", "loop_wrapped",
    "attack_on", "next_pose_open", "drag_on",
    "queued", "queue_refused",
)
_CODE = {k: i for i, k in enumerate(KINDS)}

#: what a ``queued`` move waits for (its ``code``): a Blend segment, the end of an attack pose,
#: the end of another pose with NextPose (where the game swallows it)
_WAITS = (None, "blend", "end", "end_swallowed")

#: one event: character row, time (s), kind code, pose id, an argument (attack block index,
#: the pose a ``pose_started`` came from, the queued pose ...; -1 when none), a small code
#: (the blend mode of ``pose_started``) and a float (its blend seconds)
EVENT_DTYPE = np.dtype([("char", np.int32), ("t", np.float64), ("kind", np.int8), ("pose", np.int32),
                        ("arg", np.int32), ("code", np.int8), ("value", np.float64)])


def kind_code(kind: str) -> int:
    """Code of an event kind; ``ValueError`` listing the kinds for an unknown one."""
    try:
        return _CODE[kind]
    except KeyError:
        raise ValueError(f"unknown event kind {kind!r}; expected one of {', '.join(KINDS)}") from None


@dataclass(frozen=True)
class Event:
    """One event of one character: ``kind`` at ``t`` seconds, about ``pose``.

    ``info`` holds what the kind carries: ``pose_started``: ``from`` (previous pose or
    None), ``blend`` (s), ``mode``; ``attack_on``: ``attack`` (block index), ``bones``,
    ``attack_type`` and the block's values; ``queued``/``queue_refused``: ``queued`` (pose) and
    ``waits`` (``"blend"``, ``"end"``, ``"end_swallowed"``) / ``reason`` (model.input_gate.REASONS).
    """

    t: float
    kind: str
    pose: int
    info: Dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> Dict[str, Any]:
        """Plain JSON-ready form: ``{"t", "type", "pose", ...info}``."""
        return {"t": round(float(self.t), 6), "type": self.kind, "pose": int(self.pose), **self.info}


class EventLog:
    """Collects event rows during one update; :meth:`take` returns them in order.

    Order: by character, then time, then kind (``KINDS`` order), then emission order, so
    the same inputs always list the same events the same way."""

    def __init__(self) -> None:
        self._parts: List[np.ndarray] = []

    def add(self, kind: str, chars: np.ndarray, t: Any, pose: Any, arg: Any = -1, value: Any = 0.0,
            code: Any = 0) -> None:
        """Record ``kind`` for every row in ``chars`` (arrays broadcast against it)."""
        if not np.size(chars):
            return
        ch = np.asarray(chars, dtype=np.int64).reshape(-1)
        rec = np.empty(ch.size, EVENT_DTYPE)
        rec["char"] = ch          # field assignment broadcasts scalars and (M,) arrays alike
        rec["t"] = t
        rec["kind"] = _CODE[kind]
        rec["pose"] = pose
        rec["arg"] = arg
        rec["code"] = code
        rec["value"] = value
        self._parts.append(rec)

    def take(self) -> np.ndarray:
        """Every recorded row, sorted; the log is empty afterwards."""
        if not self._parts:
            return np.empty(0, EVENT_DTYPE)
        # joined as raw bytes (EVENT_DTYPE is packed): concatenating structured arrays
        # promotes their dtypes field by field, part by part, which costs more than the rows
        rec = (np.concatenate([p.view(np.uint8) for p in self._parts]).view(EVENT_DTYPE)
               if len(self._parts) > 1 else self._parts[0])
        self._parts = []
        order = np.lexsort((np.arange(len(rec)), rec["kind"], rec["t"], rec["char"]))
        return rec[order]


def rows_for(records: np.ndarray, char: int) -> np.ndarray:
    """The rows of one character (records sorted by :meth:`EventLog.take`)."""
    ch = records["char"]
    lo, hi = np.searchsorted(ch, char, "left"), np.searchsorted(ch, char, "right")
    return records[lo:hi]


def describe(records: np.ndarray, info: Callable[[str, int, int], Dict[str, Any]],
             modes: Sequence[str]) -> List[Event]:
    """:class:`Event` objects for rows; ``info(kind, pose, arg)`` adds a window's details
    (the crowd passes its pose table's lookup), ``modes[code]`` names a blend mode."""
    out: List[Event] = []
    for r in records:
        kind = KINDS[int(r["kind"])]
        pose, arg = int(r["pose"]), int(r["arg"])
        extra: Dict[str, Any]
        if kind == "pose_started":
            extra = {"from": None if arg < 0 else arg, "blend": round(float(r["value"]), 6),
                     "mode": modes[int(r["code"])]}
        elif kind == "pose_finished":
            extra = {"interrupted": bool(r["code"])}
        elif kind == "queued":
            extra = {"queued": arg, "waits": _WAITS[int(r["code"])] if 0 <= int(r["code"]) < len(_WAITS) else None}
        elif kind == "queue_refused":
            extra = {"queued": arg, "reason": REASONS[int(r["code"])] if 0 <= int(r["code"]) < len(REASONS) else None}
        else:
            extra = info(kind, pose, arg)
        out.append(Event(float(r["t"]), kind, pose, extra))
    return out
