"""The action player's mover for a World: root motion through the game's controller, jumps,
facing snap to a locked target, and target warping.

:class:`WorldMover` plugs into :class:`meteor_anim.play.Crowd` (``Crowd(ch, n, mover=m)``
then ``m.bind(crowd)``).  Each tick the crowd hands it the world-space move root motion asks
for; it adds the character's velocity (gravity, jumps, friction, wall runs: :class:`Body`)
and makes **one** controller move of the sum, so walls block root motion: a lunge into a wall
ends pressed against it.

A wall run (the Body's rule: touching a wall while rising fast in a jump) starts its climb
pose on the crowd (161-163, blend 0.1 s, when the character has it); falling off the wall
plays the crowd's fall pose.

Facing and homing (game-behaviour notes section 7):

* **facing snap** (the game's): when a pose starts and a target is locked, the character
  turns to face it, except into idle, defence (40-88) and hurt (90-121) poses; attack poses
  do not turn by themselves after that; while running (pose 144) it keeps facing a target
  more than 20 units away.
* **target warping** (this project's; the game has none): while an attack pose plays and
  before its last Attack window closes, the pose's remaining planar root motion ``R`` (from
  the ``d_base`` track: this tick's move plus the rest up to the window's end) is steered
  toward the target ``D``: turned toward it by at most ``turn_rate_deg`` per second (the
  facing turns with it) and scaled by ``|D| / |R|`` within ``[1/max_scale, max_scale]``.
  The warped move still goes through the controller, so a strike never passes a wall.

:class:`CrowdMover` is the batched variant for many characters: a :class:`MotionCrowd` under
the crowd, with the same root motion, jumps, climb poses and action-table flags
(:func:`pose_flags`, shared with :class:`WorldMover`), without facing snap or warping.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..play.mover import Moved
from ..play import root_motion as rm
from . import constants as K
from .body import JUMP_DIRECTIONS, MOVE_DIRECTIONS, Body, MoveInput, TickResult, move_velocity
from .controller import CharacterController
from .crowd import MotionCrowd
from .world import Vec, World

if TYPE_CHECKING:   # the crowd is only read and steered, never built here
    from ..play.crowd import Crowd

#: poses the facing snap leaves alone: idle, defence and hurt (the remake's CommonAction ranges)
NO_SNAP_POSES = frozenset({0} | set(range(40, 89)) | set(range(90, 122)))
#: the blend into and out of a climb pose (the remake's ChangeAction(Climb*, 0.1))
CLIMB_BLEND = 0.1
#: the game's run pose: while it plays, a character keeps facing a target farther than 20 units
RUN_POSE = 144
#: the game's turning speed (CombatData.AngularVelocity), degrees per second
TURN_RATE_DEG = 360.0
#: how much warping may stretch or shrink the remaining root motion
MAX_SCALE = 2.0


class WorldMover:
    """A :class:`meteor_anim.play.mover.Mover` that moves ``count`` characters through ``world``."""

    def __init__(self, world: World, count: int = 1, *, snap: bool = True, warp: bool = True,
                 turn_rate_deg: float = TURN_RATE_DEG, max_scale: float = MAX_SCALE, reach: float = 0.0,
                 no_snap: Sequence[int] = tuple(NO_SNAP_POSES)) -> None:
        if not (isinstance(count, (int, np.integer)) and count >= 1):
            raise ValueError(f"count must be a positive integer, got {count!r}")
        for name, v, lo in (("turn_rate_deg", turn_rate_deg, 0.0), ("max_scale", max_scale, 1.0), ("reach", reach, 0.0)):
            if not (math.isfinite(v) and v >= lo):
                raise ValueError(f"{name} must be finite and >= {lo:g}, got {v!r}")
        self.world = world
        self.bodies: List[Body] = [Body(CharacterController(world, (0.0, 0.0, 0.0))) for _ in range(int(count))]
        self.last: List[Optional[TickResult]] = [None] * int(count)
        self.targets = np.full((int(count), 3), np.nan)
        self._jump = np.full(int(count), np.nan)
        self._jump_dir: List[Optional[str]] = [None] * int(count)
        self._kick = np.zeros(int(count), bool)
        self._move: List[Optional[MoveInput]] = [None] * int(count)
        self._move_speed = np.full(int(count), K.MOVE_SPEED)
        self.snap, self.warp = bool(snap), bool(warp)
        self.turn_rate = math.radians(turn_rate_deg)
        self.max_scale, self.reach = float(max_scale), float(reach)
        self.no_snap = frozenset(int(p) for p in no_snap)
        self.crowd: Optional["Crowd"] = None
        self._seen_starts: Optional[np.ndarray] = None

    def bind(self, crowd: "Crowd") -> "WorldMover":
        """Read poses, clocks and facings from ``crowd`` (and steer its facing)."""
        _bind(self, crowd, self.bodies)
        return self

    # commands ---------------------------------------------------------------------------
    def jump(self, char: int, speed: float = K.JUMP_SPEED, direction: Optional[str] = None) -> None:
        """Take off at ``speed`` on the next tick (368.8: the full jump, apex 68); ``direction``
        (forward/back/left/right) adds the game's horizontal jump speed (180 forward, else 100)."""
        if not (math.isfinite(speed) and 0.0 <= speed <= K.SPEED_MAX):
            raise ValueError(f"jump speed must be in [0, {K.SPEED_MAX:g}], got {speed!r}")
        if direction is not None and direction not in JUMP_DIRECTIONS:
            raise ValueError(f"jump direction must be one of {', '.join(JUMP_DIRECTIONS)}, got {direction!r}")
        self._jump[int(char)] = speed
        self._jump_dir[int(char)] = direction

    def set_move(self, char: int, move: Optional[MoveInput], speed: float = K.MOVE_SPEED) -> None:
        """Hold the stick for walking and running (forward, back, left, right, or (right,
        forward) in [-1, 1]; None lets go) from the next tick on: on the ground the character
        moves at the game's speed for it (:func:`~meteor_anim.motion.body.move_velocity`: 135
        forward, 45 otherwise, at ``speed`` 1000), through the controller like root motion.
        The game moves its walks and runs this way; their frames do not move ``d_base``."""
        if move is not None:
            move_velocity(move, 0.0, speed)          # checks the direction and the speed
            move = move if isinstance(move, str) else (float(move[0]), float(move[1]))
        self._move[int(char)] = move
        self._move_speed[int(char)] = float(speed)

    def wall_kick(self, char: int) -> None:
        """Kick off the wall on the next tick (100 away from it, 447.2 up), when on a wall run."""
        self._kick[int(char)] = True

    def set_target(self, char: int, target: Optional[Vec]) -> None:
        """Lock a target point (native space), or drop it with None."""
        if target is None:
            self.targets[int(char)] = np.nan
            return
        t = np.asarray(target, dtype=np.float64).reshape(-1)
        if t.shape != (3,) or not np.isfinite(t).all():
            raise ValueError(f"target must be 3 finite numbers or None, got {target!r}")
        self.targets[int(char)] = t

    def contact_normal(self, char: int) -> Optional[np.ndarray]:
        r = self.last[int(char)]
        return None if r is None else r.contact_normal

    # the Mover protocol -------------------------------------------------------------------
    def move(self, position: np.ndarray, delta: np.ndarray, dt: float) -> Moved:
        c = len(self.bodies)
        out = np.empty((c, 3))
        ground = np.zeros(c, bool)
        wall = np.zeros(c, bool)
        cr = self.crowd
        grav, xz = pose_flags(cr, _started(cr, self._seen_starts)) if cr is not None \
            else (np.zeros(c, bool), np.ones(c))
        for i, b in enumerate(self.bodies):
            if not np.array_equal(position[i], b.position):
                b.controller.position = position[i]        # placed by the player: a teleport
            d = np.array(delta[i], dtype=np.float64)
            if cr is not None:
                b.yaw = float(cr.facing[i])
                _apply_flags(b, bool(grav[i]), float(xz[i]))
                if self.warp and not math.isnan(self.targets[i, 0]):
                    d = self._warp(cr, i, d, dt)
            j = None if math.isnan(self._jump[i]) else float(self._jump[i])
            jd, kick = self._jump_dir[i], bool(self._kick[i])
            self._jump[i], self._jump_dir[i], self._kick[i] = np.nan, None, False
            was = b.climb_pose
            r = b.step(dt, d, jump=j, direction=jd, kick=kick, move=self._move[i],
                       move_speed=float(self._move_speed[i]))
            self.last[i] = r
            if cr is not None and r.climb_pose != was:
                _climb_pose(cr, i, r.climb_pose)
            out[i] = r.position
            ground[i] = r.on_ground
            wall[i] = r.touching_wall
        if cr is not None:
            if self.snap:
                self._snap(cr)
            else:       # the starts seen, so a flagged pose's start counts once (as with the snap)
                self._seen_starts = cr.starts.copy()
        return Moved(out, ground, wall)

    # facing and homing ----------------------------------------------------------------------
    def _snap(self, cr: "Crowd") -> None:
        """Face the target when a pose starts (the new pose's first tick does not move yet),
        and every tick of the run pose while the target is more than 20 units away."""
        changed = _started(cr, self._seen_starts)
        self._seen_starts = cr.starts.copy()
        ids = cr.table.pose_ids
        for i in range(cr.count):
            if math.isnan(self.targets[i, 0]):
                continue
            pid = int(ids[cr.pose[i]])
            d = self.targets[i, :2] - self.bodies[i].position[:2]
            far = float(np.hypot(d[0], d[1]))
            if (changed[i] and pid not in self.no_snap and far > 1e-6) or \
                    (pid == RUN_POSE and far > K.RUN_FACE_MIN_DISTANCE):
                cr.facing[i] = _yaw_facing(d)

    def _warp(self, cr: "Crowd", i: int, d: np.ndarray, dt: float) -> np.ndarray:
        """This tick's move steered toward the target (see the module docstring)."""
        ck, p = cr.table.clock, int(cr.pose[i])
        if not ck.is_attack[p] or cr.blend_mode[i] != 0:
            return d
        valid = ck.attack_valid[p]
        t_end = float(ck.attack_times[p, valid, 1].max())
        t_now = float(cr.clock[i])
        if t_now >= t_end:
            return d
        loop = np.array([bool(cr.looping[i])])
        ka, kb, al = ck.locate(np.array([p]), np.array([t_now]), loop)
        ea, eb, el = ck.locate(np.array([p]), np.array([t_end]), loop)
        now = rm.sample_track(cr.table.track, ka, kb, al)
        end = rm.sample_track(cr.table.track, ea, eb, el)
        rest = rm.to_world(end - now, cr.facing[i:i + 1], cr.move_scale[i:i + 1])[0]
        r = d[:2] + rest[:2]
        goal = self.targets[i, :2] - self.bodies[i].position[:2]
        lr, lg = float(np.hypot(*r)), float(np.hypot(*goal))
        if lr < 1e-6:
            return d
        if self.reach > 0 and lg > 0:
            goal = goal * max(0.0, (lg - self.reach) / lg)
            lg = max(0.0, lg - self.reach)
        need = math.atan2(r[0] * goal[1] - r[1] * goal[0], float(np.dot(r, goal))) if lg > 1e-6 else 0.0
        limit = self.turn_rate * dt
        turn = max(-limit, min(limit, need))
        scale = max(1.0 / self.max_scale, min(self.max_scale, lg / lr))
        cs, sn = math.cos(turn), math.sin(turn)
        out = d.copy()
        out[0] = scale * (cs * d[0] - sn * d[1])
        out[1] = scale * (sn * d[0] + cs * d[1])
        cr.facing[i] = cr.facing[i] + turn
        return out


def _bind(mover: Union["WorldMover", "CrowdMover"], crowd: "Crowd", bodies: List[Body]) -> None:
    """What binding a mover to a crowd does, for either mover: the counts must agree, the
    crowd's mover is set, the pose starts seen so far are noted and the bodies placed."""
    if crowd.count != len(bodies):
        raise ValueError(f"the crowd has {crowd.count} characters, the mover {len(bodies)}")
    mover.crowd = crowd
    crowd.mover = mover
    mover._seen_starts = crowd.starts.copy()
    for i, b in enumerate(bodies):
        b.controller.position = crowd.position[i]


def _started(cr: "Crowd", seen: Optional[np.ndarray]) -> np.ndarray:
    """Which characters began a pose since the last move (``seen``: ``cr.starts`` then), the
    same pose played again included (the remake's ChangeAction resets the speed every time)."""
    return cr.starts != seen if seen is not None else np.ones(cr.count, bool)


def pose_flags(cr: "Crowd", started: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """The action table's flags of each character's playing pose (``cr.flags``), as the
    per-body inputs of :meth:`MotionCrowd.step`: ``ignore_gravity`` (C,) bool, the pose is
    flagged IgnoreGravity (vertical speed held at zero while it plays); ``xz_scale`` (C,),
    ``xz_velocity_scale`` where a pose flagged IgnoreXZVelocity ``started`` (scaled once, the
    remake's ResetWorldVelocity at ChangeAction), else 1."""
    fl = cr.flags
    ids = cr.table.pose_ids[cr.pose]
    grav = np.isin(ids, np.fromiter(fl.ignore_gravity, np.int64, len(fl.ignore_gravity)))
    xz_on = np.asarray(started, bool) & np.isin(ids, np.fromiter(fl.ignore_xz_velocity, np.int64,
                                                                 len(fl.ignore_xz_velocity)))
    return grav, np.where(xz_on, fl.xz_velocity_scale, 1.0)


def _apply_flags(b: Body, ignore_gravity: bool, xz_scale: float) -> None:
    """One body's share of :func:`pose_flags` (what :meth:`MotionCrowd.step` does with them)."""
    b.ignore_gravity = ignore_gravity
    if ignore_gravity:
        b.velocity[2] = 0.0
    if xz_scale != 1.0:
        b.velocity[:2] *= xz_scale


def _climb_pose(cr: "Crowd", i: int, pose: Optional[int]) -> None:
    """A wall run starts its pose (161-163, when the character has it); leaving the wall
    falls (the crowd's fall pose), as the remake's ProcessFall does."""
    tb = cr.table
    if pose is not None:
        if tb.has(pose):
            cr.play(pose, [i], CLIMB_BLEND)
    elif int(tb.pose_ids[cr.pose[i]]) in (K.POSE_CLIMB_UP, K.POSE_CLIMB_LEFT, K.POSE_CLIMB_RIGHT):
        cr.play(int(tb.pose_ids[cr.fall]), [i], CLIMB_BLEND)


class CrowdMover:
    """A :class:`meteor_anim.play.mover.Mover` that moves ``count`` characters through ``world``
    as one :class:`MotionCrowd` (one ``step`` a tick, arrays in and out).  With a crowd bound it
    does what :class:`WorldMover` does without a target: root motion and velocity as one
    controller move, the facing from the crowd, jumps, climb poses, and the action table's
    IgnoreGravity / IgnoreXZVelocity flags (:func:`pose_flags`); a crowd of one moves exactly
    like a WorldMover.  No facing snap or target warping: use :class:`WorldMover` for those."""

    def __init__(self, world: World, count: int = 1) -> None:
        if not (isinstance(count, (int, np.integer)) and count >= 1):
            raise ValueError(f"count must be a positive integer, got {count!r}")
        self.world = world
        self.motion = MotionCrowd(world, [(0.0, 0.0, 0.0)] * int(count))
        self.crowd: Optional["Crowd"] = None
        self._jump = np.full(int(count), np.nan)
        self._move = np.full((int(count), 2), np.nan)
        self._move_speed = np.full(int(count), K.MOVE_SPEED)
        self._seen_starts: Optional[np.ndarray] = None

    @property
    def bodies(self) -> List[Body]:
        return self.motion.bodies

    def set_move(self, char: int, move: Optional[MoveInput], speed: float = K.MOVE_SPEED) -> None:
        """Hold the stick for walking and running (as :meth:`WorldMover.set_move`), None to let go."""
        if move is None:
            self._move[int(char)] = np.nan
        else:
            move_velocity(move, 0.0, speed)          # checks the direction and the speed
            self._move[int(char)] = MOVE_DIRECTIONS[move] if isinstance(move, str) else (float(move[0]), float(move[1]))
        self._move_speed[int(char)] = float(speed)

    def bind(self, crowd: "Crowd") -> "CrowdMover":
        """Read poses and facings from ``crowd`` (and play climb poses on it)."""
        _bind(self, crowd, self.bodies)
        return self

    def jump(self, char: int, speed: float = K.JUMP_SPEED) -> None:
        """Take off at ``speed`` on the next tick (368.8: the full jump, apex 68)."""
        if not (math.isfinite(speed) and 0.0 <= speed <= K.SPEED_MAX):
            raise ValueError(f"jump speed must be in [0, {K.SPEED_MAX:g}], got {speed!r}")
        self._jump[int(char)] = speed

    def move(self, position: np.ndarray, delta: np.ndarray, dt: float) -> Moved:
        bodies = self.motion.bodies
        for i, b in enumerate(bodies):
            if not np.array_equal(position[i], b.position):
                b.controller.position = position[i]        # placed by the player: a teleport
        cr = self.crowd
        grav = xz = None
        if cr is not None:
            for b, f in zip(bodies, cr.facing.tolist()):
                b.yaw = f
            grav, xz = pose_flags(cr, _started(cr, self._seen_starts))
        was = [b.climb_pose for b in bodies]
        jump, self._jump = self._jump, np.full(len(bodies), np.nan)
        tick = self.motion.step(dt, delta, jump, ignore_gravity=grav, xz_scale=xz, move=self._move,
                                move_speed=self._move_speed)
        if cr is not None:
            for i, b in enumerate(bodies):
                if b.climb_pose != was[i]:
                    _climb_pose(cr, i, b.climb_pose)
            self._seen_starts = cr.starts.copy()
        return Moved(tick.position.copy(), tick.on_ground.copy(), tick.touching_wall.copy())


def _yaw_facing(direction: np.ndarray) -> float:
    """The facing (radians about +Z, 0 = native -Y) that looks along ``direction`` (x, y)."""
    return math.atan2(float(direction[0]), -float(direction[1]))
