"""CharacterController: a capsule that collides and slides through a static World.

Same contract as the game's (Unity/PhysX) controller: ``move(delta)`` tries the whole
displacement, returns what was actually made, the collision flags (below, sides, above) and
the normals of what it touched.  The logic, written here over the world's sweep query:

* **three passes**, as PhysX does: up (the rising part of the move), side (the horizontal part,
  colliding and sliding), down (the falling part); each collides and slides.
* **flags by the contact normal**, whichever pass met it: ``ABOVE`` (a ceiling) only when the
  normal points down more steeply than the slope limit (``n_z < -cos 45°``: a ceiling is a
  floor upside down), ``BELOW`` only when it points up by more than :data:`WALL_NZ` (a walkable
  slope in the side pass), ``SIDES`` for everything between.  A vertical face's contact normal
  is never exactly horizontal (coal reports e.g. (0, 1, -2.7e-5)), so "which pass met it" alone
  would call a wall the capsule rises along a ceiling (a jump against a wall stopped dead) and
  one it falls along the ground (held at -100 units/s like standing).
* **slopes**: a surface is walkable when both its face normal and the contact normal are within
  the slope limit of +Z.  The side pass slides along walkable surfaces (so it walks up them) and
  only horizontally along the rest (so it cannot climb them); the down pass stops on walkable
  surfaces and slides down the rest (so a character on a steep slope slides off).
* **steps**: when a grounded move is blocked by a wall, it is tried again raised by the step
  offset and lowered after; it is kept if it went further and came down on walkable ground.
* **continuous**: every pass is a sweep (conservative advancement), so nothing is tunnelled at
  any speed, and the capsule stops ``gap`` (skin width / 8 = 0.01) short of what it meets.

Native space, Z up; ``position`` is the feet (the bottom of the capsule).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np

from . import constants as K
from .world import Vec, Contact, World, capsule_shape, sphere_shape

#: slides per pass (each a sweep); three planes are a corner, a fourth changes nothing
MAX_SLIDES = 4
#: displacements shorter than this are not attempted
_MIN_MOVE = 1e-7
_UP = np.array([0.0, 0.0, 1.0])
#: a contact normal with |z| up to this (about 2.9 degrees off horizontal) is a wall in every
#: pass: far above the noise of a vertical face's normal (~1e-4), far below any slope a capsule
#: stands or slides on; ground (BELOW) needs more, a ceiling (ABOVE) needs -cos(slope limit)
WALL_NZ = 0.05


class CollisionFlags(enum.IntFlag):
    """What the last move touched (Unity's values: Sides 1, Above 2, Below 4)."""
    NONE = 0
    SIDES = 1
    ABOVE = 2
    BELOW = 4


@dataclass
class MoveResult:
    """What one ``move`` did."""
    motion: np.ndarray                       # displacement actually made (3,)
    flags: CollisionFlags
    normals: List[np.ndarray] = field(default_factory=list)   # of every surface met, unit, pushing out
    ground_normal: Optional[np.ndarray] = None                 # of the walkable surface landed on
    #: landed on the inside of a level face, right under the capsule's axis (the point the
    #: grounded probe would hit: within 0.36 of the axis, at the gap below the feet)
    flat_ground: bool = False

    @property
    def below(self) -> bool:
        return bool(int(self.flags) & 4)

    @property
    def sides(self) -> bool:
        return bool(int(self.flags) & 1)

    @property
    def above(self) -> bool:
        return bool(int(self.flags) & 2)


_SIDES, _ABOVE, _BELOW = int(CollisionFlags.SIDES), int(CollisionFlags.ABOVE), int(CollisionFlags.BELOW)


@dataclass
class _Pass:
    center: np.ndarray
    flags: int = 0                            # CollisionFlags bits (plain int: cheaper)
    normals: List[np.ndarray] = field(default_factory=list)
    blocked: bool = False                    # met a surface it could not walk on
    steppable: bool = False                  # ... low enough that a step could get over it
    landed: Optional[np.ndarray] = None      # walkable ground normal (down pass)
    steep: bool = False                      # came down on something too steep
    contact_z: float = 0.0                   # height of the point it landed on
    flat: bool = False                       # landed inside a level face (see MoveResult)


class CharacterController:
    """The game's character capsule (radius 8, height 32, step 6.8, slope 45 deg, skin 0.08)."""

    def __init__(self, world: World, position: Vec = (0.0, 0.0, 0.0), *,
                 radius: float = K.RADIUS, height: float = K.HEIGHT, step_offset: float = K.STEP_OFFSET,
                 slope_limit: float = K.SLOPE_LIMIT_DEG, skin_width: float = K.SKIN_WIDTH) -> None:
        for name, val, lo in (("radius", radius, 0.0), ("skin_width", skin_width, 0.0)):
            if not (math.isfinite(val) and val > lo):
                raise ValueError(f"{name} must be finite and > {lo:g}, got {val!r}")
        if not (math.isfinite(height) and height >= 2 * radius):
            raise ValueError(f"height must be at least 2 * radius ({2 * radius:g}), got {height!r}")
        if not (math.isfinite(step_offset) and 0 <= step_offset < height):
            raise ValueError(f"step_offset must be in [0, height), got {step_offset!r}")
        if not (math.isfinite(slope_limit) and 0 <= slope_limit <= 90):
            raise ValueError(f"slope_limit must be in [0, 90] degrees, got {slope_limit!r}")
        self.world = world
        self.radius, self.height = float(radius), float(height)
        self.step_offset, self.slope_limit, self.skin_width = float(step_offset), float(slope_limit), float(skin_width)
        #: distance kept from every surface (a touching capsule has a gap below this)
        self.gap = self.skin_width / 8.0
        self._cos_slope = math.cos(math.radians(self.slope_limit)) - 1e-9
        #: a contact is a ceiling (ABOVE) only when its normal's z is below this
        self._ceiling_nz = -max(math.cos(math.radians(self.slope_limit)), WALL_NZ)
        self._shape = capsule_shape(self.radius, self.height)
        self._probe = sphere_shape(K.PROBE_RADIUS)
        self._probe_caps: dict = {}
        self._memo: list = []          # the last query of this capsule (World._near)
        self._half = np.array([0.0, 0.0, self.height / 2.0])
        self._position = _vec3(position, "position")
        self._center = self._position + self._half
        self._placed = True            # set from outside: may overlap geometry until pushed out
        self.grounded = False          # the last move came down on something

    @property
    def position(self) -> np.ndarray:
        """The feet (bottom of the capsule), native space."""
        return self._position

    @position.setter
    def position(self, p: Vec) -> None:
        self._position = _vec3(p, "position")
        self._center = self._position + self._half
        self._placed = True

    # ------------------------------------------------------------------ geometry
    @property
    def center(self) -> np.ndarray:
        """The capsule's centre (kept as moved, so a query at it repeats exactly)."""
        return self._center.copy()

    def distance(self) -> float:
        """Signed distance from the capsule to the world (negative: overlapping)."""
        return self.world.distance(self._shape, self.center)

    def probe_ground(self, length: float = K.PROBE_LENGTH) -> Optional[float]:
        """The game's grounded probe: a sphere of radius 0.5 cast down from 2 units above the
        feet; the distance it travels before touching, or None within ``length``."""
        start = self.position + np.array([0.0, 0.0, K.PROBE_RISE])
        hit = self.world.sweep(self._probe, start, -_UP, length)
        return hit.travel if hit.contact is not None else None

    def probe_within(self, length: float) -> bool:
        """Whether the grounded probe (a sphere of radius 0.5 cast down from 2 units above the
        feet) touches something within ``length``: one yes/no query of the volume the sphere
        sweeps, a vertical capsule (the game only asks "within 4?" and "within 8?")."""
        shape = self._probe_caps.get(length)
        if shape is None:
            shape = self._probe_caps[length] = capsule_shape(K.PROBE_RADIUS, length + 2 * K.PROBE_RADIUS)
        x, y, z = self._position.tolist()
        return self.world.overlaps(shape, x, y, z + K.PROBE_RISE - length / 2.0)

    def ray(self, direction: Vec, length: float, height: float = 0.0) -> Optional[float]:
        """Distance to the world along ``direction`` from the feet raised by ``height``."""
        d = np.asarray(direction, dtype=np.float64)
        return self.world.ray(self.position + np.array([0.0, 0.0, height]), d / np.linalg.norm(d), length)

    # ------------------------------------------------------------------ move
    def move(self, delta: Vec) -> MoveResult:
        """Move by ``delta`` (3,) as far as the world allows; see the module docstring."""
        d = _vec3(delta, "delta")
        return self._move(float(d[0]), float(d[1]), float(d[2]))

    def _move(self, dx: float, dy: float, dz: float) -> MoveResult:
        """:meth:`move` for a delta already checked finite (the Body's inner loop)."""
        start = self._center
        # only a position set from outside can overlap: every move stops short of surfaces
        c = self._depenetrate(start.copy()) if self._placed else start
        self._placed = False
        h = np.array((dx, dy, 0.0))
        rise, fall = max(dz, 0.0), max(-dz, 0.0)
        flat = abs(dx) + abs(dy) > _MIN_MOVE

        up = self._up(c, rise)
        side = self._side(up.center, h)
        result = [up, side]
        if side.steppable and self.grounded and rise == 0.0 and self.step_offset > 0 and flat:
            stepped = self._try_step(c, h, fall, side)
            if stepped is not None:
                result = stepped
        if len(result) == 2:
            result.append(self._down(result[1].center, fall))
        end = result[-1].center
        flags = 0
        normals: List[np.ndarray] = []
        for p in result:
            flags |= p.flags
            normals.extend(p.normals)
        self.grounded = bool(flags & _BELOW)
        self._position = end - self._half
        self._center = end
        return MoveResult(end - start, CollisionFlags(flags), normals, result[-1].landed, result[-1].flat)

    def _try_step(self, c: np.ndarray, h: np.ndarray, fall: float, plain: _Pass) -> Optional[List[_Pass]]:
        """The blocked side move again, raised by the step offset and lowered after."""
        up = self._rise(c, self.step_offset)
        raised = float(up.center[2] - c[2])
        if raised <= self.gap:
            return None
        side = self._side(up.center, h)
        down = self._down(side.center, raised + fall)
        hd = h / np.linalg.norm(h)
        if down.landed is None or down.steep:
            return None
        # what it stands on must be no higher than the step offset (PhysX's rule): the rim of
        # a 10-unit step can be reached raised by 6.8, but not stood on
        feet = float(c[2] - self.height / 2)
        if down.contact_z - feet > self.step_offset + 1e-6:
            return None
        if float(np.dot(side.center - c, hd)) <= float(np.dot(plain.center - c, hd)) + 1e-6:
            return None
        up.flags = 0                      # stepping up under a ceiling is not hitting it
        up.normals = []
        return [up, side, down]

    def _up(self, c: np.ndarray, rise: float) -> _Pass:
        if rise <= _MIN_MOVE:
            return _Pass(c)
        return self._rise(c, rise)

    def _slide(self, c: np.ndarray, rest: np.ndarray, meet: Callable[[_Pass, Contact, Tuple[Contact, ...]], Optional[np.ndarray]]) -> _Pass:
        """One pass: sweep from ``c`` along ``rest``; at each surface met ``meet(pass, contact, ties)``
        (the first contact and every
        contact tied with it) records it and returns the plane to slide along (None stops the pass); the rest of the
        motion is clipped to that plane and the planes before it (:func:`_clip`), at most
        :data:`MAX_SLIDES` times.  The up, side and down passes differ only in ``meet``."""
        p = _Pass(c.copy())
        planes: List[np.ndarray] = []
        for _ in range(MAX_SLIDES):
            length = math.sqrt(float(rest[0] * rest[0] + rest[1] * rest[1] + rest[2] * rest[2]))
            if length <= _MIN_MOVE:
                break
            u = rest / length
            hit = self.world.sweep(self._shape, p.center, u, length, self.gap, self._memo)
            p.center = p.center + u * hit.travel
            if hit.contact is None:
                break
            n = meet(p, hit.contact, hit.ties)
            if n is None:
                break
            clipped = _clip(u * (length - hit.travel), n, planes)
            planes.append(n)
            if clipped is None:
                break
            rest = clipped
        return p

    def _rise(self, c: np.ndarray, rise: float) -> _Pass:
        """Raise by ``rise``: a ceiling (see the module docstring) stops it; a wall, even one
        leaning over by a hair, is slid up along (SIDES), so a jump against it goes its height."""
        return self._slide(c, np.array([0.0, 0.0, rise]), self._meet_rising)

    def _meet_rising(self, p: _Pass, first: Contact, ties: Tuple[Contact, ...]) -> Optional[np.ndarray]:
        roof = [t for t in ties if t.normal[2] < self._ceiling_nz]
        ct = roof[0] if roof else first
        p.normals.append(ct.normal)
        if roof:
            p.flags |= _ABOVE
            return None
        p.flags |= _SIDES
        return ct.normal

    def _walkable(self, ct: Contact) -> bool:
        return ct.normal[2] >= self._cos_slope and ct.face_normal[2] >= self._cos_slope

    def _side(self, c: np.ndarray, h: np.ndarray) -> _Pass:
        """Collide and slide horizontally: along walkable slopes (up them), along the
        horizontal part of everything else."""
        return self._slide(c, h.copy(), self._meet_sideways)

    def _meet_sideways(self, p: _Pass, first: Contact, ties: Tuple[Contact, ...]) -> Optional[np.ndarray]:
        ct = first
        walk = [t for t in ties if self._walkable(t)]
        if walk and len(walk) == len(ties):
            n = walk[0].normal
            p.flags |= _BELOW
        else:
            ct = next(t for t in ties if not self._walkable(t))
            n = ct.normal.copy()
            # a wall (overhanging by a hair included) or a steep slope: slid along
            # horizontally, so pushing into it neither climbs it nor slides down it
            if n[2] > -WALL_NZ:
                n[2] = 0.0
                ln = float(np.linalg.norm(n))
                n = n / ln if ln > 1e-9 else ct.normal
            p.flags |= _ABOVE if ct.normal[2] < self._ceiling_nz else _SIDES
            p.blocked = True
            # the lower cap touches at height r - r * n_z above the feet; a horizontal normal
            # means the obstacle reaches the cap's equator (r = 8 > step offset): no step over it
            if self.radius * (1.0 - ct.normal[2]) <= self.step_offset + 1e-6:
                p.steppable = True
        p.normals.append(ct.normal)
        return n

    def _down(self, c: np.ndarray, fall: float) -> _Pass:
        """Lower by ``fall``: stop on walkable ground, slide down anything steeper."""
        return self._slide(c, np.array([0.0, 0.0, -fall]), self._meet_falling)

    def _meet_falling(self, p: _Pass, first: Contact, ties: Tuple[Contact, ...]) -> Optional[np.ndarray]:
        # standing on the rim of a walkable face (a step's edge) is standing, as in PhysX
        # (touched at the cap's equator, nearly sideways, it is not: that is a wall)
        walk = [t for t in ties if t.face_normal[2] >= self._cos_slope and t.normal[2] > WALL_NZ]
        ct = walk[0] if walk else first
        p.normals.append(ct.normal)
        p.flags |= _BELOW if ct.normal[2] > WALL_NZ else _SIDES
        if walk:
            p.landed = ct.normal
            p.flat = ct.normal[2] > 0.999 and float(np.dot(ct.normal, ct.face_normal)) > 1.0 - 1e-9
            # the point touched, on the lower cap: its centre minus the radius along the normal
            p.contact_z = float(p.center[2] - self.height / 2 + self.radius
                                - (self.radius + self.gap) * ct.normal[2])
            p.steep = False
            return None
        p.steep = ct.normal[2] > WALL_NZ
        return ct.normal

    def _depenetrate(self, c: np.ndarray) -> np.ndarray:
        """Push the capsule out of anything it overlaps or is closer than the gap to (it never
        gets in by moving; this is for a position set from outside, e.g. feet on the floor)."""
        for _ in range(4):
            found, _complete = self.world.contacts(self._shape, c, self.gap)
            inside = [ct for ct in found if ct.distance < self.gap - 1e-9]
            if not inside:
                return c
            worst = min(inside, key=lambda ct: ct.distance)
            c = c + worst.normal * (self.gap - worst.distance)
        return c


def _clip(rest: np.ndarray, n: np.ndarray, planes: List[np.ndarray]) -> Optional[np.ndarray]:
    """``rest`` with its part into the plane of ``n`` removed, kept out of earlier planes too
    (along their crease); None when it is wedged in a corner."""
    r = rest - n * float(np.dot(rest, n))
    for q in planes:
        if float(np.dot(r, q)) < -1e-9:
            crease = np.cross(n, q)
            ln = float(np.dot(crease, crease))
            if ln < 1e-12:
                return None
            r = crease * (float(np.dot(rest, crease)) / ln)
            for q2 in planes:
                if q2 is not q and float(np.dot(r, q2)) < -1e-9:
                    return None
            break
    return r


def _vec3(x: Vec, name: str) -> np.ndarray:
    a = np.array(x, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not (math.isfinite(a[0]) and math.isfinite(a[1]) and math.isfinite(a[2])):
        raise ValueError(f"{name} must be 3 finite numbers, got {x!r}")
    return a
