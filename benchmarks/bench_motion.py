"""Motion benchmark: 100 characters with root motion and gravity in a room of ~1,000 triangles.

    python benchmarks/bench_motion.py          # a small table
    python benchmarks/bench_motion.py --json   # one JSON line

Keys: ``motion_tick_ms`` (one MotionCrowd tick of 100 characters walking and running on root
motion, some jumping, in the 996-triangle ``closed_room``; median of the measured ticks, in
CPU time of this process: the development machine is shared, and wall time there measures
the neighbours),
``query_us`` (time inside the collision library's calls per character per tick, measured
around each call), ``queries_per_character`` (library calls per character per tick),
``floor_tick_ms`` (the same crowd on the endless floor, the baseline of the same run) and
``room_vs_floor`` (their ratio: what the room's walls and crates cost).  Target:
``motion_tick_ms`` <= 10 on one core.
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from meteor_anim.motion import MotionCrowd, World  # noqa: E402
from meteor_anim.motion.scene import closed_room  # noqa: E402

CHARACTERS = 100
DT = 1 / 30
WARM, TICKS = 30, 150
TARGETS = {"motion_tick_ms": ("<=", 10.0)}


def _timed_world(world: World) -> Dict[str, float]:
    """Wrap the world's library calls with a clock."""
    spent = {"s": 0.0}
    raw, dist = world._raw, world.distance

    def timed_raw(*a: Any) -> Any:
        t = time.process_time()
        try:
            return raw(*a)
        finally:
            spent["s"] += time.process_time() - t

    def timed_dist(*a: Any) -> Any:
        t = time.process_time()
        try:
            return dist(*a)
        finally:
            spent["s"] += time.process_time() - t

    over = world.overlaps

    def timed_over(*a: Any) -> Any:
        t = time.process_time()
        try:
            return over(*a)
        finally:
            spent["s"] += time.process_time() - t
    world._raw = timed_raw          # type: ignore[method-assign]
    world.distance = timed_dist     # type: ignore[method-assign]
    world.overlaps = timed_over     # type: ignore[method-assign]
    return spent


def run(world: World, timed: bool = False) -> Dict[str, float]:
    rng = np.random.default_rng(5)
    n = CHARACTERS
    lo, hi = world.lo[:2] + 40, world.hi[:2] - 40
    if not np.isfinite(lo).all() or (hi - lo).max() > 1e4:
        lo, hi = np.array([-250.0, -250.0]), np.array([250.0, 250.0])
    pos = np.zeros((n, 3))
    pos[:, :2] = rng.uniform(lo, hi, (n, 2))
    pos[:, 2] = 60.0                                  # dropped in: they fall, then walk
    crowd = MotionCrowd(world, pos)
    spent = _timed_world(world) if timed else {"s": 0.0}
    heading = rng.uniform(0, 2 * math.pi, n)
    speed = rng.choice([36.0, 145.0, 145.0, 300.0], n)
    times: List[float] = []
    q0 = s0 = 0.0
    for k in range(WARM + TICKS):
        turn = rng.random(n) < 0.02
        heading[turn] = rng.uniform(0, 2 * math.pi, int(turn.sum()))
        rm = np.stack([np.cos(heading), np.sin(heading), np.zeros(n)], axis=1) * (speed * DT)[:, None]
        jump = np.where(rng.random(n) < 0.01, 368.8, np.nan)
        if k == WARM:
            q0, s0 = world.queries, spent["s"]
        t = time.process_time()
        crowd.step(DT, rm, jump)
        if k >= WARM:
            times.append(time.process_time() - t)
    per = n * TICKS
    return {"tick_ms": statistics.median(times) * 1e3, "query_us": (spent["s"] - s0) / per * 1e6,
            "queries": (world.queries - q0) / per}


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    args = ap.parse_args(argv)
    room = World.from_scene(closed_room())
    floor = run(World.endless_floor())
    timed = run(World.from_scene(closed_room()), timed=True)
    plain = run(room)
    out: Dict[str, Any] = {
        "characters": CHARACTERS, "triangles": room.triangle_count, "dt": DT,
        "motion_tick_ms": plain["tick_ms"], "query_us": timed["query_us"],
        "queries_per_character": plain["queries"], "floor_tick_ms": floor["tick_ms"],
        "room_vs_floor": plain["tick_ms"] / floor["tick_ms"], "baseline": "floor_tick_ms",
    }
    for key, (op, goal) in TARGETS.items():
        out[f"{key}_target"] = f"{op} {goal}"
        out[f"{key}_met"] = bool(out[key] <= goal if op == "<=" else out[key] >= goal)
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:26s} {v:.3f}" if isinstance(v, float) else f"{k:26s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
