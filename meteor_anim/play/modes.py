"""The root-motion modes of an export or a playback, alone in a module: the CLI's option
tables read them without importing the player (or numpy)."""
from __future__ import annotations

__all__ = ["ROOT_MOTION_MODES"]

#: keep the root's travel in the animation, bake it into a root node, or drop it
ROOT_MOTION_MODES = ("keep", "bake", "drop")
