"""Many characters through a world in one MotionCrowd step a tick, honouring the action table's
flags: a pose flagged IgnoreGravity holds its characters' height, the others fall.

    python examples/motion_crowd_flags.py

Runs on the generated sample character, or on character 0 of METEOR_DATA when it is set.
"""
from _data import DATA

from meteor_anim.model.action_flags import ActionFlags
from meteor_anim.model.character import load_character
from meteor_anim.motion import CrowdMover, World
from meteor_anim.play import Crowd

ch = load_character(DATA, 0, with_mesh=False)
ids = {p.id for p in ch.playable_poses()}
walk, run = (140, 144) if {140, 144} <= ids else sorted(ids)[:2]
flags = ActionFlags(ignore_gravity={walk})          # walk hovers, for the demo

mover = CrowdMover(World.endless_floor(), 4)      # four characters, one MotionCrowd
crowd = Crowd(ch, 4, mover=mover, flags=flags)
for i in range(4):
    crowd.place([40.0 * i, 0.0, 100.0], [i])
mover.bind(crowd)
crowd.play(walk, [0, 2], blend=0)                 # flagged: vertical speed held at 0
crowd.play(run, [1, 3], blend=0)                  # not flagged: gravity pulls
for _ in range(15):                               # half a second at 30 ticks/s
    crowd.update(1 / 30)
for i in range(4):
    pose = int(crowd.pose_ids[i])
    print(f"character {i}: pose {pose} ({'IgnoreGravity' if pose in flags.ignore_gravity else 'unflagged'}), "
          f"height {crowd.position[i, 2]:7.2f}, on the ground: {bool(crowd.on_ground[i])}")
