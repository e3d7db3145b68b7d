"""Load a character from a game folder and say what it has and lacks.

    python examples/load_character.py [GAME_FOLDER] [NUMBER]
"""
import sys

from _data import DATA

import meteor_anim as ma

folder = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else DATA
number = int(sys.argv[2]) if len(sys.argv) > 2 else 0
ch = ma.load_character(folder, number)
print(f"character {number}: {ch.skeleton.num_bones} bones, {ch.skeleton.num_dummies} dummies, "
      f"{ch.mesh.num_vertices} vertices, {len(ch.poses)} poses, {len(ch.playable_poses())} playable")
for note in ch.notes:
    print("  note:", note)
