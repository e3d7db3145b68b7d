"""Sample a pose at a time and print where the head and the root-motion dummy are.

    python examples/sample_pose.py [GAME_FOLDER] [NUMBER] [POSE] [TIME]
"""
import sys

from _data import DATA

import meteor_anim as ma
from meteor_anim.play.character import sample_world

folder = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else DATA
number = int(sys.argv[2]) if len(sys.argv) > 2 else 0
ch = ma.load_character(folder, number, with_mesh=False)
pose = int(sys.argv[3]) if len(sys.argv) > 3 else ch.playable_poses()[0].id
t = float(sys.argv[4]) if len(sys.argv) > 4 else 0.5
rot, pos = sample_world(ch, pose=pose, time=t)
sk = ch.skeleton
for name in ("d_base", "b", "d_top"):
    i = sk.index(name)
    print(f"{name:8} position {pos[i].round(3)}  rotation {rot[i].round(4)}")
_, gl = sample_world(ch, pose=pose, time=t, space="gltf")
print("d_top in glTF space (metres, Y up):", gl[sk.index("d_top")].round(4))
