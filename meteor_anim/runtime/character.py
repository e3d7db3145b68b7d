"""Moved to :mod:`meteor_anim.play.character` (character glue sits above ``model``);
this name keeps working for code written against it."""
from __future__ import annotations

from ..play.character import local_pose, sample_world, skin_pose

__all__ = ["local_pose", "sample_world", "skin_pose"]
