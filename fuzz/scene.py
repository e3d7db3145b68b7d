"""Mutation fuzzing of the JSON scene reader (``meteor_anim.motion.scene.parse_scene``),
in the style of :mod:`fuzz.engine`, whose text mutators, CPU alarm and memory bound it
reuses.  Seeds are scenes the project makes itself (the benchmark room and small documents),
so no game data is involved.

Property (:func:`check_scene`): the reader returns triangles or raises FormatError, never any
other exception; at most ``engine.TIME_LIMIT`` s of CPU; traced peak memory within
``engine.mem_bound(size)`` plus the triangles it returns; what it accepts is finite and
builds a World that a controller can query.
"""
from __future__ import annotations

import json
import math
import random
import sys
import time
from pathlib import Path
from dataclasses import dataclass, field
from typing import Dict, List, Optional

if __package__ in (None, ""):        # run as a script: the repository root on the path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from meteor_anim.errors import FormatError  # noqa: E402
from fuzz import engine  # noqa: E402

SMALL = [
    {"boxes": [{"min": [0, 0, 0], "max": [1, 2, 3]}]},
    {"up": "y", "planes": [{"point": [0, 0, 0], "normal": [0, 1, 0], "size": 100}]},
    {"boxes": [{"center": [1, 2, 3], "size": [4, 5, 6], "rotation": [10, 20, 30]}],
     "planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]},
]


def seeds() -> List[engine.Seed]:
    from meteor_anim.motion.scene import closed_room
    out = [engine.Seed(f"small{i}.json", json.dumps(d, indent=1).encode()) for i, d in enumerate(SMALL)]
    out.append(engine.Seed("room.json", json.dumps(closed_room(crates=12), indent=1).encode()))
    return out


def _read(data: bytes) -> object:
    from meteor_anim.motion.scene import parse_scene
    from meteor_anim.motion.world import World, capsule_shape
    v, f = parse_scene(data, "fuzz.json")
    if not (abs(v) < 1e7).all():
        raise AssertionError("accepted scene has coordinates out of bounds")
    try:
        w = World(v, f, "fuzz.json")
    except ValueError as e:     # World.load turns this into FormatError; mirror it
        raise FormatError(str(e), "fuzz.json") from None
    w.distance(capsule_shape(8, 32), (0.0, 0.0, 16.0))
    return w


def check_scene(data: bytes, trace: bool = False) -> engine.Outcome:
    status, result, exc, cpu, _ = engine._run(_read, data, False)
    if status == "hang":
        return engine.Outcome("fail", "slow", "slow@scene", f"{exc} for {len(data)} bytes", cpu)
    if status == "exception":
        return engine.Outcome("fail", "exception", engine._signature(exc),  # type: ignore[arg-type]
                              f"{type(exc).__name__}: {str(exc)[:300]}", cpu)
    if cpu > engine.TIME_LIMIT:
        return engine.Outcome("fail", "slow", "slow@scene", f"{cpu:.2f} s CPU for {len(data)} bytes", cpu)
    if trace:
        _s, result, _e, _c, peak = engine._run(_read, data, True)
        tris = getattr(result, "triangle_count", 0)
        if peak is not None and peak > engine.mem_bound(len(data)) + 2000 * tris:
            return engine.Outcome("fail", "memory", "memory@scene", f"peak {peak} for {len(data)} bytes", cpu, peak)
    return engine.Outcome(status, cpu=cpu)


@dataclass
class SceneStats:
    mutants: int = 0
    accepted: int = 0
    rejected: int = 0
    failures: Dict[str, str] = field(default_factory=dict)


def fuzz_scene(seconds: float, rng_seed: int = 0) -> SceneStats:
    rng = random.Random(rng_seed)
    pool = seeds()
    st = SceneStats()
    t_end = time.monotonic() + seconds
    queue = list(pool)
    while queue or time.monotonic() < t_end:
        if queue:
            seed, ops = queue.pop(0), []
        else:
            seed = rng.choice(pool)
            ops, _names = engine.make_mutant(rng, seed, "scene")
        data, _ = engine.apply_ops(seed.data, ops)
        out = check_scene(data, trace=not ops or rng.randrange(8) == 0)
        st.mutants += 1
        if out.status == "ok":
            st.accepted += 1
        elif out.status == "rejected":
            if not ops:
                st.failures[f"seed-rejected@{seed.name}"] = "an unmutated seed does not read"
            st.rejected += 1
        else:
            st.failures.setdefault(out.signature, f"{out.detail} [seed {seed.name}, ops {ops}]"[:600])
    return st


def main(argv: Optional[List[str]] = None) -> int:
    """``python fuzz/scene.py --minutes 10``: a long campaign on the scene reader."""
    import argparse
    ap = argparse.ArgumentParser(description="fuzz the JSON scene reader (meteor_anim.motion.scene)")
    ap.add_argument("--minutes", type=float, default=5.0, help="wall time (default 5)")
    ap.add_argument("--seed", type=int, default=int(time.time()) & 0xFFFF, help="RNG seed (printed for replay)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.minutes) and 0 < args.minutes <= 24 * 60):
        ap.error("--minutes must be in (0, 1440]")
    st = fuzz_scene(args.minutes * 60, rng_seed=args.seed)
    print(f"seed {args.seed}: {st.mutants} mutants, {st.accepted} accepted, {st.rejected} rejected, "
          f"{len(st.failures)} distinct failures")
    for sig, detail in st.failures.items():
        print(f"  FAIL {sig}: {detail}")
    return 1 if st.failures else 0


if __name__ == "__main__":
    sys.exit(main())
