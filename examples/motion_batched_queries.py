"""Batched collision: the capsule queries of 1,000 characters in one call each.

    python examples/motion_batched_queries.py [WORLD_FILE]

Builds the tree of a world once (the benchmark's 996-triangle room by default, or any OBJ /
glTF / GLB / STL or JSON scene), then, for 1,000 characters at once: which triangles are
within 5 units of each, how far each gets running one tick into the room (a sweep that never
tunnels), and whether the grounded probe under each touches the floor; a few are checked
against the one-at-a-time coal queries of World.  No game data needed.
"""
import sys
import time

import numpy as np

from meteor_anim.motion import World
from meteor_anim.motion import constants as K
from meteor_anim.motion.bvh import TriangleTree, tree_of
from meteor_anim.motion.scene import closed_room
from meteor_anim.motion.world import capsule_shape

world = World.load(sys.argv[1]) if len(sys.argv) > 1 else World.from_scene(closed_room())
t0 = time.perf_counter()
tree_of(world).near(np.zeros((1, 3)), K.RADIUS, K.HEIGHT, 1.0)    # numba compiles (or loads its cache)
warm = time.perf_counter() - t0
tree = TriangleTree(world.vertices, world.faces)                   # what building costs once warm
print(f"world: {world.triangle_count} triangles; tree built in {tree.build_seconds * 1e3:.1f} ms, "
      f"{tree.nbytes / 1e3:.0f} kB (the kernels' first use in this process: {warm:.1f} s)")

n = 1000
rng = np.random.default_rng(0)
lo, hi = world.lo + 40, world.hi - 40
centre = np.column_stack([rng.uniform(lo[0], hi[0], n), rng.uniform(lo[1], hi[1], n),
                          np.full(n, max(float(world.lo[2]), 0.0) + K.HEIGHT / 2 + 0.01)])
centre = centre[tree.distance(centre, K.RADIUS, K.HEIGHT) > 0.01]     # not inside a crate
m = len(centre)

near = tree.near(centre, K.RADIUS, K.HEIGHT, 5.0)
print(f"{m} characters: {near.counts.mean():.1f} triangles within 5 units each on average")

yaw = rng.uniform(0, 2 * np.pi, m)
run = np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(m)])
sw = tree.sweep(centre, run, 144.0 / 30, K.RADIUS, K.HEIGHT, K.SKIN_WIDTH / 8)
print(f"a run tick (4.8 units): {int((sw.triangle >= 0).sum())} stopped by a wall or crate, "
      f"shortest run {sw.travel.min():.3f}")

probe = centre - [0.0, 0.0, K.HEIGHT / 2 - K.PROBE_RISE + K.PROBE_GROUND / 2]
grounded = tree.overlaps(probe, K.PROBE_RADIUS, K.PROBE_GROUND + 2 * K.PROBE_RADIUS)
print(f"grounded probe: {int(grounded.sum())} of {m} touch the floor")

cap = capsule_shape(K.RADIUS, K.HEIGHT)
worst = 0.0
for i in range(0, m, max(1, m // 20)):
    hit = world.sweep(cap, centre[i], run[i], 144.0 / 30, K.SKIN_WIDTH / 8)
    worst = max(worst, abs(hit.travel - sw.travel[i]))
print(f"against World (coal), one at a time, on {len(range(0, m, max(1, m // 20)))} of them: "
      f"largest difference in travel {worst:.2e}")
