"""A moving character: velocity, gravity, jumps, friction and wall runs over a CharacterController.

The game's rules (game-behaviour notes section 6; ``MeteorUnit.ProcessVelocity`` and
``UpdateFlags`` in the remake), with one deliberate change: the game moves by ``v * dt`` and
then adds gravity, which overshoots a 68-unit jump by about ``v*dt/2`` (74 at 30 ticks/s).
Here every tick integrates the motion *exactly* for its constant acceleration (gravity, the
climbing boost, friction) and its speed caps, so a trajectory does not depend on the tick:
the full jump (take-off 368.8) peaks at 68 at any frame rate.

One tick (:meth:`Body.step`), in the game's order:

1. a jump command sets the upward speed (take-off) and starts the jump clock;
2. root motion + the exact displacement of the velocity go into **one** controller move
   (so walls block root motion);
3. the flags and the grounded probe update the state: on the ground the vertical speed is
   held at -100, a ceiling stops upward speed, touching a wall while rising fast enough starts
   a wall run (pose 161-163 by three rays), sinking for 0.5 s on the wall ends it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np

from . import constants as K
from .controller import CharacterController, CollisionFlags, MoveResult
from .world import Vec, World


def vertical_step(v0: float, dt: float, accel: float, lo: float, hi: float) -> Tuple[float, float]:
    """Exact (displacement, final speed) over ``dt`` for speed ``v0`` under constant ``accel``
    with the speed clamped to ``[lo, hi]`` (the clamp is met at most once: accel is constant)."""
    v0 = min(max(v0, lo), hi)
    v1 = v0 + accel * dt
    if lo <= v1 <= hi or accel == 0.0:
        return (v0 + v1) * 0.5 * dt, v1
    cap = lo if v1 < lo else hi
    tc = (cap - v0) / accel                  # when the cap is reached, in [0, dt)
    return (v0 + cap) * 0.5 * tc + cap * (dt - tc), cap


def friction_step(v0: float, dt: float, decel: float) -> Tuple[float, float]:
    """Exact (displacement, final speed) of one axis slowed by ``decel`` toward 0 (not past)."""
    if v0 == 0.0 or decel <= 0.0:
        return v0 * dt, v0
    s = 1.0 if v0 > 0 else -1.0
    stop = abs(v0) / decel
    if stop <= dt:
        return s * abs(v0) * stop * 0.5, 0.0
    v1 = v0 - s * decel * dt
    return (v0 + v1) * 0.5 * dt, v1


def facing_vector(yaw: float) -> np.ndarray:
    """The character's front for a facing angle (radians about +Z; 0 faces native -Y)."""
    return np.array([math.sin(yaw), -math.cos(yaw), 0.0])


@dataclass
class TickResult:
    """What one tick did (all native space)."""
    position: np.ndarray
    velocity: np.ndarray
    motion: np.ndarray
    flags: CollisionFlags
    normals: List[np.ndarray]
    on_ground: bool
    touching_wall: bool
    climb_pose: Optional[int]
    probe_ground: bool               # the grounded probe hit within 4 (the game's MoveOnGroundEx)
    floating: bool                   # ... and nothing within 8

    @property
    def contact_normal(self) -> Optional[np.ndarray]:
        """The normal of the most wall-like surface touched, else of the ground, else None."""
        if not self.normals:
            return None
        return min(self.normals, key=lambda n: abs(float(n[2])))


@dataclass
class Body:
    """One character's motion state over a :class:`CharacterController`.

    ``velocity`` is the game's ``ImpluseVec`` in native space (z up); ``yaw`` the facing
    (0 faces native -Y, the character's front)."""
    controller: CharacterController
    velocity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -K.GROUND_HOLD]))
    yaw: float = 0.0
    on_ground: bool = False          # IsOnGround: below flag or the probe within 4
    probe_ground: bool = False       # MoveOnGroundEx: the probe within 4
    floating: bool = True            # the probe 8 or more away, or nothing below
    touching_wall: bool = False
    ceiling: bool = False
    jumping: bool = False
    jump_time: float = 0.0
    can_climb: bool = False          # CheckClimb: one wall run per jump, stick held since take-off
    climb_pose: Optional[int] = None
    climb_time: float = 0.0
    climb_fall_time: float = 0.0
    ignore_gravity: bool = False     # poses flagged IgnoreGravity: no vertical motion
    time: float = 0.0

    @classmethod
    def at(cls, world: World, position: Vec = (0.0, 0.0, 0.0), yaw: float = 0.0,
           **controller_args) -> "Body":
        return cls(CharacterController(world, position, **controller_args), yaw=yaw)

    @property
    def position(self) -> np.ndarray:
        return self.controller.position

    @property
    def climbing(self) -> bool:
        return self.climb_pose is not None

    def jump(self, speed: float = K.JUMP_SPEED) -> None:
        """Take off upward at ``speed`` (the full jump is 368.8: apex 68)."""
        if not (math.isfinite(speed) and 0.0 <= speed <= K.SPEED_MAX):
            raise ValueError(f"jump speed must be in [0, {K.SPEED_MAX:g}], got {speed!r}")
        self.velocity[2] = speed
        self.jumping = True
        self.jump_time = 0.0
        self.can_climb = True
        self.on_ground = False
        self.controller.grounded = False
        self.climb_pose = None

    # ------------------------------------------------------------------ the tick
    def step(self, dt: float, root_motion: Vec = (0.0, 0.0, 0.0), *, jump: Optional[float] = None,
             stick: bool = True) -> TickResult:
        """Advance by ``dt`` seconds with this tick's root motion (world space, already turned
        by the facing).  ``jump``: a take-off speed; ``stick``: the stick is held forward (the
        game needs it to start and feed a wall run)."""
        if not (math.isfinite(dt) and 0.0 < dt <= 1.0):
            raise ValueError(f"dt must be in (0, 1] seconds, got {dt!r}")
        rx, ry, rz = (root_motion.tolist() if isinstance(root_motion, np.ndarray)
                      else [float(x) for x in root_motion]) if len(root_motion) == 3 else (math.nan,) * 3
        if not (math.isfinite(rx) and math.isfinite(ry) and math.isfinite(rz)):
            raise ValueError(f"root_motion must be 3 finite numbers, got {root_motion!r}")
        # 1. clocks (FrameUpdate) and commands
        if self.climbing:
            self.climb_time += dt
        else:
            self.climb_time = self.climb_fall_time = 0.0
        if self.jumping:
            self.jump_time += dt
        if jump is not None:
            self.jump(jump)
        if not stick:
            self.can_climb = False
        v = self.velocity
        boost = 0.0
        hi = K.SPEED_MAX
        if self.climbing and stick:
            front = facing_vector(self.yaw)
            side = np.array([-front[1], front[0], 0.0])     # the character's left
            push = front * (K.CLIMB_SIDE_ACCEL / 2.0)
            if self.climb_pose == K.POSE_CLIMB_RIGHT:
                push = push - side * K.CLIMB_SIDE_ACCEL
            elif self.climb_pose == K.POSE_CLIMB_LEFT:
                push = push + side * K.CLIMB_SIDE_ACCEL
            v[0] = min(max(v[0] + push[0] * dt, -K.CLIMB_SPEED_MAX), K.CLIMB_SPEED_MAX)
            v[1] = min(max(v[1] + push[1] * dt, -K.CLIMB_SPEED_MAX), K.CLIMB_SPEED_MAX)
            if self.climb_time < K.CLIMB_BOOST_TIME:
                boost = K.CLIMB_BOOST
                hi = K.CLIMB_SPEED_MAX
        # 2. one move: root motion + the exact displacement of the velocity
        decel = self._friction() * K.FRICTION
        v0x, v0y, v0z = v.tolist()
        dx, vx = friction_step(v0x, dt, decel)
        dy, vy = friction_step(v0y, dt, decel)
        if self.ignore_gravity:
            dz, vz = 0.0, 0.0
        else:
            dz, vz = vertical_step(v0z, dt, boost - K.GRAVITY, -K.SPEED_MAX, hi)
        res = self.controller._move(rx + dx, ry + dy, rz + dz)
        v[0], v[1], v[2] = vx, vy, vz
        self.time += dt
        self._after_move(res, dt, stick)
        return TickResult(self.controller.position.copy(), v.copy(), res.motion, res.flags, res.normals,
                          self.on_ground, self.touching_wall, self.climb_pose, self.probe_ground, self.floating)

    def _friction(self) -> float:
        """The friction factor for this tick, from the contacts of the last one."""
        if self.climbing:
            return 0.0
        if self.on_ground:
            if self.controller.grounded and self.probe_ground:
                return 1.0
            if self.probe_ground:
                return K.FRICTION_RAY_ONLY
            return 0.0 if self.floating else 1.0
        return K.FRICTION_WALL_AIR if self.touching_wall else 0.0

    def _after_move(self, res: MoveResult, dt: float, stick: bool) -> None:
        """UpdateFlags and the end of ProcessVelocity: ground, ceiling, walls, wall runs."""
        v = self.velocity
        bits = int(res.flags)
        below, sides, above = bool(bits & 4), bool(bits & 1), bool(bits & 2)
        self.touching_wall = sides
        self.ceiling = above
        if res.flat_ground:
            # the move came down inside a level face under the axis: the probe's hit, 1.5 + gap
            # below its start (tested against the probe query in tests/motion)
            self.probe_ground, self.floating = True, False
        else:
            self.probe_ground = self.controller.probe_within(K.PROBE_GROUND)
            self.floating = not self.probe_ground and not self.controller.probe_within(K.PROBE_FLOATING)
        self.on_ground = below or self.probe_ground
        if self.climbing:
            if not sides or below or self.probe_ground:
                self.climb_pose = None          # left the wall or reached the ground: fall
            elif v[2] < K.CLIMB_FALL_SPEED:
                self.climb_fall_time += dt
                if self.climb_fall_time > K.CLIMB_FALL_TIME:
                    self.climb_pose = None      # sinking for half a second: falls off
        elif (sides and not below and not self.probe_ground and self.jumping and self.can_climb and stick
              and v[2] > K.CLIMB_MIN_RISE and self.jump_time >= K.CLIMB_MIN_JUMP_TIME):
            self.can_climb = False
            self.climb_fall_time = 0.0
            self.climb_time = 0.0
            self.climb_pose = self._climb_pose()
        if self.on_ground and not self.climbing:
            if v[2] <= 0.0:
                self.jumping = False
                v[2] = -K.GROUND_HOLD
        if above and v[2] > 0.0:
            v[2] = 0.0

    def _climb_pose(self) -> Optional[int]:
        """The three rays (-15, 0, +15 degrees about the front, length 13, from the feet):
        the nearest wall on the left runs right (162), on the right runs left (163)."""
        front = facing_vector(self.yaw)
        a = math.radians(K.CLIMB_RAY_ANGLE_DEG)
        ca, sa = math.cos(a), math.sin(a)
        left = np.array([front[0] * ca - front[1] * sa, front[0] * sa + front[1] * ca, 0.0])
        right = np.array([front[0] * ca + front[1] * sa, -front[0] * sa + front[1] * ca, 0.0])
        far = 100.0
        dl = self.controller.ray(left, K.CLIMB_RAY_LENGTH)
        dm = self.controller.ray(front, K.CLIMB_RAY_LENGTH)
        dr = self.controller.ray(right, K.CLIMB_RAY_LENGTH)
        ls, ms, rs = (far if d is None else d for d in (dl, dm, dr))
        best = min(ls, ms, rs)
        if best == far:
            return None
        if best == ls:
            return K.POSE_CLIMB_RIGHT
        if best == rs:
            return K.POSE_CLIMB_LEFT
        return K.POSE_CLIMB_UP
