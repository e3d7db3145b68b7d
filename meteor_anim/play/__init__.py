"""Playing characters the way the game does: pose glue over the jobs, root motion, the
action player (one character or a crowd), its blends and events, and the ``simulate``
script.  Sits above ``model``; ``outputs`` and ``cli`` use it."""
from __future__ import annotations

from .character import local_pose, sample_world, skin_pose
from .crowd import LOOP_MODES, MODES, Crowd
from .events import EVENT_DTYPE, KINDS, Event
from .mover import Moved, Mover, PlaneMover
from .player import ActionPlayer
from .root_motion import ROOT_MOTION_MODES, apply_root_motion, root_displacements
from .script import Script, ScriptError, parse_script, read_script
from .simulate import simulate
from .table import PlayerError, PoseTable

__all__ = ["local_pose", "sample_world", "skin_pose", "ROOT_MOTION_MODES", "apply_root_motion",
           "root_displacements", "ActionPlayer", "Crowd", "MODES", "LOOP_MODES", "Event", "EVENT_DTYPE", "KINDS",
           "Moved", "Mover", "PlaneMover", "Script", "ScriptError", "parse_script", "read_script", "simulate",
           "PlayerError", "PoseTable"]
