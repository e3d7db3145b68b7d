"""Compiled (numba) kernels behind :mod:`meteor_anim.motion.bvh`: an implicit bounding-volume
hierarchy over a static triangle world and exact capsule queries for many capsules in one call.

The tree is a complete binary tree in heap order (node ``i`` has children ``2i+1`` and
``2i+2``) over the triangles sorted by the Morton code of their centroids, :data:`LEAF`
triangles a leaf: no pointers, no per-node allocation, built in one sort and one bottom-up
pass.  A capsule query walks it with a fixed stack and tests each triangle in the leaves its
box (inflated by radius and margin) overlaps, so its cost follows the triangles near the
capsule, not the world's size.

Capsule-triangle distance is exact: the distance between the capsule's axis segment and the
triangle (the least of the two end points against the triangle and the segment against the
three edges, or 0 when the segment crosses the triangle) less the radius, with the normal
from the triangle's closest point to the axis's.  That is the quantity coal's GJK computes
for a capsule (an inflated segment) against a triangle, so the two agree to GJK's tolerance
(the property tests in ``tests/motion/test_bvh.py`` check 1e-6).

No ``fastmath``: the results must not depend on how LLVM reorders the sums.
"""
from __future__ import annotations

import math
from typing import Literal, TypedDict

import numba
import numpy as np
from numba import njit

if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # the pure-Python kernels would take minutes
    raise ImportError("numba JIT disabled (NUMBA_DISABLE_JIT=1)")

class _JitOptions(TypedDict):
    cache: bool
    error_model: Literal["python", "numpy"]
    nogil: bool


_JIT: _JitOptions = dict(cache=True, error_model="numpy", nogil=True)

#: triangles a leaf of the tree holds
LEAF = 4
#: deepest tree walked (a complete tree of 2**40 leaves is far beyond any world)
STACK = 64
#: a sweep's settings, as World.sweep's (kept equal by tests/motion/test_bvh.py)
APPROACH_EPS = 1e-6


# ------------------------------------------------------------------------------- build
@njit(**_JIT)
def _spread(x):
    """The 21 low bits of x spread to every third bit (a Morton code's one axis)."""
    x = x & np.uint64(0x1FFFFF)
    x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    x = (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)
    return x


@njit(**_JIT)
def morton_codes(v, f):
    """The 63-bit Morton code of each triangle's centroid in the world's box."""
    n = f.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = v[0, k]
        hi[k] = v[0, k]
    for i in range(v.shape[0]):
        for k in range(3):
            if v[i, k] < lo[k]:
                lo[k] = v[i, k]
            if v[i, k] > hi[k]:
                hi[k] = v[i, k]
    # one scale for the three axes (a cube round the world): a level is flat, and scaling its
    # few units of height to the full 21 bits would sort it by height first (measured on the
    # million-triangle terrain: queries 2.5x slower than on a 10,000-triangle one)
    ext = max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2])
    s = 2097151.0 / ext if ext > 0.0 else 0.0
    scale = np.empty(3)
    for k in range(3):
        scale[k] = s
    out = np.empty(n, np.uint64)
    for t in range(n):
        code = np.uint64(0)
        for k in range(3):
            c = (v[f[t, 0], k] + v[f[t, 1], k] + v[f[t, 2], k]) / 3.0
            q = (c - lo[k]) * scale[k]
            if q < 0.0:
                q = 0.0
            if q > 2097151.0:
                q = 2097151.0
            code |= _spread(np.uint64(q)) << np.uint64(k)
        out[t] = code
    return out


@njit(**_JIT)
def fill_tree(v, f, order, tri, lo, hi):
    """Triangles in tree order (``tri``: (T, 9) corners a, b, c) and every node's box.

    ``lo``/``hi`` are (2P - 1, 3) for P leaves (a power of two); leaves past the triangles
    get an empty box (lo > hi), which no query overlaps."""
    n = order.shape[0]
    nodes = lo.shape[0]
    leaves = (nodes + 1) // 2
    first_leaf = leaves - 1
    for s in range(n):
        t = order[s]
        for c in range(3):
            for k in range(3):
                tri[s, 3 * c + k] = v[f[t, c], k]
    for j in range(leaves):
        node = first_leaf + j
        for k in range(3):
            lo[node, k] = np.inf
            hi[node, k] = -np.inf
        for s in range(j * LEAF, min((j + 1) * LEAF, n)):
            for c in range(3):
                for k in range(3):
                    x = tri[s, 3 * c + k]
                    if x < lo[node, k]:
                        lo[node, k] = x
                    if x > hi[node, k]:
                        hi[node, k] = x
    for node in range(first_leaf - 1, -1, -1):
        a, b = 2 * node + 1, 2 * node + 2
        for k in range(3):
            lo[node, k] = min(lo[a, k], lo[b, k])
            hi[node, k] = max(hi[a, k], hi[b, k])


# ------------------------------------------------------------------------------- geometry
@njit(inline="always", **_JIT)
def _closest_on_triangle(px, py, pz, t):
    """The point of triangle ``t`` (9 floats) nearest (px, py, pz) (Voronoi regions)."""
    ax, ay, az = t[0], t[1], t[2]
    bx, by, bz = t[3], t[4], t[5]
    cx, cy, cz = t[6], t[7], t[8]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        w = d1 / (d1 - d3)
        return ax + w * abx, ay + w * aby, az + w * abz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
    den = 1.0 / (va + vb + vc)
    v = vb * den
    w = vc * den
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w


@njit(inline="always", **_JIT)
def _segments(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    """Closest points of segments p1q1 and p2q2: (s point, t point) as 6 floats."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-300
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            den = a * e - b * b
            s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 0.0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    return (p1x + d1x * s, p1y + d1y * s, p1z + d1z * s, p2x + d2x * t, p2y + d2y * t, p2z + d2z * t)


@njit(inline="always", **_JIT)
def _crossing(p0x, p0y, p0z, p1x, p1y, p1z, t):
    """Whether segment p0p1 crosses triangle ``t`` (touching counts)."""
    ax, ay, az = t[0], t[1], t[2]
    e1x, e1y, e1z = t[3] - ax, t[4] - ay, t[5] - az
    e2x, e2y, e2z = t[6] - ax, t[7] - ay, t[8] - az
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    s0 = nx * (p0x - ax) + ny * (p0y - ay) + nz * (p0z - az)
    s1 = nx * (p1x - ax) + ny * (p1y - ay) + nz * (p1z - az)
    if (s0 > 0.0 and s1 > 0.0) or (s0 < 0.0 and s1 < 0.0) or s0 == s1:
        return False
    w = s0 / (s0 - s1)
    x, y, z = p0x + w * (p1x - p0x), p0y + w * (p1y - p0y), p0z + w * (p1z - p0z)
    qx, qy, qz = _closest_on_triangle(x, y, z, t)
    dx, dy, dz = x - qx, y - qy, z - qz
    return dx * dx + dy * dy + dz * dz <= 1e-24 * (nx * nx + ny * ny + nz * nz + 1.0)


@njit(inline="always", **_JIT)
def segment_triangle(p0x, p0y, p0z, p1x, p1y, p1z, t):
    """(distance, point on segment, point on triangle) of segment p0p1 and triangle ``t``;
    distance 0 (the points the crossing's) when the segment crosses it."""
    bsx, bsy, bsz = _closest_on_triangle(p0x, p0y, p0z, t)
    best = (p0x - bsx) ** 2 + (p0y - bsy) ** 2 + (p0z - bsz) ** 2
    sx, sy, sz, tx, ty, tz = p0x, p0y, p0z, bsx, bsy, bsz
    qx, qy, qz = _closest_on_triangle(p1x, p1y, p1z, t)
    d = (p1x - qx) ** 2 + (p1y - qy) ** 2 + (p1z - qz) ** 2
    if d < best:
        best, sx, sy, sz, tx, ty, tz = d, p1x, p1y, p1z, qx, qy, qz
    for e in range(3):
        a = 3 * e
        b = 3 * ((e + 1) % 3)
        ux, uy, uz, vx, vy, vz = _segments(p0x, p0y, p0z, p1x, p1y, p1z,
                                           t[a], t[a + 1], t[a + 2], t[b], t[b + 1], t[b + 2])
        d = (ux - vx) ** 2 + (uy - vy) ** 2 + (uz - vz) ** 2
        if d < best:
            best, sx, sy, sz, tx, ty, tz = d, ux, uy, uz, vx, vy, vz
    if best > 0.0 and _crossing(p0x, p0y, p0z, p1x, p1y, p1z, t):
        best = 0.0
    return math.sqrt(best), sx, sy, sz, tx, ty, tz


@njit(inline="always", **_JIT)
def _depth(p0x, p0y, p0z, p1x, p1y, p1z, t):
    """Penetration depth of a segment crossing triangle ``t`` and the unit direction moving the
    segment out by it: the least overlap over the faces of their Minkowski difference (a
    prism: the triangle's normal and the segment crossed with each edge), the exact
    translational depth of two convex polytopes."""
    sx, sy, sz = p1x - p0x, p1y - p0y, p1z - p0z
    best = np.inf
    bx = by = bz = 0.0
    for axis in range(4):
        if axis == 0:
            e1x, e1y, e1z = t[3] - t[0], t[4] - t[1], t[5] - t[2]
            e2x, e2y, e2z = t[6] - t[0], t[7] - t[1], t[8] - t[2]
        else:
            a = 3 * (axis - 1)
            b = 3 * (axis % 3)
            e1x, e1y, e1z = sx, sy, sz
            e2x, e2y, e2z = t[b] - t[a], t[b + 1] - t[a + 1], t[b + 2] - t[a + 2]
        ax = e1y * e2z - e1z * e2y
        ay = e1z * e2x - e1x * e2z
        az = e1x * e2y - e1y * e2x
        ln = math.sqrt(ax * ax + ay * ay + az * az)
        if ln < 1e-12:
            continue
        ax, ay, az = ax / ln, ay / ln, az / ln
        s0 = p0x * ax + p0y * ay + p0z * az
        s1 = p1x * ax + p1y * ay + p1z * az
        smin, smax = min(s0, s1), max(s0, s1)
        t0 = t[0] * ax + t[1] * ay + t[2] * az
        t1 = t[3] * ax + t[4] * ay + t[5] * az
        t2 = t[6] * ax + t[7] * ay + t[8] * az
        tmin, tmax = min(t0, t1, t2), max(t0, t1, t2)
        up = tmax - smin              # moving the segment along +axis
        down = smax - tmin            # ... along -axis
        if up < best:
            best, bx, by, bz = up, ax, ay, az
        if down < best:
            best, bx, by, bz = down, -ax, -ay, -az
    if best == np.inf:
        best = 0.0
    return best, bx, by, bz


@njit(inline="always", **_JIT)
def _box_misses(t, bx0, by0, bz0, bx1, by1, bz1):
    """Whether triangle ``t``'s own box misses the query box (a cheap test before the exact one)."""
    return (max(t[0], t[3], t[6]) < bx0 or min(t[0], t[3], t[6]) > bx1
            or max(t[1], t[4], t[7]) < by0 or min(t[1], t[4], t[7]) > by1
            or max(t[2], t[5], t[8]) < bz0 or min(t[2], t[5], t[8]) > bz1)


@njit(inline="always", **_JIT)
def _box_overlaps(lo, hi, node, bx0, by0, bz0, bx1, by1, bz1):
    return not (lo[node, 0] > bx1 or hi[node, 0] < bx0 or lo[node, 1] > by1 or hi[node, 1] < by0
                or lo[node, 2] > bz1 or hi[node, 2] < bz0)


@njit(inline="always", **_JIT)
def _near(tri, lo, hi, fn, cx, cy, cz, half, radius, margin, out_d, out_n, out_t, row, stack):
    """Every triangle whose distance to the upright capsule at (cx, cy, cz) is at most
    ``margin``: into row ``row`` of the out arrays, in tree order.  Returns how many there are
    (more than the row holds: the row is full and the rest were counted, not kept)."""
    reach = radius + margin
    p0z, p1z = cz - half, cz + half
    bx0, by0, bz0 = cx - reach, cy - reach, p0z - reach
    bx1, by1, bz1 = cx + reach, cy + reach, p1z + reach
    nodes = lo.shape[0]
    first_leaf = (nodes + 1) // 2 - 1
    ntri = tri.shape[0]
    cap = out_d.shape[1]
    found = 0
    top = 0
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        if not _box_overlaps(lo, hi, node, bx0, by0, bz0, bx1, by1, bz1):
            continue
        if node < first_leaf:
            stack[top] = 2 * node + 2
            stack[top + 1] = 2 * node + 1
            top += 2
            continue
        s0 = (node - first_leaf) * LEAF
        for s in range(s0, min(s0 + LEAF, ntri)):
            t = tri[s]
            if _box_misses(t, bx0, by0, bz0, bx1, by1, bz1):
                continue
            d, sx, sy, sz, qx, qy, qz = segment_triangle(cx, cy, p0z, cx, cy, p1z, t)
            dist = d - radius
            if dist > margin:
                continue
            if found < cap:
                out_d[row, found] = dist
                out_t[row, found] = s
                if d > 0.0:
                    # normalised after scaling by the largest component: a distance of 1e-161
                    # squares to a subnormal, and dividing by its root is off by 1e-3
                    nx, ny, nz = sx - qx, sy - qy, sz - qz
                    m = max(abs(nx), abs(ny), abs(nz))
                    nx, ny, nz = nx / m, ny / m, nz / m
                    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
                    out_n[row, found, 0] = nx / ln
                    out_n[row, found, 1] = ny / ln
                    out_n[row, found, 2] = nz / ln
                else:
                    # the axis crosses the triangle: the penetration depth (coal answers with EPA)
                    pd, nx, ny, nz = _depth(cx, cy, p0z, cx, cy, p1z, t)
                    out_d[row, found] = -pd - radius
                    out_n[row, found, 0] = nx
                    out_n[row, found, 1] = ny
                    out_n[row, found, 2] = nz
            found += 1
    return found


@njit(**_JIT)
def near_many(tri, lo, hi, fn, centers, half, radius, margins, out_d, out_n, out_t, counts):
    """:func:`_near` for every row of ``centers`` (N, 3) with its margin: one call."""
    stack = np.empty(STACK, np.int64)
    for i in range(centers.shape[0]):
        counts[i] = _near(tri, lo, hi, fn, centers[i, 0], centers[i, 1], centers[i, 2], half, radius,
                          margins[i], out_d, out_n, out_t, i, stack)


@njit(**_JIT)
def distance_many(tri, lo, hi, centers, half, radius, cutoff, out):
    """Least signed distance from each capsule to the world, or ``cutoff`` when nothing is
    nearer (a best-first bound keeps the walk to the boxes that could hold a nearer one)."""
    stack = np.empty(STACK, np.int64)
    nodes = lo.shape[0]
    first_leaf = (nodes + 1) // 2 - 1
    ntri = tri.shape[0]
    for i in range(centers.shape[0]):
        cx, cy, cz = centers[i, 0], centers[i, 1], centers[i, 2]
        p0z, p1z = cz - half, cz + half
        best = cutoff
        stack[0] = 0
        top = 1
        while top > 0:
            top -= 1
            node = stack[top]
            reach = radius + best if best > -radius else 0.0
            if not _box_overlaps(lo, hi, node, cx - reach, cy - reach, p0z - reach,
                                 cx + reach, cy + reach, p1z + reach):
                continue
            if node < first_leaf:
                stack[top] = 2 * node + 2
                stack[top + 1] = 2 * node + 1
                top += 2
                continue
            s0 = (node - first_leaf) * LEAF
            for s in range(s0, min(s0 + LEAF, ntri)):
                d = segment_triangle(cx, cy, p0z, cx, cy, p1z, tri[s])[0]
                d = d - radius if d > 0.0 else -_depth(cx, cy, p0z, cx, cy, p1z, tri[s])[0] - radius
                if d < best:
                    best = d
        out[i] = best


@njit(**_JIT)
def overlaps_many(tri, lo, hi, centers, half, radius, out):
    """Whether each capsule touches any triangle (distance <= 0); stops at the first."""
    stack = np.empty(STACK, np.int64)
    nodes = lo.shape[0]
    first_leaf = (nodes + 1) // 2 - 1
    ntri = tri.shape[0]
    for i in range(centers.shape[0]):
        cx, cy, cz = centers[i, 0], centers[i, 1], centers[i, 2]
        p0z, p1z = cz - half, cz + half
        hit = False
        stack[0] = 0
        top = 1
        while top > 0 and not hit:
            top -= 1
            node = stack[top]
            if not _box_overlaps(lo, hi, node, cx - radius, cy - radius, p0z - radius,
                                 cx + radius, cy + radius, p1z + radius):
                continue
            if node < first_leaf:
                stack[top] = 2 * node + 2
                stack[top + 1] = 2 * node + 1
                top += 2
                continue
            s0 = (node - first_leaf) * LEAF
            for s in range(s0, min(s0 + LEAF, ntri)):
                if segment_triangle(cx, cy, p0z, cx, cy, p1z, tri[s])[0] <= radius:
                    hit = True
                    break
        out[i] = hit


@njit(**_JIT)
def sweep_many(tri, lo, hi, fn, starts, dirs, lengths, gap, half, radius, max_margin, tol, max_steps, cap,
               tie_d, tie_n, tie_t, travel, hit_tri, hit_n, ties):
    """Conservative advancement for every capsule (row i: from ``starts[i]`` along unit
    ``dirs[i]`` by up to ``lengths[i]``, stopping ``gap`` short), World.sweep's rule for rule:
    each step is the least of ``(d_k - gap) / (u . -n_k)`` over the triangles ``k`` within the
    step's margin, so no step passes through anything.

    Out: ``travel[i]``; ``hit_tri[i]`` (tree order; -1: nothing met) with its normal, and
    ``ties[i]`` how many contacts stopped it at the same place, the first of them (at most
    the rows of ``tie_*`` hold) in row i of ``tie_*``, most head-on first.  A step whose list
    of ``cap`` contacts overflowed falls back to the exact least distance (always safe), as
    World.sweep does.  One capsule's contacts at a time, in a buffer of its own (small: it
    stays in the cache)."""
    stack = np.empty(STACK, np.int64)
    buf_d = np.empty((1, cap))
    buf_n = np.empty((1, cap, 3))
    buf_t = np.empty((1, cap), np.int64)
    keep = tie_d.shape[1]
    lim_t = np.empty(cap)
    lim_a = np.empty(cap)
    one = np.empty((1, 3))
    dout = np.empty(1)
    for i in range(starts.shape[0]):
        ux, uy, uz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        px, py, pz = starts[i, 0], starts[i, 1], starts[i, 2]
        length = lengths[i]
        moved = 0.0
        nties = 0
        for _ in range(max_steps):
            left = length - moved
            if left <= 0.0:
                moved = length
                nties = 0
                break
            margin = (left if left < max_margin else max_margin) + gap
            qx, qy, qz = px + moved * ux, py + moved * uy, pz + moved * uz
            found = _near(tri, lo, hi, fn, qx, qy, qz, half, radius, margin, buf_d, buf_n, buf_t, 0, stack)
            if found == 0:      # (the row keeps the last ties: what held it back before)
                step = min(left, margin - gap)
                moved += step
                if step >= left:
                    moved = length
                    nties = 0
                    break
                continue
            kept = found if found < cap else cap
            if found > cap:
                one[0, 0], one[0, 1], one[0, 2] = qx, qy, qz
                distance_many(tri, lo, hi, one, half, radius, np.inf, dout)
                step = max(0.0, dout[0] - gap)
            else:
                step = margin - gap
            for k in range(kept):
                a = -(ux * buf_n[0, k, 0] + uy * buf_n[0, k, 1] + uz * buf_n[0, k, 2])
                lim_a[k] = a
                if a <= APPROACH_EPS:
                    lim_t[k] = np.inf
                    continue
                t = (buf_d[0, k] - gap) / a
                if t < 0.0:
                    t = 0.0
                lim_t[k] = t
                if found <= cap and t < step:
                    step = t
            if step > left:
                step = left
            moved += step
            # the contacts that stop it here, most head-on first (stable: tree order in ties)
            nties = 0
            for k in range(kept):
                if lim_t[k] <= step + tol:
                    # insertion by -a into the front of the row (a swap keeps the rest intact)
                    j = nties
                    _swap(buf_d, buf_n, buf_t, lim_a, lim_t, 0, k, j)
                    while j > 0 and lim_a[j - 1] < lim_a[j]:
                        _swap(buf_d, buf_n, buf_t, lim_a, lim_t, 0, j - 1, j)
                        j -= 1
                    nties += 1
            if nties > 0:
                # World.sweep also ends at once on a contact whose normal is its face's ("a
                # face's distance falls as fast as the bound: one step lands"); but the
                # closest point may leave the face during the step (over a crate's rim), and
                # coal's normals, never exactly a face's, hide that: here the next query settles it
                if step < tol or moved >= length:
                    break
            elif moved >= length:
                moved = length
                break
        travel[i] = moved
        ties[i] = nties
        for k in range(min(nties, keep)):
            tie_d[i, k] = buf_d[0, k]
            tie_t[i, k] = buf_t[0, k]
            for j in range(3):
                tie_n[i, k, j] = buf_n[0, k, j]
        if nties > 0:
            hit_tri[i] = buf_t[0, 0]
            hit_n[i, 0], hit_n[i, 1], hit_n[i, 2] = buf_n[0, 0, 0], buf_n[0, 0, 1], buf_n[0, 0, 2]
        else:
            hit_tri[i] = -1
            hit_n[i, 0] = hit_n[i, 1] = hit_n[i, 2] = 0.0


@njit(inline="always", **_JIT)
def _swap(buf_d, buf_n, buf_t, lim_a, lim_t, i, a, b):
    if a == b:
        return
    buf_d[i, a], buf_d[i, b] = buf_d[i, b], buf_d[i, a]
    buf_t[i, a], buf_t[i, b] = buf_t[i, b], buf_t[i, a]
    for k in range(3):
        buf_n[i, a, k], buf_n[i, b, k] = buf_n[i, b, k], buf_n[i, a, k]
    lim_a[a], lim_a[b] = lim_a[b], lim_a[a]
    lim_t[a], lim_t[b] = lim_t[b], lim_t[a]
