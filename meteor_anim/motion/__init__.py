"""Character motion: collision geometry, the game's character controller, gravity, jumps,
wall runs (native space, Z up; a character's position is its feet, the capsule's bottom)."""
from __future__ import annotations

from .body import Body, TickResult
from .crowd import CrowdTick, MotionCrowd
from .driver import CrowdMover, WorldMover
from .controller import CharacterController, CollisionFlags, MoveResult
from .world import World

__all__ = ["World", "CharacterController", "CollisionFlags", "MoveResult", "Body", "TickResult",
           "MotionCrowd", "CrowdTick", "WorldMover",
           "CrowdMover"]
