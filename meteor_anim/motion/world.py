"""Static collision geometry and the geometric queries the controller needs.

The queries come from **coal** (the maintained fork of FCL, the Flexible Collision Library):
one call gives every triangle within a margin of a convex shape, each with its signed distance
and normal.  That is exactly what *conservative advancement* needs: a convex shape cannot reach
triangle ``i`` before it has travelled ``d_i / (u . n_i)`` along ``u`` (the separating-slab
bound, valid per triangle because each triangle is convex), so stepping by the smallest bound and
asking again is a sweep that cannot tunnel, at any speed.  The choice was measured against
python-fcl, pybullet and embreex (``benchmarks/bench_collision_libs.py``, numbers in
``docs/motion.md``): see the README.

All positions are native space (Z up, game units).  The world is static: it is built once and
only queried.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from ..errors import FormatError
from . import scene as _scene

PathLike = Union[str, "os.PathLike[str]"]
#: a 3-vector: a sequence of floats or a numpy array
Vec = Union[Sequence[float], np.ndarray]

#: contacts asked of one query; when a query fills it, the sweep falls back to the plain
#: distance bound (always safe, only slower) instead of trusting a truncated list
MAX_CONTACTS = 256
#: the widest margin one advancement step asks about; a longer motion takes several steps
MAX_MARGIN = 24.0
#: the narrowest margin a memoed query asks: a run tick at 30 ticks/s is 4.8 units (measured best
#: of 0, 3, 5, 8 in benchmarks/bench_motion.py: wider asks return more triangles, narrower miss)
MEMO_MARGIN = 5.0
#: a sweep stops refining once a step is this short
SWEEP_TOL = 1e-4
#: advancement steps per sweep before it settles for where it is (always a safe place)
MAX_SWEEP_STEPS = 24
#: below this approach speed (dot of motion and normal) a triangle is not being approached
_APPROACH_EPS = 1e-6
#: side of the square that stands in for the endless floor
ENDLESS_FLOOR_SIZE = 2.0e5


class Contact(NamedTuple):
    """One triangle near a shape: signed distance (negative = overlap), the unit normal pushing
    the shape away from the triangle, the triangle's index and its face normal."""
    distance: float
    normal: np.ndarray
    triangle: int
    face_normal: np.ndarray


class Hit(NamedTuple):
    """Result of a sweep: how far the shape went, and the contact that stopped it (or None)."""
    travel: float
    contact: Optional[Contact]
    ties: Tuple[Contact, ...]   # every contact that stopped it at the same place


def _transform(p: Vec):
    import coal
    t = coal.Transform3s()
    t.setTranslation(np.asarray(p, dtype=np.float64))
    return t


class World:
    """Triangles in native space plus a coal bounding-volume hierarchy over them.

    Build one with :meth:`load` (OBJ, glTF/GLB, STL or a JSON scene), :meth:`from_scene`
    (a parsed scene dict), :meth:`endless_floor` or the constructor (vertices, faces).
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, source: str = "<memory>") -> None:
        import coal

        v = np.ascontiguousarray(vertices, dtype=np.float64).reshape(-1, 3)
        f = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
        if len(f) == 0:
            raise ValueError("a world needs at least one triangle")
        if not np.isfinite(v).all():
            raise ValueError("world vertices must be finite")
        if f.min() < 0 or f.max() >= len(v):
            raise ValueError("world face index out of range")
        from .._budget import check as budget_check
        budget_check(len(f) * _scene.WORLD_BYTES_PER_TRIANGLE, f"{source}: a world of {len(f)} triangles",
                     f"the triangles of {source}")
        self.vertices, self.faces, self.source = v, f, source
        fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        ln = np.linalg.norm(fn, axis=1)
        keep = ln > 1e-12 * max(1.0, float(np.abs(v).max()) ** 2)
        # degenerate (zero-area) triangles have no side to stand on; they are left out
        self._tri_index = np.flatnonzero(keep)
        self.face_normals = np.zeros_like(fn)
        self.face_normals[keep] = fn[keep] / ln[keep, None]
        if not keep.any():
            raise ValueError("every world triangle has zero area")
        tris = np.ascontiguousarray(f[keep])
        # OBB volumes answer the margin queries ~20% faster than OBBRSS (measured), but coal
        # computes distances only with RSS-type volumes: one hierarchy of each
        self._bvh = _hierarchy(coal.BVHModelOBB(), v, tris)
        self._bvh_distance = _hierarchy(coal.BVHModelOBBRSS(), v, tris)
        self._tri_list = self._tri_index.tolist()
        self._face_list = [tuple(r) for r in self.face_normals.tolist()]
        self._identity = coal.Transform3s()
        self._tf = coal.Transform3s()
        self._t3 = np.zeros(3)
        self._creq = coal.CollisionRequest(coal.CollisionRequestFlag.CONTACT, MAX_CONTACTS)
        self._cres = coal.CollisionResult()
        self._breq = coal.CollisionRequest(coal.CollisionRequestFlag.NO_REQUEST, 1)
        self._bres = coal.CollisionResult()
        self._dreq = coal.DistanceRequest(True)
        self._dres = coal.DistanceResult()
        self.lo = v.min(axis=0)
        self.hi = v.max(axis=0)
        self.queries = 0    # how many library calls were made (benchmarks report it)

    # ------------------------------------------------------------------ construction
    @classmethod
    def load(cls, path: PathLike, up: Optional[str] = None, scale: Optional[float] = None) -> "World":
        """A world from a mesh file (OBJ, glTF/GLB, STL) or a JSON scene (``.json``)."""
        v, f = _scene.read_world_file(path, up, scale)
        try:
            return cls(v, f, str(path))
        except ValueError as e:        # e.g. nothing but zero-area triangles
            raise FormatError(str(e), str(path)) from None

    @classmethod
    def from_scene(cls, doc: dict, source: str = "<scene>") -> "World":
        """A world from an already-parsed JSON scene document."""
        import json
        v, f = _scene.parse_scene(json.dumps(doc), source)
        return cls(v, f, source)

    @classmethod
    def endless_floor(cls, z: float = 0.0) -> "World":
        """The default world: a floor at height ``z`` (a square 200,000 units wide)."""
        v, f = _scene.plane((0.0, 0.0, z), (0.0, 0.0, 1.0), ENDLESS_FLOOR_SIZE)
        return cls(v, f, "<endless floor>")

    @property
    def triangle_count(self) -> int:
        return int(len(self._tri_index))

    # ------------------------------------------------------------------ queries
    def _raw(self, shape, x: float, y: float, z: float, margin: float) -> Tuple[list, bool]:
        """Triangles within ``margin``: [(distance, nx, ny, nz, triangle)], complete?  Plain
        floats: this is the inner loop of every sweep."""
        import coal
        self.queries += 1
        t3 = self._t3
        t3[0], t3[1], t3[2] = x, y, z
        self._tf.setTranslation(t3)
        req, res = self._creq, self._cres
        req.security_margin = margin
        res.clear()
        n = coal.collide(shape, self._tf, self._bvh, self._identity, req, res)
        if not n:
            return [], True
        idx = self._tri_list
        out = []
        get = res.getContact     # iterating getContacts() copies the vector at every step: slow
        for i in range(n):
            c = get(i)
            nx, ny, nz = c.normal.tolist()
            d = c.penetration_depth
            if not (-1e300 < d < 1e300 and -2.0 < nx + ny + nz < 2.0):   # also false for NaN
                out.append(self._repair(shape, x, y, z, idx[c.b2]))
                continue
            out.append((d, -nx, -ny, -nz, idx[c.b2]))
        return out, n < MAX_CONTACTS

    def _repair(self, shape, x: float, y: float, z: float, tri: int) -> tuple:
        """A contact coal could not compute: a shape whose axis lies in a triangle's plane (a
        wall plane through the start point) comes back with a NaN normal and -DBL_MAX depth.
        The triangle's own plane answers instead: the normal is its face normal turned toward
        the shape's centre (the face normal itself when the centre is on the plane), the
        distance the centre's height over the plane minus the shape's reach along the normal
        (capsule: radius + half length x |n_z|; sphere: radius).  Finite, and pushes the shape
        out of the wall like any other overlap."""
        fn = self.face_normals[tri]
        a = self.vertices[self.faces[tri, 0]]
        h = float((x - a[0]) * fn[0] + (y - a[1]) * fn[1] + (z - a[2]) * fn[2])
        sign = -1.0 if h < 0.0 else 1.0
        nx, ny, nz = (sign * float(v) for v in fn)
        reach = float(getattr(shape, "radius", 0.0)) + float(getattr(shape, "halfLength", 0.0)) * abs(nz)
        return (abs(h) - reach, nx, ny, nz, tri)

    def _contact(self, raw: tuple) -> Contact:
        d, nx, ny, nz, tri = raw
        return Contact(float(d), np.array((nx, ny, nz)), int(tri), self.face_normals[tri])

    def contacts(self, shape, center: Vec, margin: float) -> Tuple[List[Contact], bool]:
        """Every triangle within ``margin`` of ``shape`` placed at ``center``.

        Returns (contacts, complete); ``complete`` is False when the list was cut at
        :data:`MAX_CONTACTS` (the caller must then not trust it to be every triangle)."""
        x, y, z = (float(v) for v in center)
        raw, complete = self._raw(shape, x, y, z, float(margin))
        return [self._contact(r) for r in raw], complete

    def overlaps(self, shape, x: float, y: float, z: float) -> bool:
        """Whether ``shape`` at (x, y, z) touches any triangle (stops at the first: cheap)."""
        import coal
        self.queries += 1
        self._tf.setTranslation(np.array((x, y, z)))
        self._bres.clear()
        return bool(coal.collide(shape, self._tf, self._bvh, self._identity, self._breq, self._bres))

    def distance(self, shape, center: Vec) -> float:
        """Smallest signed distance from ``shape`` at ``center`` to the world (negative: the
        deepest overlap with a triangle)."""
        import coal
        self.queries += 1
        self._tf.setTranslation(np.asarray(center, dtype=np.float64))
        self._dres.clear()
        d = float(coal.distance(shape, self._tf, self._bvh_distance, self._identity, self._dreq, self._dres))
        if d > 0.0:
            return d
        # coal reports 0 for a mesh it overlaps: the depth comes from the overlapping triangles
        x, y, z = _floats3(center)
        raw, _complete = self._raw(shape, x, y, z, 0.0)
        return min([r[0] for r in raw] + [0.0])

    def _near(self, shape, x: float, y: float, z: float, margin: float, memo: Optional[list]) -> Tuple[list, bool]:
        """:meth:`_raw` through a one-entry memo owned by the caller: a query at the very
        point of the caller's last one, asking no wider, is answered from it (the world is
        static).  A character standing still or walking asks at the point its last move ended
        at, so most ticks cost one library call less.  Memoed queries ask at least
        :data:`MEMO_MARGIN` wide, so the next tick's question fits."""
        if memo is None:
            return self._raw(shape, x, y, z, margin)
        if memo and memo[0] is shape and memo[1] == x and memo[2] == y and memo[3] == z and margin <= memo[4] \
                and memo[6]:
            return [r for r in memo[5] if r[0] <= margin], True
        wide = margin if margin > MEMO_MARGIN else MEMO_MARGIN
        raw, complete = self._raw(shape, x, y, z, wide)
        memo[:] = (shape, x, y, z, wide, raw, complete)
        if wide == margin:
            return raw, complete
        return [r for r in raw if r[0] <= margin], complete

    def sweep(self, shape, start: Vec, direction: Vec, length: float,
              gap: float = 0.0, memo: Optional[list] = None) -> Hit:
        """Move convex ``shape`` from ``start`` along unit ``direction`` by up to ``length``,
        stopping ``gap`` short of the first triangle it would touch (conservative advancement).

        Never passes through anything, however long the motion: every step is bounded by the
        distance to each nearby triangle divided by the speed of approach to it.  ``memo``:
        a list the caller keeps between calls (see :meth:`_near`)."""
        ux, uy, uz = _floats3(direction)
        px, py, pz = _floats3(start)
        length = float(length)
        travelled = 0.0
        near: list = []
        face = self._face_list
        for _ in range(MAX_SWEEP_STEPS):
            left = length - travelled
            if left <= 0.0:
                return _NO_HIT_CACHE(length)
            margin = (left if left < MAX_MARGIN else MAX_MARGIN) + gap
            found, complete = self._near(shape, px + travelled * ux, py + travelled * uy, pz + travelled * uz,
                                         margin, memo)
            if not found:
                step = min(left, margin - gap)
                travelled += step
                if step >= left:
                    return _NO_HIT_CACHE(length)
                continue
            limit = []
            if not complete:   # a truncated list: only the global distance is trustworthy
                d = self.distance(shape, (px + travelled * ux, py + travelled * uy, pz + travelled * uz))
                step = max(0.0, d - gap)
            else:
                step = margin - gap
                for r in found:
                    a = -(ux * r[1] + uy * r[2] + uz * r[3])
                    if a <= _APPROACH_EPS:
                        continue
                    t = (r[0] - gap) / a
                    if t < 0.0:
                        t = 0.0
                    limit.append((t, a, r))
                    if t < step:
                        step = t
            if step > left:
                step = left
            travelled += step
            near = [(a, r) for t, a, r in limit if t <= step + SWEEP_TOL]
            if near:
                near.sort(key=lambda ar: -ar[0])   # the contact met most head-on first
                first = near[0][1]
                fn = face[first[4]]
                is_face = first[1] * fn[0] + first[2] * fn[1] + first[3] * fn[2] > 1.0 - 1e-9
                if step < SWEEP_TOL or is_face or travelled >= length:
                    # a face's distance falls exactly as fast as the bound assumed: one step lands
                    return self._hit(travelled, near)
            elif travelled >= length:
                return _NO_HIT_CACHE(length)
        # out of refinements: where it is now is safe; report what held it back
        return self._hit(travelled, near) if near else Hit(travelled, None, ())

    def _hit(self, travelled: float, near: list) -> Hit:
        ties = tuple(self._contact(r) for _a, r in near)
        return Hit(travelled, ties[0], ties)

    def ray(self, origin: Vec, direction: Vec, length: float) -> Optional[float]:
        """Distance along a unit ray to the first triangle within ``length`` (a sweep of a
        sphere of radius 0.01), or None."""
        hit = self.sweep(_ray_sphere(), origin, direction, length)
        return hit.travel + _RAY_RADIUS if hit.contact is not None else None


def _hierarchy(bvh, v: np.ndarray, tris: np.ndarray):
    bvh.beginModel(len(tris), len(v))
    bvh.addVertices(v)
    bvh.addTriangles(tris)
    bvh.endModel()
    return bvh


def _floats3(v: Vec) -> Tuple[float, float, float]:
    """Three Python floats (tolist is the fast way out of a small numpy array)."""
    a = v.tolist() if isinstance(v, np.ndarray) else [float(x) for x in v]
    return a[0], a[1], a[2]


def _NO_HIT_CACHE(length: float) -> Hit:
    return Hit(length, None, ())


_RAY_SPHERE: list = []
_RAY_RADIUS = 0.01


def _ray_sphere():
    if not _RAY_SPHERE:
        import coal
        _RAY_SPHERE.append(coal.Sphere(_RAY_RADIUS))
    return _RAY_SPHERE[0]


def capsule_shape(radius: float, height: float):
    """A coal capsule standing on Z: total height ``height`` including both caps."""
    import coal
    return coal.Capsule(float(radius), float(height - 2 * radius))


def sphere_shape(radius: float):
    import coal
    return coal.Sphere(float(radius))
