"""Print a pose's clock: its game duration, loop and segments (see docs/timing.md).

    python examples/pose_timing.py [GAME_FOLDER] [NUMBER] [POSE]
"""
import sys

from _data import DATA

import meteor_anim as ma

folder = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else DATA
number = int(sys.argv[2]) if len(sys.argv) > 2 else 0
pose_id = int(sys.argv[3]) if len(sys.argv) > 3 else 0
ch = ma.load_character(folder, number, with_mesh=False)
pose = ch.pose(pose_id)
tm = ch.timing(pose)
print(f"pose {pose.id} {pose.name or ''}: frames {pose.start}..{pose.end}, {tm.duration:.3f} s, loop frames {tm.loop}")
for seg in pose.segments:
    print(f"  {seg.kind:6} {seg.start}..{seg.end} speed {seg.speed}")
