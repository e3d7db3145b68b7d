"""The game's clock: key times, loop, windows, and a per-tick loop for many characters.

    python examples/game_clock.py [POS_FILE] [POSE]

Without arguments it uses P0.pos of the game folder (pose 271, overlapping segments, or the
first pose with segments in the generated sample).
"""
import sys
from pathlib import Path

import numpy as np

from _data import character_file

from meteor_anim.formats import pos
from meteor_anim.model.clock import TimingTable
from meteor_anim.model.timing import NATURAL_END, PoseTiming, blend_time

path = Path(sys.argv[1]) if len(sys.argv) > 1 else character_file("P0.pos")
table_of_poses = pos.parse(path.read_bytes(), path)
pose = table_of_poses.get(int(sys.argv[2]) if len(sys.argv) > 2 else 271)
if pose is None or pose.empty:
    pose = next(p for p in table_of_poses if not p.empty and p.segments)

pt = PoseTiming.from_pose(pose, fps=30)
print(f"pose {pt.pose_id}: frames {pt.start}..{pt.end}, {pt.duration:.4f} s, loop {pt.loop} "
      f"= {pt.loop_seconds}, entry {pt.entry_frame} (after an attack {pt.entry_frame_after_attack})")
print("windows:", pt.windows())
print("blend into the next pose at its end:", blend_time(pt, NATURAL_END), "s")

# 1000 characters on the same pose, started a tick apart, ticked for one second at 30 Hz
table = TimingTable.build([pt])
n = 1000
who = np.zeros(n, np.int64)
t = (np.arange(n) % 30) / 30.0
looping = table.has_loop[who].copy()
done = 0
for _ in range(30):
    tick = table.advance(who, t, 1 / 30, looping, leave=np.zeros(n, bool))
    ka, kb, alpha = table.locate(who, tick.sample_time, looping)   # keys to sample this tick
    done += int(tick.finished.sum())
    t, looping = np.where(tick.finished, 0.0, tick.time), tick.looping
print(f"{n} characters x 30 ticks: {done} pose ends, current frames now {np.unique(tick.frame)[:8]}...")
