"""Playing characters: pose glue over the jobs, root motion (and, in later issues, the
action player and events).  Sits above ``model``; ``outputs`` and ``cli`` use it."""
from __future__ import annotations

from .character import local_pose, sample_world, skin_pose
from .root_motion import ROOT_MOTION_MODES, apply_root_motion, root_displacements

__all__ = ["local_pose", "sample_world", "skin_pose", "ROOT_MOTION_MODES", "apply_root_motion",
           "root_displacements"]
