"""Where a character's root motion takes it: the seam between the player and the world.

Each tick the crowd hands its mover, for every character, the movement root motion asks
for (world space, native axes, game units) and gets back where the characters are, and
whether each stands on the ground and touches a wall.  The ground flag feeds the next
tick's loop exits and end-of-pose choices.  :class:`PlaneMover`, the default, is an endless
flat floor at ``z = height``: no gravity, no walls; a character controller (capsule,
gravity, walls) plugs in through the same :class:`Mover` protocol.
"""
from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

__all__ = ["Moved", "Mover", "PlaneMover"]


class Moved(NamedTuple):
    """A mover's answer for C characters."""

    position: np.ndarray       # (C,3) float64, after the move
    on_ground: np.ndarray      # (C,) bool
    touching_wall: np.ndarray  # (C,) bool


class Mover(Protocol):
    def move(self, position: np.ndarray, delta: np.ndarray, dt: float) -> Moved:
        """Move characters at ``position`` (C,3) by ``delta`` (C,3) over ``dt`` seconds."""
        ...   # pragma: no cover


class PlaneMover:
    """The endless plane ``z = height``: horizontal root motion is applied as it is; the
    vertical part is dropped (nothing leaves the floor); always on the ground, never at a wall."""

    def __init__(self, height: float = 0.0) -> None:
        if not np.isfinite(height):
            raise ValueError(f"plane height must be finite, got {height!r}")
        self.height = float(height)

    def move(self, position: np.ndarray, delta: np.ndarray, dt: float) -> Moved:
        out = np.array(position, dtype=np.float64)
        out[:, :2] += delta[:, :2]
        out[:, 2] = self.height
        c = out.shape[0]
        return Moved(out, np.ones(c, bool), np.zeros(c, bool))
