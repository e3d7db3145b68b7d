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

The batched collision of issue 28 (``meteor_anim/motion/bvh.py``; CPU time, one core):
``build_ms_1m_triangles`` (building the tree of a 1,000,000-triangle terrain) and
``tree_mb_1m_triangles`` (its memory), ``query_us_10k_triangles`` / ``query_us_1m_triangles``
(the margin query per capsule, 1,000 capsules spread over terrains of 10,000 and 1,000,000
triangles of the same size; ``query_us_1m_triangles_local``: the 10k crowd's corner of the big
one: the cost follows the triangles near a capsule and the tree's depth, and a crowd spread
over a 129 MB tree also waits on memory),
``crowd_1000_query_ms`` (the collision queries of one tick of 1,000 characters in the room,
batched: a side sweep of a run tick, a down sweep of a fall and the two probe overlaps, one
call each) and ``per_body_1000_query_ms`` (the same queries through World one capsule at a
time, as the per-body path asks them), ``query_vs_per_body`` their ratio.  These are the
queries only, not the whole crowd tick: the batched stepper over them is not built yet, so
``crowd_1000_tick_ms``, ``vs_per_body`` and ``full_tick_1000_ms`` are not reported.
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


def _terrain(nx: int, ny: int, cell: float = 20.0) -> World:
    """A gently rolling heightfield of ``2 nx ny`` triangles, ``cell`` units a quad."""
    rng = np.random.default_rng(0)
    x, y = np.meshgrid(np.arange(nx + 1) * cell, np.arange(ny + 1) * cell, indexing="ij")
    z = 3.0 * np.sin(x / 97.0) * np.cos(y / 61.0) + rng.uniform(0, 0.5, x.shape)
    v = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    i = np.arange(nx)[:, None] * (ny + 1) + np.arange(ny)[None, :]
    a, b, c, d = i, i + (ny + 1), i + (ny + 2), i + 1
    f = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return World(v, f, f"<terrain {nx}x{ny}>")


def _cpu_ms(f: Any, rounds: int = 3) -> float:
    best = math.inf
    for _ in range(rounds):
        t = time.process_time()
        f()
        best = min(best, time.process_time() - t)
    return best * 1e3


def batched(out: Dict[str, Any]) -> None:
    """The bvh keys (see the module docstring)."""
    from meteor_anim.motion.bvh import TriangleTree, tree_of
    from meteor_anim.motion.world import capsule_shape
    from meteor_anim.motion import constants as K
    n = 1000
    rng = np.random.default_rng(3)
    for name, (nx, ny) in (("10k", (100, 50)), ("1m", (1000, 500))):
        w = _terrain(nx, ny)
        tree_of(w).near(np.zeros((1, 3)), 8.0, 32.0, 5.0)        # compiled or loaded from the cache
        t = time.process_time()
        tree = TriangleTree(w.vertices, w.faces)
        if name == "1m":
            out["build_ms_1m_triangles"] = (time.process_time() - t) * 1e3
            out["tree_mb_1m_triangles"] = tree.nbytes / 1e6
        c = np.column_stack([rng.uniform(0, nx * 20.0, n), rng.uniform(0, ny * 20.0, n), np.full(n, 16.0 + 4.5)])
        out[f"query_us_{name}_triangles"] = _cpu_ms(lambda: tree.near(c, 8.0, 32.0, 5.0)) * 1e3 / n
        if name == "1m":     # the same crowd as on the 10k terrain (its 2,000 x 1,000 corner)
            c = np.column_stack([rng.uniform(0, 2000.0, n), rng.uniform(0, 1000.0, n), np.full(n, 16.0 + 4.5)])
            out["query_us_1m_triangles_local"] = _cpu_ms(lambda: tree.near(c, 8.0, 32.0, 5.0)) * 1e3 / n
    room = World.from_scene(closed_room())
    tree = tree_of(room)
    rng = np.random.default_rng(4)
    feet = np.column_stack([rng.uniform(-280, 280, n), rng.uniform(-280, 280, n), np.zeros(n)])
    centre = feet + [0.0, 0.0, K.HEIGHT / 2 + 0.01]
    ok = tree.distance(centre, K.RADIUS, K.HEIGHT) > 0.01
    centre = centre[ok]
    m = len(centre)
    yaw = rng.uniform(0, 2 * math.pi, m)
    side = np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(m)])
    down = np.tile([0.0, 0.0, -1.0], (m, 1))
    run_len = 144.0 * DT            # a run tick
    fall_len = 100.0 * DT           # the ground's hold
    probe_c = centre - [0.0, 0.0, K.HEIGHT / 2 - K.PROBE_RISE + K.PROBE_GROUND / 2]     # as probe_within
    probe_f = centre - [0.0, 0.0, K.HEIGHT / 2 - K.PROBE_RISE + K.PROBE_FLOATING / 2]

    def crowd() -> None:
        tree.sweep(centre, side, run_len, K.RADIUS, K.HEIGHT, K.SKIN_WIDTH / 8)
        tree.sweep(centre, down, fall_len, K.RADIUS, K.HEIGHT, K.SKIN_WIDTH / 8)
        tree.overlaps(probe_c, K.PROBE_RADIUS, K.PROBE_GROUND + 2 * K.PROBE_RADIUS)
        tree.overlaps(probe_f, K.PROBE_RADIUS, K.PROBE_FLOATING + 2 * K.PROBE_RADIUS)

    cap = capsule_shape(K.RADIUS, K.HEIGHT)
    p1 = capsule_shape(K.PROBE_RADIUS, K.PROBE_GROUND + 2 * K.PROBE_RADIUS)
    p2 = capsule_shape(K.PROBE_RADIUS, K.PROBE_FLOATING + 2 * K.PROBE_RADIUS)
    rows = [(c, s, pc.tolist(), pf.tolist()) for c, s, pc, pf in zip(centre, side, probe_c, probe_f)]

    def per_body() -> None:
        for c, s, pc, pf in rows:
            room.sweep(cap, c, s, run_len, K.SKIN_WIDTH / 8)
            room.sweep(cap, c, (0.0, 0.0, -1.0), fall_len, K.SKIN_WIDTH / 8)
            room.overlaps(p1, *pc)
            room.overlaps(p2, *pf)

    crowd()
    scale = n / m                    # per 1,000 characters (a few start inside crates: left out)
    out["crowd_1000_query_ms"] = _cpu_ms(crowd) * scale
    out["per_body_1000_query_ms"] = _cpu_ms(per_body, 1) * scale
    out["query_vs_per_body"] = out["per_body_1000_query_ms"] / out["crowd_1000_query_ms"]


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
    batched(out)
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
