"""Which library answers the controller's geometric queries: the measurement behind the choice.

    python benchmarks/bench_collision_libs.py          # a small table
    python benchmarks/bench_collision_libs.py --json   # one JSON line

The controller needs, for a capsule (radius 8, height 32) in a static triangle mesh, **every
triangle within a margin with its signed distance and normal** (conservative advancement
bounds each step by them; see ``meteor_anim/motion/world.py``), and a few rays.  Each
candidate installed here (``pip install '.[bench]'``) is asked the closest thing it offers, at
the same 2,000 random capsule positions in the benchmark room (996 triangles):

* ``coal`` (the maintained FCL fork): ``collide`` with a security margin -> all contacts
  within it (what the sweep needs), and ``distance`` (nearest pair only);
* ``python-fcl``: ``distance`` (nearest pair only: FCL's collide reports overlaps, not
  near misses) and ``continuousCollide`` (a true sweep; run in a child process because it
  crashed in our trial);
* ``pybullet``: ``getClosestPoints`` within the margin (all points, per triangle) and
  ``rayTestBatch``;
* ``embreex``: rays only (Embree has no shape queries), batched;
* ``bvh``: this project's own (``meteor_anim/motion/bvh.py``): a BVH over the triangles and
  numba kernels answering the margin query, the least distance and the sweep for all 2,000
  capsules in one call each (``bvh_*_us`` is per capsule), exact segment-triangle geometry;
  ``bvh_max_err`` is over every reported triangle's distance, ``bvh_missed`` counts triangles
  one of coal and bvh reports within the margin and the other not, ``coal_sweep_us`` and
  ``bvh_sweep_us`` are World.sweep one by one and the batched sweep (random directions,
  lengths up to 100).

Keys: ``<lib>_<query>_us`` (microseconds per query, best of 3 rounds, from Python, in CPU time
of this process: the development machine is shared), and
``<lib>_max_err`` (largest distance disagreement with coal's, units); ``baseline`` is
coal's margin query, the one the controller uses, and ``<lib>_<query>_ratio`` divides by it.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from meteor_anim.motion import World  # noqa: E402
from meteor_anim.motion.scene import closed_room  # noqa: E402

POSITIONS = 2000
MARGIN = 8.0
R, H = 8.0, 32.0


def _best(f: Callable[[], Any], n: int, rounds: int = 3) -> float:
    best = float("inf")
    for _ in range(rounds):
        t = time.process_time()
        f()
        best = min(best, time.process_time() - t)
    return best / n * 1e6


def _positions(world: World) -> np.ndarray:
    rng = np.random.default_rng(1)
    lo, hi = world.lo + 30, world.hi - 30
    pts = rng.uniform(lo, hi, (POSITIONS, 3))
    pts[:, 2] = rng.uniform(16.0, 60.0, POSITIONS)
    return pts


def bench_coal(world: World, pts: np.ndarray, out: Dict[str, Any]) -> np.ndarray:
    from meteor_anim.motion.world import capsule_shape
    cap = capsule_shape(R, H)
    out["coal_margin_us"] = _best(lambda: [world._raw(cap, *p, MARGIN) for p in pts.tolist()], len(pts))
    out["coal_distance_us"] = _best(lambda: [world.distance(cap, p) for p in pts], len(pts))
    u, length = _sweeps(len(pts))
    out["coal_sweep_us"] = _best(lambda: [world.sweep(cap, p, d, n, 0.01) for p, d, n in zip(pts, u, length)],
                                 len(pts))
    return np.array([world.distance(cap, p) for p in pts])


def _sweeps(n: int):
    rng = np.random.default_rng(2)
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1)[:, None], rng.uniform(0.0, 100.0, n)


def bench_bvh(world: World, pts: np.ndarray, ref: np.ndarray, out: Dict[str, Any]) -> None:
    from meteor_anim.motion.bvh import TriangleTree, tree_of
    from meteor_anim.motion.world import capsule_shape
    tree_of(world).near(pts[:2], R, H, MARGIN)           # compiled (or loaded from numba's cache)
    t = time.process_time()
    tree = TriangleTree(world.vertices, world.faces)
    out["bvh_build_ms"] = (time.process_time() - t) * 1e3
    out["bvh_margin_us"] = _best(lambda: tree.near(pts, R, H, MARGIN), len(pts))
    out["bvh_distance_us"] = _best(lambda: tree.distance(pts, R, H), len(pts))
    u, length = _sweeps(len(pts))
    tree.sweep(pts[:2], u[:2], length[:2], R, H, 0.01)
    out["bvh_sweep_us"] = _best(lambda: tree.sweep(pts, u, length, R, H, 0.01), len(pts))
    d = tree.distance(pts, R, H)
    out["bvh_distance_max_err"] = float(np.abs(d - ref).max())
    res = tree.near(pts, R, H, MARGIN)
    cap = capsule_shape(R, H)
    err, missed = 0.0, 0
    for i, p in enumerate(pts):
        found, _complete = world.contacts(cap, p, MARGIN)
        want = {c.triangle: c.distance for c in found}
        got = {int(res.triangle[i, k]): float(res.distance[i, k]) for k in range(res.counts[i])}
        missed += len(set(want) ^ set(got))
        err = max([err] + [abs(want[k] - got[k]) for k in set(want) & set(got)])
    out["bvh_max_err"], out["bvh_missed"] = err, missed


def bench_fcl(world: World, pts: np.ndarray, ref: np.ndarray, out: Dict[str, Any]) -> None:
    import fcl
    bvh = fcl.BVHModel()
    bvh.beginModel(len(world.vertices), len(world.faces))
    bvh.addSubModel(world.vertices, world.faces)
    bvh.endModel()
    mesh = fcl.CollisionObject(bvh, fcl.Transform())
    obj = fcl.CollisionObject(fcl.Capsule(R, H - 2 * R), fcl.Transform())
    req = fcl.DistanceRequest(enable_nearest_points=True)
    d = np.zeros(len(pts))

    def run() -> None:
        for i, p in enumerate(pts):
            obj.setTranslation(p)
            res = fcl.DistanceResult()
            d[i] = fcl.distance(obj, mesh, req, res)
    out["fcl_distance_us"] = _best(run, len(pts))
    far = ref > 0.5
    out["fcl_max_err"] = float(np.abs(d[far] - ref[far]).max())
    # the sweep, in a child: it took the interpreter down in our trial
    code = ("import fcl,numpy as np,trimesh;b=trimesh.creation.box((200,200,2));"
            "m=fcl.BVHModel();m.beginModel(len(b.vertices),len(b.faces));m.addSubModel(b.vertices,b.faces);m.endModel();"
            "o=fcl.CollisionObject(fcl.Capsule(8.,16.),fcl.Transform(np.array([0.,0.,40.])));"
            "r=fcl.ContinuousCollisionRequest();s=fcl.ContinuousCollisionResult();"
            "fcl.continuousCollide(o,fcl.Transform(np.array([0.,0.,-40.])),fcl.CollisionObject(m,fcl.Transform()),fcl.Transform(),r,s);"
            "print(s.is_collide)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    out["fcl_continuous_collide"] = "ok" if p.returncode == 0 else f"crashed (exit {p.returncode})"


def bench_pybullet(world: World, pts: np.ndarray, ref: np.ndarray, out: Dict[str, Any]) -> None:
    import pybullet as pb
    cid = pb.connect(pb.DIRECT)
    try:
        shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=world.vertices.tolist(),
                                        indices=world.faces.reshape(-1).tolist(), flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
                                        physicsClientId=cid)
        mesh = pb.createMultiBody(0, shape, physicsClientId=cid)
        cap_shape = pb.createCollisionShape(pb.GEOM_CAPSULE, radius=R, height=H - 2 * R, physicsClientId=cid)
        cap = pb.createMultiBody(0, cap_shape, basePosition=[0, 0, 100], physicsClientId=cid)
        d = np.full(len(pts), np.inf)

        def run() -> None:
            for i, p in enumerate(pts.tolist()):
                pb.resetBasePositionAndOrientation(cap, p, [0, 0, 0, 1], physicsClientId=cid)
                cps = pb.getClosestPoints(cap, mesh, MARGIN, physicsClientId=cid)
                if cps:
                    d[i] = min(c[8] for c in cps)
        out["pybullet_margin_us"] = _best(run, len(pts))
        near = (ref > 0.5) & (ref < MARGIN - 0.5)   # separated, well inside the margin
        err = np.abs(d[near] - ref[near])
        out["pybullet_max_err"] = float(err.max()) if near.any() else 0.0
        out["pybullet_missed"] = int(np.isinf(d[near]).sum())   # near triangles it did not report
        starts = pts.tolist()
        ends = (pts - np.array([0, 0, 100.0])).tolist()
        out["pybullet_ray_us"] = _best(lambda: pb.rayTestBatch(starts, ends, physicsClientId=cid), len(pts))
    finally:
        pb.disconnect(cid)


def bench_embree(world: World, pts: np.ndarray, out: Dict[str, Any]) -> None:
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, world.vertices[world.faces].astype(np.float32))
    org = pts.astype(np.float32)
    dirs = np.tile(np.array([0, 0, -1], np.float32), (len(pts), 1))
    out["embreex_ray_us"] = _best(lambda: scene.run(org, dirs, query="DISTANCE"), len(pts))


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    args = ap.parse_args(argv)
    world = World.from_scene(closed_room())
    pts = _positions(world)
    out: Dict[str, Any] = {"triangles": world.triangle_count, "positions": POSITIONS, "margin": MARGIN}
    ref = bench_coal(world, pts, out)
    for name, fn in (("bvh", lambda: bench_bvh(world, pts, ref, out)),
                     ("fcl", lambda: bench_fcl(world, pts, ref, out)),
                     ("pybullet", lambda: bench_pybullet(world, pts, ref, out)),
                     ("embreex", lambda: bench_embree(world, pts, out))):
        try:
            fn()
        except ImportError:
            out[f"{name}"] = "not installed"
    out["baseline"] = "coal_margin_us"
    base = out["coal_margin_us"]
    for k in list(out):
        if k.endswith("_us") and k != "coal_margin_us":
            out[k.replace("_us", "_ratio")] = out[k] / base
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:28s} {v:.3f}" if isinstance(v, float) else f"{k:28s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
