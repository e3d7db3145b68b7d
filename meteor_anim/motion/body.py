"""A moving character: velocity, gravity, jumps, friction and wall runs over a CharacterController.

The game's rules (game-behaviour notes section 6; ``MeteorUnit.ProcessVelocity`` and
``UpdateFlags`` in the remake; the controller's rules are :mod:`.rules`), with one deliberate
change by default: the game moves by ``v * dt`` and then adds gravity, which overshoots a
68-unit jump by about ``v*dt/2`` (74.18 at 30 ticks/s, 71.09 at 60).  With ``integrator="exact"`` (the
default) every tick integrates the motion *exactly* for its constant acceleration (gravity,
the climbing boost, friction) and its speed caps, so a trajectory does not depend on the
tick: the full jump (take-off 368.8) peaks at 68 at any frame rate, and a wall run
(:func:`climb_span`: the climb split at every event inside the tick, started when its
conditions are met inside the tick) peaks and ends the same at any frame rate.
``integrator="game"`` is the remake's per-frame order instead (:meth:`Body._game_tick`).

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
from typing import List, Optional, Sequence, Tuple, Union

import numpy as np

from . import constants as K
from . import rules as R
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


def _toward_zero(v: float, d: float) -> float:
    """``v`` moved ``d`` toward 0, not past it (the remake's ProcessFriction on one axis)."""
    return max(0.0, v - d) if v > 0 else min(0.0, v + d)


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


@dataclass
class ClimbSpan:
    """What :func:`climb_span` integrated: the displacement and final speed, how long it ran
    (shorter than asked when the run ended inside it), the climb clocks, and whether it ended."""
    motion: np.ndarray
    velocity: np.ndarray
    duration: float
    climb_time: float
    fall_time: float
    ended: bool


Floats = Union[Sequence[float], np.ndarray]


def climb_span(v0: Floats, dt: float, push: Floats, climb_time: float,
               fall_time: float, wall: Optional[np.ndarray] = None) -> ClimbSpan:
    """Exact motion on a wall for up to ``dt``: piecewise-constant acceleration (the horizontal
    ``push``, the 800 boost for the first 2 s of the run against gravity), split at every event
    inside the tick -- a speed cap reached (upward 180 while boosting, each horizontal axis
    +-180), the boost running out, the speed toward the ``wall`` (its normal, pointing out)
    reaching zero (the character leaves the wall), the upward speed dropping under -30 and
    the 0.5 s of sinking after it (falls off) -- so a wall run does not depend on the tick."""
    v = [float(x) for x in v0]
    d = [0.0, 0.0, 0.0]
    n = None if wall is None else (float(wall[0]), float(wall[1]))
    t, eps, ended = 0.0, 1e-12, False
    for _ in range(64):                     # a handful of events at most; the bound is a guard
        if t >= dt - eps or ended:
            break
        boosting = climb_time < K.CLIMB_BOOST_TIME - eps
        hi_z = K.CLIMB_SPEED_MAX if boosting else math.inf     # rising is capped by the boost only
        caps = ((-K.CLIMB_SPEED_MAX, K.CLIMB_SPEED_MAX), (-K.CLIMB_SPEED_MAX, K.CLIMB_SPEED_MAX),
                (-K.SPEED_MAX, hi_z))
        acc = [float(push[0]), float(push[1]), (K.CLIMB_BOOST if boosting else 0.0) - K.GRAVITY]
        for i in range(3):
            lo, hi = caps[i]
            v[i] = min(max(v[i], lo), hi)
            if (v[i] >= hi and acc[i] > 0.0) or (v[i] <= lo and acc[i] < 0.0):
                acc[i] = 0.0
        h = dt - t
        for i in range(3):                                  # a cap reached
            if acc[i] != 0.0:
                lim = caps[i][1] if acc[i] > 0.0 else caps[i][0]
                h = min(h, max((lim - v[i]) / acc[i], 0.0))
        if boosting:
            h = min(h, K.CLIMB_BOOST_TIME - climb_time)
        leaves = False
        if n is not None:
            vin = v[0] * n[0] + v[1] * n[1]
            ain = acc[0] * n[0] + acc[1] * n[1]
            if vin < 0.0 and ain > 0.0 and -vin / ain <= h:
                h, leaves = -vin / ain, True
        sinking = v[2] < K.CLIMB_FALL_SPEED or (v[2] <= K.CLIMB_FALL_SPEED + 1e-9 and acc[2] < 0.0)
        if sinking:
            left = K.CLIMB_FALL_TIME - fall_time
            if left <= h:
                h, ended = max(left, 0.0), True
        elif acc[2] < 0.0:
            h = min(h, (K.CLIMB_FALL_SPEED - v[2]) / acc[2])
        for i in range(3):
            d[i] += v[i] * h + 0.5 * acc[i] * h * h
            v[i] += acc[i] * h
        t += h
        climb_time += h
        if sinking:
            fall_time += h
        ended = ended or leaves
    return ClimbSpan(np.array(d), np.array(v), t, climb_time, fall_time, ended)


#: the directions of a jump's horizontal speed (relative to the facing)
JUMP_DIRECTIONS = ("forward", "back", "left", "right")
#: the stick held for ground movement (:meth:`Body.step`'s ``move``): a direction name or
#: (right, forward) components in [-1, 1]
MOVE_DIRECTIONS = {"forward": (0.0, 1.0), "back": (0.0, -1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}
MoveInput = Union[str, Tuple[float, float]]


def stick_components(move: MoveInput) -> Tuple[float, float]:
    """The (right, forward) components of a stick ``move`` as given, checked: a name of
    :data:`MOVE_DIRECTIONS` or two numbers in [-1, 1]; else a ValueError saying so."""
    if isinstance(move, str):
        if move not in MOVE_DIRECTIONS:
            raise ValueError(f"move must be one of {', '.join(MOVE_DIRECTIONS)} or (right, forward), got {move!r}")
        sx, sy = MOVE_DIRECTIONS[move]
    else:
        if len(move) != 2:
            raise ValueError(f"move must be one of {', '.join(MOVE_DIRECTIONS)} or (right, forward), got {move!r}")
        sx, sy = (float(v) for v in move)
        if not (-1.0 <= sx <= 1.0 and -1.0 <= sy <= 1.0):
            raise ValueError(f"move (right, forward) components must be in [-1, 1], got {move!r}")
    return sx, sy


def stick_held(move: Optional[MoveInput]) -> bool:
    """Whether ``move`` is a stick the game acts on (not None, not at rest: rules.stick_direction)."""
    return move is not None and R.stick_direction(*stick_components(move)) is not None


def move_velocity(move: MoveInput, yaw: float, speed: float = K.MOVE_SPEED, air: bool = False) -> Tuple[float, float]:
    """The game's ground speed for the stick ``move`` at facing ``yaw`` (MeteorController
    ~1781-1833: the stick normalised first, then forward ``0.135 x speed``, back and sideways
    ``0.045 x speed``: 135 and 45 units/s at the usual 1000, a diagonal 95.5 forward and 31.8
    sideways), as a world-space (x, y) velocity; with ``air`` the standing jump's adjustment,
    ``0.035 x speed`` every way.  A stick at rest gives (0, 0)."""
    unit = R.stick_direction(*stick_components(move))
    if not (math.isfinite(speed) and 0.0 <= speed <= 1.0e5):
        raise ValueError(f"move speed must be in [0, 100000], got {speed!r}")
    if unit is None:
        return 0.0, 0.0
    sx, sy = unit
    if air:
        side, fwd = sx * speed * K.MOVE_AIR, sy * speed * K.MOVE_AIR
    else:
        side, fwd = R.ground_speed(sx, sy, speed)
    front = facing_vector(yaw)     # the character's right is (front_y, -front_x)
    return float(front[0] * fwd + front[1] * side), float(front[1] * fwd - front[0] * side)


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
    kick_pose: Optional[int] = None  # the pose of a kick off a wall made this tick (157, 159, 160)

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
    (0 faces native -Y, the character's front).  ``pose``: the pose the player shows (the
    movers set it every tick); None when no player drives the body, which then takes the
    pose the game plays for its last take-off (``jump_pose``: 151 for a standing or forward
    jump, 153/155/157 sideways and back, the kick's 157/159/160) while it is in the air.
    ``integrator``: ``exact`` (default) or ``game`` (:data:`~.rules.INTEGRATORS`)."""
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
    can_adjust: bool = False         # CanAdjust: a jump not yet stopped by a wall may be steered once
    climb_pose: Optional[int] = None
    climb_time: float = 0.0
    climb_fall_time: float = 0.0
    ignore_gravity: bool = False     # poses flagged IgnoreGravity: no vertical motion
    time: float = 0.0
    pose: Optional[int] = None       # the pose playing (the player's), None: no player
    jump_pose: int = K.POSE_JUMP     # the pose the game plays for the last take-off
    integrator: str = "exact"
    _wall_normal: Optional[np.ndarray] = field(default=None, repr=False)   # of the wall run on
    _spanned: bool = field(default=False, repr=False)   # climb_span ran this tick's clocks

    def __post_init__(self) -> None:
        R.check_integrator(self.integrator)

    @classmethod
    def at(cls, world: World, position: Vec = (0.0, 0.0, 0.0), yaw: float = 0.0, *,
           integrator: str = "exact", **controller_args) -> "Body":
        return cls(CharacterController(world, position, **controller_args), yaw=yaw, integrator=integrator)

    @property
    def position(self) -> np.ndarray:
        return self.controller.position

    @property
    def climbing(self) -> bool:
        return self.climb_pose is not None

    @property
    def pose_now(self) -> Optional[int]:
        """The pose the rules test: the player's, else the last take-off's while in the air."""
        if self.pose is not None:
            return self.pose
        return self.jump_pose if self.jumping else None

    def jump(self, speed: float = K.JUMP_SPEED, direction: Optional[str] = None) -> None:
        """Take off upward at ``speed`` (the full jump is 368.8: apex 68); with a ``direction``
        (:data:`JUMP_DIRECTIONS`, relative to the facing) also the game's horizontal jump
        speed: 180 forward, 100 back, left or right (replacing the horizontal speed)."""
        if not (math.isfinite(speed) and 0.0 <= speed <= K.SPEED_MAX):
            raise ValueError(f"jump speed must be in [0, {K.SPEED_MAX:g}], got {speed!r}")
        if direction is not None and direction not in JUMP_DIRECTIONS:
            raise ValueError(f"jump direction must be one of {', '.join(JUMP_DIRECTIONS)}, got {direction!r}")
        self.velocity[2] = speed
        if direction is not None:
            front = facing_vector(self.yaw)
            left = np.array([-front[1], front[0], 0.0])
            h = {"forward": front * K.JUMP_FORWARD, "back": -front * K.JUMP_OTHER,
                 "left": left * K.JUMP_OTHER, "right": -left * K.JUMP_OTHER}[direction]
            self.velocity[0], self.velocity[1] = float(h[0]), float(h[1])
        self._take_off(R.jump_pose(direction))

    def wall_kick(self) -> bool:
        """The jump key in the air (MeteorBehaviour ~328-348).  On a wall run: rising along the
        wall, 100 off it and 200 up (ProcessTouchWallJump, 200 along the run for 162/163; 100
        back and 100 up from 161), else 100 up (ProcessJump2 on the wall): :func:`.rules.wall_run_kick`.
        Rising in a jump pose (151-160) near a wall: 100 away from the nearest wall of three
        rays and 447.2 up (ProcessJump2's mid-jump kick, :func:`.rules.mid_jump_kick`).  Each is
        a new jump in its pose (157, 159 or 160).  Otherwise nothing: returns False."""
        front = facing_vector(self.yaw)
        if self.climb_pose is not None:
            rising = bool(self.velocity[2] > 0.0 and self.touching_wall)
            v, pose = R.wall_run_kick(self.climb_pose, front, self._wall_normal, rising)
        elif R.kicks_off_nearby_wall(self.pose_now, float(self.velocity[2])):
            rays = R.kick_rays(front)
            found = R.nearest_kick_ray([self.controller.ray(d, K.KICK_RAY_LENGTH) for d, _ in rays])
            if found is None:
                return False
            v, pose = R.mid_jump_kick(rays[found][0]), rays[found][1]
        else:
            return False
        self.velocity[:] = v
        self._take_off(pose)
        return True

    def start_move(self) -> bool:
        """A move started by input (the player took a queued move): in the air it zeroes the
        vertical speed (LinkAction, :func:`.rules.move_start_zeroes_vertical`); returns whether it did."""
        if R.move_start_zeroes_vertical(self.on_ground, self.pose_now):
            self.velocity[2] = 0.0
            return True
        return False

    def _take_off(self, pose: int) -> None:
        """A jump starts (Jump, Jump3): its clock, one wall run allowed, off the ground and
        off any wall, in ``pose``."""
        self.jumping = True
        self.jump_time = 0.0
        self.can_climb = True
        self.can_adjust = True
        self.on_ground = False
        self.controller.grounded = False
        self.climb_pose = None
        self.jump_pose = pose

    # ------------------------------------------------------------------ the tick
    def step(self, dt: float, root_motion: Vec = (0.0, 0.0, 0.0), *, jump: Optional[float] = None,
             stick: bool = True, direction: Optional[str] = None, kick: bool = False,
             move: Optional[MoveInput] = None, move_speed: float = K.MOVE_SPEED) -> TickResult:
        """Advance by ``dt`` seconds with this tick's root motion (world space, already turned
        by the facing).  ``jump``: a take-off speed (``direction``: its horizontal speed, see
        :meth:`jump`); ``kick``: the jump key in the air (:meth:`wall_kick`); ``stick``: the
        stick is held forward (the game needs it to start and feed a wall run).

        ``move``: the stick held for walking and running (:func:`move_velocity`: forward,
        back, left, right or (right, forward), normalised as the game does), which is how the
        game moves them (their frames do not move ``d_base``).  On the ground (and not on a
        wall) it sets the horizontal speed for this tick, as MeteorController does every frame
        the stick is held: the tick moves by ``speed x dt`` and friction then takes one step
        off the speed (so a released stick leaves the character sliding to a stop, as in the
        game); in the air it steers a standing jump (pose 151) once (no horizontal speed, no
        wall touched since take-off: ``0.035 x move_speed`` toward the stick)."""
        if not (math.isfinite(dt) and 0.0 < dt <= 1.0):
            raise ValueError(f"dt must be in (0, 1] seconds, got {dt!r}")
        rx, ry, rz = (root_motion.tolist() if isinstance(root_motion, np.ndarray)
                      else [float(x) for x in root_motion]) if len(root_motion) == 3 else (math.nan,) * 3
        if not (math.isfinite(rx) and math.isfinite(ry) and math.isfinite(rz)):
            raise ValueError(f"root_motion must be 3 finite numbers, got {root_motion!r}")
        if move is not None and not stick_held(move):
            move = None                          # a stick at rest: UpdateMoveInput does nothing
        game = self.integrator == "game"
        # 1. clocks (FrameUpdate) and commands
        if self.climbing:
            if game or not stick:
                self.climb_time += dt       # with the stick held climb_span runs the clocks
        else:
            self.climb_time = self.climb_fall_time = 0.0
        if self.jumping:
            self.jump_time += dt
        if jump is not None:
            self.jump(jump, direction)
        kicked = self.wall_kick() if kick else False
        if not stick:
            self.can_climb = False
        if game:
            res = self._game_tick(dt, (rx, ry, rz), stick, move, move_speed)
        else:
            res = self._exact_tick(dt, (rx, ry, rz), stick, move, move_speed)
        v = self.velocity
        return TickResult(self.controller.position.copy(), v.copy(), res.motion, res.flags, res.normals,
                          self.on_ground, self.touching_wall, self.climb_pose, self.probe_ground, self.floating,
                          self.jump_pose if kicked else None)

    def _may_adjust(self, v: np.ndarray) -> bool:
        """MeteorController's air branch (MC ~1806-1822): in jump 151, no horizontal speed,
        no wall, ceiling or ground touched since take-off (CanAdjust)."""
        return (self.jumping and self.can_adjust and self.pose_now == K.POSE_JUMP and v[0] == 0.0 and v[1] == 0.0
                and not (self.touching_wall or self.ceiling or self.probe_ground or self.controller.grounded))

    def _exact_tick(self, dt: float, r: Tuple[float, float, float], stick: bool, move: Optional[MoveInput],
                    move_speed: float) -> MoveResult:
        """One tick integrated exactly: root motion + the exact displacement of the velocity in
        one move, then the contact rules (friction from the last tick's contacts)."""
        rx, ry, rz = r
        v = self.velocity
        was_climbing = self.climbing
        p0, v0 = self.controller.position.copy(), v.copy()
        decel = self._friction() * K.FRICTION
        self._spanned = False
        if self.climbing and stick and not self.ignore_gravity:
            (dx, dy, dz), (vx, vy, vz) = self._climb_tick(dt)
        elif move is not None and self.on_ground and not self.climbing:
            v0[0], v0[1] = move_velocity(move, self.yaw, move_speed)
            dx, dy, dz, vx, vy, vz = self._free(v0, dt, 0.0)     # the set speed for the whole move
            vx, vy = _toward_zero(vx, decel * dt), _toward_zero(vy, decel * dt)   # ProcessFriction
        else:
            if move is not None and self._may_adjust(v0):
                v0[0], v0[1] = move_velocity(move, self.yaw, move_speed, air=True)   # a standing jump, steered
            dx, dy, dz, vx, vy, vz = self._free(v0, dt, decel)
        res = self.controller._move(rx + dx, ry + dy, rz + dz)
        v[0], v[1], v[2] = vx, vy, vz
        self.time += dt
        self._after_move(res, dt, stick)
        if self.climbing and not was_climbing and not self.ignore_gravity:
            self._start_within_tick(p0, v0, dt, decel)
        return res

    def _game_tick(self, dt: float, r: Tuple[float, float, float], stick: bool, move: Optional[MoveInput],
                   move_speed: float) -> MoveResult:
        """One tick in the remake's per-frame order: the stick's speeds (UpdateMoveInput, MC
        ~1779-1836: on a wall run the push, each horizontal axis within +-180, and the boost
        for its first 2 s, upward within 180), then ProcessVelocity (MU ~915-954): move by
        ``v * dt`` with the root motion, the contact rules (UpdateFlags, on the speed before
        gravity), gravity ``v_z -= 1000 dt`` with the fall capped at -500, the ground's -100,
        and friction from this tick's contacts."""
        v = self.velocity
        self._spanned = False
        if self.climbing:
            if stick:
                push = self._push()
                cap = K.CLIMB_SPEED_MAX
                v[0] = min(max(float(v[0] + push[0] * dt), -cap), cap)
                v[1] = min(max(float(v[1] + push[1] * dt), -cap), cap)
                if self.climb_time < K.CLIMB_BOOST_TIME:
                    v[2] = min(float(v[2]) + K.CLIMB_BOOST * dt, cap)
        elif move is not None and self.on_ground:
            v[0], v[1] = move_velocity(move, self.yaw, move_speed)
        elif move is not None and self._may_adjust(v):
            v[0], v[1] = move_velocity(move, self.yaw, move_speed, air=True)
        vz = 0.0 if self.ignore_gravity else float(v[2])
        res = self.controller._move(r[0] + float(v[0]) * dt, r[1] + float(v[1]) * dt, r[2] + vz * dt)
        self.time += dt
        below, sides, above = self._contacts(res)
        self._wall_run_rules(dt, stick, below, sides)
        self._stop_at_ceiling(above)
        if not self.ignore_gravity:
            v[2] = R.clamp_fall(float(v[2]) - K.GRAVITY * dt)
        self._hold_on_ground()
        d = self._friction() * K.FRICTION * dt
        v[0], v[1] = _toward_zero(float(v[0]), d), _toward_zero(float(v[1]), d)
        return res

    def _free(self, v0: np.ndarray, dt: float, decel: float) -> Tuple[float, ...]:
        """Exact displacement and final speed off the wall (friction, gravity, the caps)."""
        dx, vx = friction_step(float(v0[0]), dt, decel)
        dy, vy = friction_step(float(v0[1]), dt, decel)
        if self.ignore_gravity:
            return dx, dy, 0.0, vx, vy, 0.0
        dz, vz = vertical_step(float(v0[2]), dt, -K.GRAVITY, -K.SPEED_MAX, math.inf)   # the fall only
        return dx, dy, dz, vx, vy, vz

    def _push(self) -> np.ndarray:
        """The horizontal push of a wall run: forward, plus sideways for 162/163."""
        front = facing_vector(self.yaw)
        side = np.array([-front[1], front[0], 0.0])     # the character's left
        push = front * (K.CLIMB_SIDE_ACCEL / 2.0)
        if self.climb_pose == K.POSE_CLIMB_RIGHT:
            push = push - side * K.CLIMB_SIDE_ACCEL
        elif self.climb_pose == K.POSE_CLIMB_LEFT:
            push = push + side * K.CLIMB_SIDE_ACCEL
        return push

    def _climb_tick(self, dt: float, v0: Optional[np.ndarray] = None) -> Tuple[np.ndarray, np.ndarray]:
        """A tick (or its end, from a run's start) on the wall: :func:`climb_span`, and when
        the run ends inside it, the rest of it in free flight."""
        v0 = self.velocity if v0 is None else v0
        span = climb_span(v0, dt, self._push(), self.climb_time, self.climb_fall_time, self._wall_normal)
        self.climb_time, self.climb_fall_time = span.climb_time, span.fall_time
        self._spanned = True
        d, v = span.motion, span.velocity
        if span.ended:
            self.climb_pose = None
            rest = dt - span.duration
            if rest > 0.0:
                fx, fy, fz, vx, vy, vz = self._free(v, rest, 0.0)
                d = d + np.array([fx, fy, fz])
                v = np.array([vx, vy, vz])
        return d, v

    def _start_within_tick(self, p0: np.ndarray, v0: np.ndarray, dt: float, decel: float) -> None:
        """A wall run starts when its conditions are met *inside* the tick (the wall touched,
        0.15 s into the jump), not at the tick's end: the tick's rest is redone on the wall
        (the difference moved along the wall), so the run does not depend on the tick."""
        n = self._wall_normal
        start = 0.0
        if n is not None:
            vin = float(v0[0] * n[0] + v0[1] * n[1])
            gap = float((self.controller.position[0] - p0[0]) * n[0] + (self.controller.position[1] - p0[1]) * n[1])
            if vin < 0.0:
                start = min(max(gap / vin, 0.0), dt)      # when the wall was reached
        start = max(start, dt - (self.jump_time - K.CLIMB_MIN_JUMP_TIME))
        start = min(max(start, 0.0), dt)
        rest = dt - start
        if rest <= 0.0:
            return
        fx, fy, fz, vx, vy, vz = self._free(v0, start, decel)
        if vz <= K.CLIMB_MIN_RISE:
            return
        ex, ey, ez, *_ = self._free(v0, dt, decel)
        self.climb_time = self.climb_fall_time = 0.0
        d, v = self._climb_tick(rest, np.array([vx, vy, vz]))
        delta = d - np.array([ex - fx, ey - fy, ez - fz])
        if n is not None:                                   # at the wall either way
            delta[:2] -= float(delta[0] * n[0] + delta[1] * n[1]) * n[:2]
        self.controller._move(float(delta[0]), float(delta[1]), float(delta[2]))
        self.velocity[:] = v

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
        below, sides, above = self._contacts(res)
        self._wall_run_rules(dt, stick, below, sides)
        self._hold_on_ground()
        self._stop_at_ceiling(above)

    def _contacts(self, res: MoveResult) -> Tuple[bool, bool, bool]:
        """What the move touched (UpdateFlags): walls, the ceiling, the probe; (below, sides, above)."""
        bits = int(res.flags)
        below, sides, above = bool(bits & 4), bool(bits & 1), bool(bits & 2)
        self.touching_wall = sides
        if sides:
            self.can_adjust = False             # a wall ends a jump's adjustment (CanAdjust)
        walls = [nn for nn in res.normals if abs(float(nn[2])) < 0.7]
        if sides and walls:
            w = min(walls, key=lambda nn: abs(float(nn[2])))
            h = math.hypot(float(w[0]), float(w[1]))
            self._wall_normal = np.array([w[0] / h, w[1] / h, 0.0]) if h > 0.0 else None
        elif not self.climbing:
            self._wall_normal = None
        self.ceiling = above
        if res.flat_ground:
            # the move came down inside a level face under the axis: the probe's hit, 1.5 + gap
            # below its start (tested against the probe query in tests/motion)
            self.probe_ground, self.floating = True, False
        else:
            self.probe_ground = self.controller.probe_within(K.PROBE_GROUND)
            self.floating = not self.probe_ground and not self.controller.probe_within(K.PROBE_FLOATING)
        self.on_ground = below or self.probe_ground
        return below, sides, above

    def _wall_run_rules(self, dt: float, stick: bool, below: bool, sides: bool) -> None:
        """A wall run ends (off the wall, on the ground, sinking for 0.5 s) or starts (touching
        a wall in the air, rising faster than 100, 0.15 s into the jump, the stick held since
        take-off, once a jump, and only from jump 151: :func:`.rules.wall_run_may_start`)."""
        v = self.velocity
        if self.climbing:
            if not sides or below or self.probe_ground:
                self.climb_pose = None          # left the wall or reached the ground: fall
            elif v[2] < K.CLIMB_FALL_SPEED and not self._spanned:
                self.climb_fall_time += dt
                if self.climb_fall_time > K.CLIMB_FALL_TIME:
                    self.climb_pose = None      # sinking for half a second: falls off
        elif (sides and not below and not self.probe_ground and self.can_climb and stick
              and v[2] > K.CLIMB_MIN_RISE and self.jump_time >= K.CLIMB_MIN_JUMP_TIME
              and R.wall_run_may_start(self.pose_now, self.climbing, self.floating)):
            self.can_climb = False
            self.climb_fall_time = 0.0
            self.climb_time = 0.0
            self.climb_pose = self._climb_pose()

    def _hold_on_ground(self) -> None:
        """On the ground, off a wall run and not rising: the jump has ended, the vertical speed
        is held at -100 (gOnGroundCheck) so every move touches the ground."""
        if self.on_ground and not self.climbing and self.velocity[2] <= 0.0:
            self.jumping = False
            self.velocity[2] = -K.GROUND_HOLD

    def _stop_at_ceiling(self, above: bool) -> None:
        """A ceiling stops upward speed (UpdateFlags' end)."""
        if above and self.velocity[2] > 0.0:
            self.velocity[2] = 0.0

    def _climb_pose(self) -> Optional[int]:
        """The three rays (-15, 0, +15 degrees about the front, length 13, from the feet):
        the nearest wall on the left runs right (163, ClimbRight), on the right runs left
        (162, ClimbLeft), else up (161): MU ~1618-1632."""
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
