"""Playing characters the way the game does: pose glue over the jobs, root motion, the
action player (one character or a crowd), its blends and events, and the ``simulate``
script.  Sits above ``model``; ``outputs`` and ``cli`` use it."""
from __future__ import annotations

from typing import Any

from .. import _lazy
from .simulate import simulate   # eager: a name its own submodule also has (see _lazy)

__all__ = ["local_pose", "sample_world", "skin_pose", "ROOT_MOTION_MODES", "apply_root_motion",
           "root_displacements", "ActionPlayer", "Crowd", "MODES", "LOOP_MODES",
           "SWALLOW_MODES", "REPLAY_MODES", "ROOT_MODES", "Event", "EVENT_DTYPE", "KINDS",
           "Moved", "Mover", "PlaneMover", "Script", "ScriptError", "parse_script", "read_script", "simulate",
           "PlayerError", "PoseTable"]

# Lazy, like the model package's root: importing ``play.modes`` for the CLI's option
# tables must not import the player.
_LAZY = {"local_pose": "character", "sample_world": "character", "skin_pose": "character",
         "LOOP_MODES": "crowd", "MODES": "crowd", "SWALLOW_MODES": "crowd", "REPLAY_MODES": "crowd",
         "ROOT_MODES": "crowd", "Crowd": "crowd", "EVENT_DTYPE": "events", "KINDS": "events",
         "Event": "events", "Moved": "mover", "Mover": "mover", "PlaneMover": "mover", "ActionPlayer": "player",
         "ROOT_MOTION_MODES": "modes", "apply_root_motion": "root_motion", "root_displacements": "root_motion",
         "Script": "script", "ScriptError": "script", "parse_script": "script", "read_script": "script",
         "PlayerError": "table", "PoseTable": "table"}


def __getattr__(name: str) -> Any:
    return _lazy.attribute(__name__, _LAZY, name)
