"""Clock benchmark: one game tick of the clock for a crowd, batched vs one character at a time.

    python benchmarks/bench_clock.py          # a small table
    python benchmarks/bench_clock.py --json   # one JSON line (keys below)

Keys: ``tick_ms`` (10,000 characters on the poses of P0.pos: one ``TimingTable.advance``,
which gives the new clock, loop snap/exit, end of pose, current frame and the keys to
sample, best of several ticks), ``per_character_ms``
(the same tick through the one-pose API, ``PoseTiming.wrap/frame_at/locate`` and the loop
rule in Python, character by character, measured in the same run), ``speedup`` (their
ratio), ``build_ms`` (timing every pose of the file and building the table), ``poses``.

P0.pos comes from ``METEOR_DATA`` (default ``../shared/meteor-data``); without it the
generated sample character's P0.pos is used (reported as ``"data"``).
"""
from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Dict, List, Tuple  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from meteor_anim.formats import pos  # noqa: E402
from meteor_anim.model.clock import TimingTable  # noqa: E402
from meteor_anim.model.timing import PoseTiming  # noqa: E402

CHARACTERS = 10_000
SLOW_CHARACTERS = 1_000        # the per-character path is timed on fewer and scaled
DT = 1 / 30
TARGETS = {"tick_ms": ("<=", 10.0), "speedup": (">=", 20.0)}


def _pos_bytes() -> Tuple[bytes, str]:
    default = Path(__file__).resolve().parents[1] / ".." / "shared" / "meteor-data"
    p = Path(os.environ.get("METEOR_DATA", default)).resolve() / "characters" / "P0.pos"
    if p.is_file():
        return p.read_bytes(), "P0.pos"
    from meteor_anim.synthetic import make_sample_folder
    with tempfile.TemporaryDirectory() as tmp:
        folder = make_sample_folder(tmp)
        q = next(x for x in folder.rglob("*") if x.name.lower() == "p0.pos")
        return q.read_bytes(), "sample P0.pos"


def _best(fn: Any, repeat: int = 7) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run() -> Dict[str, Any]:
    data, source = _pos_bytes()
    t0 = time.perf_counter()
    timings = [PoseTiming.from_pose(p) for p in pos.parse(data) if not p.empty]
    table = TimingTable.build(timings)
    build_ms = (time.perf_counter() - t0) * 1e3
    rng = np.random.default_rng(9)
    who = rng.integers(0, table.num_poses, CHARACTERS)
    t = rng.uniform(0, 1, CHARACTERS) * table.duration[who]
    looping = table.has_loop[who].copy()
    leave = rng.random(CHARACTERS) < 0.1

    def batched() -> None:
        table.advance(who, t, DT, looping, leave)      # clock, current frame and sample keys

    def one_by_one() -> None:
        out: List[Any] = []
        for i in range(SLOW_CHARACTERS):
            pt = timings[int(who[i])]
            s = float(pt.wrap(t[i], bool(looping[i])))
            f = int(pt.frame_at(s))
            t2 = t[i] + DT
            ls = pt.loop_seconds
            if looping[i] and ls is not None and t2 >= ls[1]:
                t2 = ls[1] if leave[i] else ls[0]
            out.append((f, pt.locate(s, bool(looping[i])), t2))

    batched()
    fast = _best(batched)
    slow = _best(one_by_one, 3) * CHARACTERS / SLOW_CHARACTERS
    return {"bench": "clock", "data": source, "poses": table.num_poses, "characters": CHARACTERS,
            "build_ms": round(build_ms, 2), "tick_ms": round(fast * 1e3, 3),
            "per_character_ms": round(slow * 1e3, 1), "speedup": round(slow / fast, 1),
            "targets": {k: f"{op} {v}" for k, (op, v) in TARGETS.items()}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON line")
    args = ap.parse_args()
    r = run()
    if args.json:
        print(json.dumps(r))
    else:
        for k, v in r.items():
            print(f"{k:18} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
