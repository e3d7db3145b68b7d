"""Batched collision: a world's triangles in a bounding-volume hierarchy built once, and the
controller's capsule queries for N capsules answered in one compiled call.

The same questions :class:`~meteor_anim.motion.world.World` asks coal one shape at a time
(every triangle within a margin with its signed distance and normal; the least distance; "does
it touch anything?"; the conservative-advancement sweep), here for ``(N, 3)`` arrays of upright
capsules.  The tree (see :mod:`._bvh_kernels`) is a complete binary tree over the triangles in
Morton order: building it is one sort and two linear passes, and it takes
:data:`BYTES_PER_TRIANGLE` bytes a triangle at most (about 130 MB for a million triangles, 152 MB at worst).

Triangle indices in and out are the world's own (its faces' rows): zero-area triangles are
left out, as World leaves them out.
"""
from __future__ import annotations

import time
import weakref
from typing import TYPE_CHECKING, NamedTuple, Optional, Tuple, Union

import numpy as np

from . import _bvh_kernels as _k

if TYPE_CHECKING:
    from .world import World

#: contacts one capsule keeps per query (as World's MAX_CONTACTS: a fuller list is cut and
#: marked incomplete, and a sweep then falls back to the exact least distance)
MAX_CONTACTS = 256
#: the tree's memory, bytes a triangle at most (plus 144 for a world of a few triangles):
#: corners in tree order (72), face normals (24), the world's index (8) and the node boxes
#: (48 bytes a node: a leaf holds 4 triangles, the padding of the leaves to a power of two at
#: most doubles them, and a complete tree has twice as many nodes as leaves: 48)
BYTES_PER_TRIANGLE = 72 + 24 + 8 + 48

#: tied contacts a sweep reports per capsule (more are counted in ``ties``, not kept)
MAX_TIES = 16

ArrayLike = Union[np.ndarray, "list[list[float]]"]


class Near(NamedTuple):
    """Every triangle within the margin of each capsule (row i: its first ``counts[i]`` entries,
    at most ``MAX_CONTACTS``; ``complete[i]`` False when there were more).  ``distance`` and
    ``normal`` are the tree's scratch rows: the next query overwrites them (copy to keep)."""
    distance: np.ndarray   # (N, K) signed (negative: overlap)
    normal: np.ndarray     # (N, K, 3) unit, pushing the capsule away from the triangle
    triangle: np.ndarray   # (N, K) the world's triangle index
    counts: np.ndarray     # (N,)
    complete: np.ndarray   # (N,) bool


class Sweeps(NamedTuple):
    """Sweeps of N capsules: how far each went and what stopped it (``triangle`` -1: nothing);
    ``ties[i]`` contacts stopped it at the same place, the first ``near.counts[i]`` of them
    (at most :data:`MAX_TIES`) in row i of ``near``, most head-on first."""
    travel: np.ndarray     # (N,)
    triangle: np.ndarray   # (N,)
    normal: np.ndarray     # (N, 3)
    ties: np.ndarray       # (N,)
    near: Near


def _rows(a: ArrayLike, name: str) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=np.float64)
    if out.ndim == 1 and out.shape[0] == 3:
        out = out.reshape(1, 3)
    if out.ndim != 2 or out.shape[1] != 3 or not np.isfinite(out).all():
        raise ValueError(f"{name} must be (N, 3) finite numbers, got shape {out.shape}")
    return out


def _per_row(a: Union[float, np.ndarray], n: int, name: str) -> np.ndarray:
    out = np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=np.float64), (n,)))
    if not np.isfinite(out).all() or (out < 0).any():
        raise ValueError(f"{name} must be finite and >= 0")
    return out


class TriangleTree:
    """The hierarchy over a triangle soup (``vertices`` (V, 3), ``faces`` (F, 3)); ``keep``:
    the rows of ``faces`` to use (default: those of nonzero area, as World keeps them)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, keep: Optional[np.ndarray] = None) -> None:
        t0 = time.perf_counter()
        v = np.ascontiguousarray(vertices, dtype=np.float64).reshape(-1, 3)
        f = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
        if not np.isfinite(v).all():
            raise ValueError("vertices must be finite")
        if len(f) and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError("face index out of range")
        fnorm = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        ln = np.linalg.norm(fnorm, axis=1)
        if keep is None:
            keep = np.flatnonzero(ln > 1e-12 * max(1.0, float(np.abs(v).max(initial=0.0)) ** 2))
        keep = np.asarray(keep, dtype=np.int64)
        if len(keep) == 0:
            raise ValueError("a tree needs at least one triangle of nonzero area")
        fk = np.ascontiguousarray(f[keep])
        codes = _k.morton_codes(v, fk)
        order = np.argsort(codes, kind="stable")
        leaves = 1
        while leaves * _k.LEAF < len(fk):
            leaves *= 2
        self.tri = np.empty((len(fk), 9))
        self.lo = np.empty((2 * leaves - 1, 3))
        self.hi = np.empty((2 * leaves - 1, 3))
        _k.fill_tree(v, fk, order, self.tri, self.lo, self.hi)
        #: the world's index of each triangle in tree order
        self.index = keep[order]
        self.face_normals = np.ascontiguousarray(fnorm[self.index] / ln[self.index, None])
        self._rows: Optional[Tuple[np.ndarray, np.ndarray, np.ndarray]] = None
        self.build_seconds = time.perf_counter() - t0

    @property
    def triangle_count(self) -> int:
        return int(len(self.index))

    @property
    def nbytes(self) -> int:
        """Bytes the tree holds (see :data:`BYTES_PER_TRIANGLE`)."""
        return int(self.tri.nbytes + self.lo.nbytes + self.hi.nbytes + self.index.nbytes + self.face_normals.nbytes)

    # ------------------------------------------------------------------ queries
    def near(self, centers: ArrayLike, radius: float, height: float, margin: Union[float, np.ndarray],
             max_contacts: int = MAX_CONTACTS) -> Near:
        """Every triangle within ``margin`` of each upright capsule (``radius``, total
        ``height`` with both caps) centred at a row of ``centers``."""
        c = _rows(centers, "centers")
        n = len(c)
        m = _per_row(margin, n, "margin")
        half = _half(radius, height)
        d, nn, t = self._scratch(n, max_contacts)
        count = np.empty(n, np.int64)
        _k.near_many(self.tri, self.lo, self.hi, self.face_normals, c, half, float(radius), m, d, nn, t, count)
        complete = count <= max_contacts
        count = np.minimum(count, max_contacts)
        return Near(d, nn, self._world_index(t, count), count, complete)

    def distance(self, centers: ArrayLike, radius: float, height: float) -> np.ndarray:
        """Least signed distance from each capsule to the triangles (negative: overlap)."""
        c = _rows(centers, "centers")
        out = np.empty(len(c))
        _k.distance_many(self.tri, self.lo, self.hi, c, _half(radius, height), float(radius), np.inf, out)
        return out

    def overlaps(self, centers: ArrayLike, radius: float, height: float) -> np.ndarray:
        """Whether each capsule touches any triangle (stops at the first)."""
        c = _rows(centers, "centers")
        out = np.empty(len(c), np.bool_)
        _k.overlaps_many(self.tri, self.lo, self.hi, c, _half(radius, height), float(radius), out)
        return out

    def sweep(self, starts: ArrayLike, directions: ArrayLike, lengths: Union[float, np.ndarray],
              radius: float, height: float, gap: float = 0.0, max_contacts: int = MAX_CONTACTS) -> Sweeps:
        """:meth:`World.sweep <meteor_anim.motion.world.World.sweep>` for N capsules at once:
        each moves from its start along its unit direction by up to its length, stopping
        ``gap`` short of the first triangle it would touch; none passes through anything."""
        from .world import MAX_MARGIN, MAX_SWEEP_STEPS, SWEEP_TOL
        s = _rows(starts, "starts")
        n = len(s)
        u = _rows(directions, "directions")
        if len(u) != n:
            raise ValueError(f"directions: {len(u)} rows for {n} starts")
        ln = _per_row(lengths, n, "lengths")
        d = np.empty((n, MAX_TIES))
        nn = np.empty((n, MAX_TIES, 3))
        t = np.zeros((n, MAX_TIES), np.int64)
        travel = np.empty(n)
        hit = np.empty(n, np.int64)
        hn = np.empty((n, 3))
        ties = np.empty(n, np.int64)
        _k.sweep_many(self.tri, self.lo, self.hi, self.face_normals, s, u, ln, float(gap), _half(radius, height),
                      float(radius), MAX_MARGIN, SWEEP_TOL, MAX_SWEEP_STEPS, int(max_contacts), d, nn, t, travel, hit,
                      hn, ties)
        kept = np.minimum(ties, MAX_TIES)
        near = Near(d, nn, self._world_index(t, kept), kept, ties <= MAX_TIES)
        tri = np.where(hit >= 0, self.index[np.maximum(hit, 0)], -1)
        return Sweeps(travel, tri, hn, ties, near)

    def _scratch(self, n: int, k: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The kernels' (n, k) contact rows, kept between calls: fresh arrays of 256 contacts
        for 1,000 capsules are 10 MB, and the page faults of touching them cost more than the
        queries (measured: 15 -> 6.5 us a query)."""
        have = self._rows
        if have is None or have[0].shape[0] < n or have[0].shape[1] != k:
            have = self._rows = (np.empty((n, k)), np.empty((n, k, 3)), np.zeros((n, k), np.int64))
        return have[0][:n], have[1][:n], have[2][:n]

    def _world_index(self, t: np.ndarray, count: np.ndarray) -> np.ndarray:
        valid = np.arange(t.shape[1])[None, :] < count[:, None]
        return np.where(valid, self.index[np.where(valid, t, 0)], -1)


def _half(radius: float, height: float) -> float:
    if not (np.isfinite(radius) and radius > 0 and np.isfinite(height) and height >= 2 * radius):
        raise ValueError(f"a capsule needs radius > 0 and height >= 2 * radius, got {radius!r}, {height!r}")
    return (float(height) - 2.0 * float(radius)) / 2.0


_TREES: "weakref.WeakKeyDictionary[object, TriangleTree]" = weakref.WeakKeyDictionary()


def tree_of(world: "object") -> TriangleTree:
    """The tree of a :class:`~meteor_anim.motion.world.World`, built on first use and kept
    while the world lives (the world is static)."""
    tree = _TREES.get(world)
    if tree is None:
        w = world
        tree = _TREES[world] = TriangleTree(w.vertices, w.faces, w._tri_index)  # type: ignore[attr-defined]
    return tree


# ---------------------------------------------------------------------------- one at a time
def _capsule_of(shape: object) -> Tuple[float, float]:
    """(radius, total height) of the coal capsule or sphere the controller passes."""
    r = float(shape.radius)  # type: ignore[attr-defined]
    half = float(getattr(shape, "halfLength", 0.0))
    return r, 2.0 * half + 2.0 * r


class TreeWorld:
    """A :class:`~meteor_anim.motion.world.World` whose queries (``contacts``, ``distance``,
    ``overlaps``, ``sweep``, ``ray``) are answered by the tree instead of coal, one capsule a
    call: the per-body controller on the batched engine, to compare trajectories with coal's
    (``docs/motion.md``).  Build with :meth:`of`."""

    @staticmethod
    def of(world: "World") -> "World":
        from .world import Contact, Hit, World

        class _TreeWorld(World):
            def _raw(self, shape, x, y, z, margin):
                self.queries += 1
                r, h = _capsule_of(shape)
                c = self._tw_c
                c[0, 0], c[0, 1], c[0, 2] = x, y, z
                res = self._tw.near(c, r, h, margin)
                n = int(res.counts[0])
                d, nn, t = res.distance[0], res.normal[0], res.triangle[0]
                return ([(float(d[k]), float(nn[k, 0]), float(nn[k, 1]), float(nn[k, 2]), int(t[k]))
                         for k in range(n)], bool(res.complete[0]))

            def overlaps(self, shape, x, y, z):
                self.queries += 1
                r, h = _capsule_of(shape)
                c = self._tw_c
                c[0, 0], c[0, 1], c[0, 2] = x, y, z
                return bool(self._tw.overlaps(c, r, h)[0])

            def distance(self, shape, center):
                self.queries += 1
                r, h = _capsule_of(shape)
                return float(self._tw.distance(np.asarray(center, dtype=np.float64).reshape(1, 3), r, h)[0])

            def sweep(self, shape, start, direction, length, gap=0.0, memo=None):
                self.queries += 1
                r, h = _capsule_of(shape)
                s = self._tw.sweep(np.asarray(start, dtype=np.float64).reshape(1, 3),
                                   np.asarray(direction, dtype=np.float64).reshape(1, 3), float(length), r, h, gap)
                if s.triangle[0] < 0:
                    return Hit(float(s.travel[0]), None, ())
                ties = tuple(Contact(float(s.near.distance[0, k]), s.near.normal[0, k].copy(),
                                     int(s.near.triangle[0, k]), self.face_normals[int(s.near.triangle[0, k])])
                             for k in range(int(s.near.counts[0])))
                return Hit(float(s.travel[0]), ties[0], ties)

        tw = _TreeWorld(world.vertices, world.faces, world.source + " (tree)")
        tw._tw = tree_of(tw)  # type: ignore[attr-defined]
        tw._tw_c = np.zeros((1, 3))  # type: ignore[attr-defined]
        return tw
