"""Which poses accept a move input, and why one is refused: the game's input gate.

The remake (``365082218/meteor_original_ios`` at fd705f38c) decides in
``Assets/Meteor/MeteorController.cs``: ``NetUpdate`` returns before any input while a stun
runs (``IsInStraight``, MC 1932), and ``AcceptInput`` (MC 257-325), asked by ``CheckPos``
before every move, answers by the playing pose's id first and only then by its NextPose
window.  The id rules are facts of that code, kept here in one table (:data:`POSE_GATE`):

=========================  ======  =====================================================
poses                      answer  MeteorController.AcceptInput
=========================  ======  =====================================================
218-225 (boomerang)        refuse  MC 262-264
40-88 (defence hit)        refuse  MC 266-268 (``DefenceHitStart``..``DefenceHitEnd``)
112-113 (struggle)         accept  MC 270-272 (after the stun, which MC 1932 gates)
90-121 otherwise (hurt)    refuse  MC 274-276 (``HitStart``..``HitEnd``)
0, 213 (idle, gun idle)    accept  MC 278-279
1-9, 400-404 (ready)       accept  MC 281-282 (``PoseStatus.IsReadyAction``, P 64-70)
151-160 (jumps)            accept  MC 284-285 (``PoseStatus.IsJumpAction``, P 60-62)
144, 150 (run)             accept  MC 287-288
176-179 (dash)             accept  MC 290-291
any other with NextPose    window  MC 293-308: ``Next.Start < current frame < Next.End``
24, 36 (weapon change)     refuse  MC 320-322 (reached only without NextPose)
any other                  accept  MC 309-324 (the game asks its key table,
                                   ``ActionInterrupt``; this library accepts: which keys
                                   lead to which move is issue 30's ``press``)
=========================  ======  =====================================================

:func:`gate` applies it to arrays (one row per character); the player's ``queue`` and the
controls' ``press`` call it, so the reasons agree.
"""
from __future__ import annotations

from typing import Tuple

import numpy as np

__all__ = ["ACCEPT", "REFUSE", "WINDOW", "POSE_GATE", "REASONS", "OK", "SHUT", "POSE_REFUSES", "STUNNED",
           "gate_kind", "gate"]

#: what a pose id answers before its NextPose window is looked at
ACCEPT, REFUSE, WINDOW = 0, 1, 2

#: (first id, last id, answer, MeteorController lines), checked in this order (first match wins)
POSE_GATE: Tuple[Tuple[int, int, int, str], ...] = (
    (218, 225, REFUSE, "MC 262-264"),
    (40, 88, REFUSE, "MC 266-268"),
    (112, 113, ACCEPT, "MC 270-272"),
    (90, 121, REFUSE, "MC 274-276"),
    (0, 0, ACCEPT, "MC 278-279"),
    (213, 213, ACCEPT, "MC 278-279"),
    (1, 9, ACCEPT, "MC 281-282, P 64-70"),
    (400, 404, ACCEPT, "MC 281-282, P 64-70"),
    (151, 160, ACCEPT, "MC 284-285, P 60-62"),
    (144, 144, ACCEPT, "MC 287-288"),
    (150, 150, ACCEPT, "MC 287-288"),
    (176, 179, ACCEPT, "MC 290-291"),
)
#: without NextPose these refuse (MC 320-322); with NextPose the window decides first
_NO_NEXT_REFUSE = (24, 36)

#: why :func:`gate` answers as it does (the ``code`` of a ``queue_refused`` event)
OK, SHUT, POSE_REFUSES, STUNNED = 0, 1, 2, 3
REASONS = ("ok", "window_shut", "pose_refuses", "stunned")


def gate_kind(pose_id: np.ndarray, has_next: np.ndarray) -> np.ndarray:
    """:data:`ACCEPT` / :data:`REFUSE` / :data:`WINDOW` per pose id (vectorised), from
    :data:`POSE_GATE` and whether the pose has a NextPose block."""
    p = np.asarray(pose_id, dtype=np.int64)
    out = np.where(np.asarray(has_next, bool), WINDOW, ACCEPT).astype(np.int8)
    out[~np.asarray(has_next, bool) & np.isin(p, _NO_NEXT_REFUSE)] = REFUSE
    done = np.zeros(p.shape, bool)
    for lo, hi, answer, _ in POSE_GATE:
        m = ~done & (p >= lo) & (p <= hi)
        out[m] = answer
        done |= m
    return out


def gate(kind: np.ndarray, frame: np.ndarray, next_start: np.ndarray, next_end: np.ndarray,
         stun: np.ndarray) -> np.ndarray:
    """Reason code per character (:data:`OK` when the move is taken): ``kind`` from
    :func:`gate_kind` for the playing pose, ``frame`` the game's current frame (the frame
    shown, MC 296), the NextPose ``Start``/``End`` frames, ``stun`` the seconds of stun left
    (> 0 refuses, MC 1932)."""
    k = np.asarray(kind)
    f = np.asarray(frame)
    shut = (k == WINDOW) & ~((np.asarray(next_start) < f) & (f < np.asarray(next_end)))
    out = np.where(k == REFUSE, POSE_REFUSES, np.where(shut, SHUT, OK))
    return np.where(np.asarray(stun) > 0.0, STUNNED, out).astype(np.int8)
