"""One animation tick for a crowd: 1,000 characters, each at its own time in its own clip,
located in one call on a clip bank, then sampled and put through local-to-model in two
batched jobs with preallocated outputs.

    python examples/crowd_tick.py [GAME_FOLDER] [NUMBER]
"""
import sys
import time

import numpy as np
from _data import DATA

import meteor_anim as ma
from meteor_anim.model.bank import ClipBank
from meteor_anim.runtime import jobs

folder = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else DATA
ch = ma.load_character(folder, int(sys.argv[2]) if len(sys.argv) > 2 else 0, with_mesh=False)
bank = ClipBank.build(ch.clips())

C, N = 1000, ch.skeleton.num_nodes
rng = np.random.default_rng(1)
which = rng.integers(0, bank.num_clips, C)      # each character's clip
clock = rng.uniform(0, 3, C)                     # and its time in it
out_lr, out_lt = np.empty((C, N, 4), np.float32), np.empty((C, N, 3), np.float32)
out_wr, out_wp = np.empty((C, N, 4), np.float32), np.empty((C, N, 3), np.float32)
head = ch.skeleton.index("d_top")

for tick in range(4):
    clock += 1 / 30
    t0 = time.perf_counter()
    ka, kb, al = bank.locate(which, clock)
    jobs.sample(bank.rotations, bank.translations, ka, kb, al, out_rot=out_lr, out_trans=out_lt)
    jobs.local_to_model(ch.skeleton.parents, out_lr, out_lt, out_rot=out_wr, out_pos=out_wp)
    dt = (time.perf_counter() - t0) * 1e3
    print(f"tick {tick}: {C} characters x {N} nodes in {dt:.2f} ms (first tick compiles); "
          f"head of #0 at {out_wp[0, head].round(2)}")
