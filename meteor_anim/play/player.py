"""One character playing moves the way the game does.

:class:`ActionPlayer` is a :class:`~meteor_anim.play.crowd.Crowd` of one with scalar
accessors: one implementation of every rule, so a crowd of N and N players give the same
poses and positions bit for bit (the crowd's batched tick is what makes many characters
cheap; see benchmarks/bench_player.py).
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from ..model.character import Character
from .crowd import Crowd
from .events import Event

__all__ = ["ActionPlayer"]


class ActionPlayer:
    """Plays a character's poses: :meth:`play`, :meth:`queue`, :meth:`update`.

    Keyword arguments are those of :class:`Crowd` (``poses``, ``idle``, ``fall``, ``mode``,
    ``loop``, ``mover``, ``turn_with_root``, ``table``, ``flags``, ``swallow``, ``replay``,
    ``root``).
    """

    def __init__(self, character: Character, **options: Any) -> None:
        self.crowd = Crowd(character, 1, **options)

    # commands ------------------------------------------------------------------------------
    def play(self, pose: int, blend: Optional[float] = None, mode: Optional[str] = None) -> None:
        """Start ``pose`` now (``blend=None``: the game's blend time, see :meth:`Crowd.play`)."""
        self.crowd.play(pose, None, blend, mode)

    def queue(self, pose: int, blend: Optional[float] = None, mode: Optional[str] = None) -> bool:
        """Ask for ``pose`` next, the game's way; False if the playing pose refused it."""
        return bool(self.crowd.queue(pose, None, blend, mode)[0])

    def accepts(self) -> str:
        """Why a queued move would be refused now (``"ok"`` when it would be taken):
        :data:`meteor_anim.model.input_gate.REASONS`."""
        from ..model.input_gate import REASONS
        return REASONS[int(self.crowd.accepts(0)[0])]

    def stun(self, seconds: float) -> None:
        """Stun the character for ``seconds`` (a hit's LockTime; see :meth:`Crowd.set_stun`)."""
        self.crowd.set_stun(seconds)

    def update(self, dt: float) -> List[Event]:
        """Advance by ``dt`` seconds; the events of the tick, in order."""
        self.crowd.update(dt)
        return self.crowd.events(0)

    def face(self, degrees: float) -> None:
        """Face ``degrees`` about +Z."""
        self.crowd.set_facing(degrees)

    def place(self, position: Sequence[float]) -> None:
        self.crowd.place(position)

    # state ---------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.crowd.time

    @property
    def pose(self) -> int:
        """``.pos`` id of the pose playing."""
        return int(self.crowd.pose_ids[0])

    @property
    def frame(self) -> int:
        """The game's current frame (the upper frame of the interval shown)."""
        return int(self.crowd.frame[0])

    @property
    def clock(self) -> float:
        """The pose's clock (seconds from its Start frame)."""
        return float(self.crowd.clock[0])

    @property
    def blending(self) -> bool:
        return bool(self.crowd.blending[0])

    @property
    def stunned(self) -> float:
        """Seconds of stun left (0 when none)."""
        return max(0.0, float(self.crowd.stun[0]))

    @property
    def position(self) -> np.ndarray:
        return self.crowd.position[0].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.crowd.velocity[0].copy()

    @property
    def facing_deg(self) -> float:
        return float(np.degrees(self.crowd.facing[0]))

    @property
    def on_ground(self) -> bool:
        return bool(self.crowd.on_ground[0])

    @on_ground.setter
    def on_ground(self, value: bool) -> None:
        self.crowd.on_ground[0] = bool(value)

    @property
    def local_rot(self) -> np.ndarray:
        """(N,4) shown local rotations (``d_base`` at rest)."""
        return self.crowd.local_rot[0]

    @property
    def local_trans(self) -> np.ndarray:
        return self.crowd.local_trans[0]

    @property
    def model_matrices(self) -> np.ndarray:
        """(N,4,4) model-space matrices of the shown pose."""
        return self.crowd.world_mat[0]

    @property
    def root_delta(self) -> np.ndarray:
        """The world move root motion asked for in the last tick."""
        return self.crowd.root_delta[0].copy()

    def state(self) -> Dict[str, Any]:
        return self.crowd.state(0)
