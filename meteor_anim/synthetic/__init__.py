"""Synthetic game data made with the project's own writers (no game files needed).

``make_sample_folder`` generates a complete sample character from nothing (see
docs/synthetic.md for its poses); ``make_game_folder`` re-writes real game files and adds
a synthetic ``character.amb`` for tests that have the game.
"""
from .game import GAME_FPS, SHARED_AMB_FRAMES, make_game_folder, synthetic_amb, write_shared_amb
from .poses import FORWARD, FPS, POSES, RUN_SPEED, WALK_SPEED, SamplePose, Window
from .sample import SAMPLE_CHARACTER, Sample, build_sample, make_sample_folder
from .weapon import SAMPLE_WEAPON

__all__ = ["GAME_FPS", "SHARED_AMB_FRAMES", "make_game_folder", "synthetic_amb", "write_shared_amb",
           "FORWARD", "FPS", "POSES", "RUN_SPEED", "WALK_SPEED", "SamplePose", "Window",
           "SAMPLE_CHARACTER", "Sample", "build_sample", "make_sample_folder", "SAMPLE_WEAPON"]
