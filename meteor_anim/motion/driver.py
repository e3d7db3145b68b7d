"""The action player's mover for a World: root motion through the game's controller, jumps,
facing snap to a locked target, and target warping.

:class:`WorldMover` plugs into :class:`meteor_anim.play.Crowd` (``Crowd(ch, n, mover=m)``
then ``m.bind(crowd)``).  Each tick the crowd hands it the world-space move root motion asks
for; it adds the character's velocity (gravity, jumps, friction, wall runs: :class:`Body`)
and makes **one** controller move of the sum, so walls block root motion: a lunge into a wall
ends pressed against it.

A wall run (the Body's rule: touching a wall while rising fast in jump 151) starts its climb
pose on the crowd (161-163, blend 0.1 s, when the character has it); falling off the wall
plays the crowd's fall pose; a kick off a wall plays its pose (157, 159 or 160).  Each tick
the bodies are told the pose the crowd plays (the rules test it: :mod:`.rules`), and
:meth:`WorldMover.queue` / :meth:`CrowdMover.queue` queue a move the game's way, zeroing the
vertical speed of a character that starts one in the air.

Facing and homing (game-behaviour notes section 7):

* **facing snap** (the game's): when a pose starts and a target is locked, the character
  turns to face it, except when the pose it **leaves** is a defence (11-19, 40-88, 480-482,
  490-500, 513-519) or hurt (90-121) pose, and except into idle (:func:`.rules.snap_to_target`);
  attack poses do not turn by themselves after that; while running (pose 144) it keeps
  facing a target more than 20 units away.
* **target warping** (this project's; the game has none): while an attack pose plays and
  before its last Attack window closes, the pose's remaining planar root motion ``R`` (from
  the ``d_base`` track: this tick's move plus the rest up to the window's end) is steered
  toward the target ``D``: turned toward it by at most ``turn_rate_deg`` per second (the
  facing turns with it) and scaled by ``|D| / |R|`` within ``[1/max_scale, max_scale]``.
  The warped move still goes through the controller, so a strike never passes a wall.

:class:`CrowdMover` is the batched variant for many characters: a :class:`MotionCrowd` under
the crowd, with the same root motion, jumps, kicks, queued moves, climb poses and action-table
flags (:func:`pose_flags`, shared with :class:`WorldMover`), without facing snap or warping.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..model.clock import DECIDE_AT_BLEND
from ..play.mover import Moved
from ..play import root_motion as rm
from . import constants as K
from . import rules as R
from .body import JUMP_DIRECTIONS, MOVE_DIRECTIONS, Body, MoveInput, TickResult, move_velocity
from .controller import CharacterController
from .crowd import MotionCrowd
from .world import Vec, World

if TYPE_CHECKING:   # the crowd is only read and steered, never built here
    from ..play.crowd import Crowd

#: poses the facing snap does not turn into: idle (the player's rule, P ~758)
NO_SNAP_POSES = R.NO_SNAP_INTO
#: poses whose end does not turn to the target: defence and hurt (P ~748)
NO_SNAP_FROM = R.NO_SNAP_FROM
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
                 no_snap: Sequence[int] = tuple(NO_SNAP_POSES), no_snap_from: Sequence[int] = tuple(NO_SNAP_FROM),
                 integrator: str = "exact") -> None:
        if not (isinstance(count, (int, np.integer)) and count >= 1):
            raise ValueError(f"count must be a positive integer, got {count!r}")
        for name, v, lo in (("turn_rate_deg", turn_rate_deg, 0.0), ("max_scale", max_scale, 1.0), ("reach", reach, 0.0)):
            if not (math.isfinite(v) and v >= lo):
                raise ValueError(f"{name} must be finite and >= {lo:g}, got {v!r}")
        R.check_integrator(integrator)
        self.world = world
        self.integrator = integrator
        self.bodies: List[Body] = [Body(CharacterController(world, (0.0, 0.0, 0.0)), integrator=integrator)
                                   for _ in range(int(count))]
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
        self.no_snap_from = frozenset(int(p) for p in no_snap_from)
        self.crowd: Optional["Crowd"] = None
        self._seen_starts: Optional[np.ndarray] = None
        self._seen_pose: Optional[np.ndarray] = None      # the crowd's poses at the last move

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
        """The jump key in the air on the next tick (:meth:`Body.wall_kick`): off a wall run
        100 off the wall and 200 up (or 100 up), rising in a jump near a wall 100 away and 447.2 up."""
        self._kick[int(char)] = True

    def queue(self, char: int, pose: int, blend: Optional[float] = None, mode: Optional[str] = None) -> bool:
        """Queue ``pose`` on the bound crowd as the game's input does (:meth:`Crowd.queue`);
        taken in the air it zeroes the vertical speed (:func:`queue_move`).  Returns whether
        the crowd took it."""
        return queue_move(self, self.bodies, int(char), pose, blend, mode)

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
                b.pose = int(cr.table.pose_ids[cr.pose[i]])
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
            if cr is not None:
                _play_motion_pose(cr, i, was, r.climb_pose, r.kick_pose)
            out[i] = r.position
            ground[i] = r.on_ground
            wall[i] = r.touching_wall
        if cr is not None:
            if self.snap:
                self._snap(cr)
            # the starts seen, so a flagged pose's start counts once, and the poses left
            self._seen_starts = cr.starts.copy()
            self._seen_pose = cr.pose.copy()
        return Moved(out, ground, wall)

    # facing and homing ----------------------------------------------------------------------
    def _snap(self, cr: "Crowd") -> None:
        """Face the target when a pose starts (the new pose's first tick does not move yet)
        unless the pose left or the one started says not (:func:`.rules.snap_to_target`; the
        pose left is the one the mover saw at its last move), and every tick of the run pose
        while the target is more than 20 units away."""
        changed = _started(cr, self._seen_starts)
        ids = cr.table.pose_ids
        left = cr.pose if self._seen_pose is None else self._seen_pose
        for i in range(cr.count):
            if math.isnan(self.targets[i, 0]):
                continue
            pid = int(ids[cr.pose[i]])
            d = self.targets[i, :2] - self.bodies[i].position[:2]
            far = float(np.hypot(d[0], d[1]))
            turn = changed[i] and R.snap_to_target(int(ids[left[i]]), pid, self.no_snap_from, self.no_snap)
            if (turn and far > 1e-6) or (pid == RUN_POSE and far > K.RUN_FACE_MIN_DISTANCE):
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
    if isinstance(mover, WorldMover):
        mover._seen_pose = crowd.pose.copy()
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


def queue_move(mover: Union["WorldMover", "CrowdMover"], bodies: List[Body], char: int, pose: int,
               blend: Optional[float], mode: Optional[str]) -> bool:
    """Queue ``pose`` for ``char`` on the mover's crowd (the game's LinkAction): when the crowd
    takes it and it does not wait for a Blend segment (it cut in at once, or waits for the end
    of the pose), a character in the air has its vertical speed zeroed (:meth:`Body.start_move`)."""
    cr = mover.crowd
    if cr is None:
        raise ValueError("queue needs a bound crowd (mover.bind(crowd))")
    was = int(cr.starts[char])
    bodies[char].pose = int(cr.table.pose_ids[cr.pose[char]])     # LinkAction tests the pose playing
    decision = int(cr.table.clock.decide(cr.pose[char:char + 1], cr.frame[char:char + 1])[0])
    took = bool(cr.queue(pose, [char], blend, mode)[0])
    if took and (int(cr.starts[char]) != was or decision != DECIDE_AT_BLEND):
        bodies[char].start_move()
    return took


def _play_motion_pose(cr: "Crowd", i: int, was: Optional[int], climb: Optional[int], kick: Optional[int]) -> None:
    """The poses motion starts on the crowd: a kick's (157/159/160, blend 0.1 s, as Jump3),
    else a wall run's climb pose or the fall off it (:func:`_climb_pose`)."""
    if kick is not None:
        if cr.table.has(kick):
            cr.play(kick, [i], CLIMB_BLEND)
        elif was is not None:
            _climb_pose(cr, i, None)
    elif climb != was:
        _climb_pose(cr, i, climb)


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
    IgnoreGravity / IgnoreXZVelocity flags (:func:`pose_flags`), kicks and queued moves; a
    crowd of one moves exactly like a WorldMover.  No facing snap or target warping: use
    :class:`WorldMover` for those."""

    def __init__(self, world: World, count: int = 1, *, integrator: str = "exact") -> None:
        if not (isinstance(count, (int, np.integer)) and count >= 1):
            raise ValueError(f"count must be a positive integer, got {count!r}")
        self.world = world
        self.integrator = R.check_integrator(integrator)
        self.motion = MotionCrowd(world, [(0.0, 0.0, 0.0)] * int(count), integrator=integrator)
        self.crowd: Optional["Crowd"] = None
        self._jump = np.full(int(count), np.nan)
        self._kick = np.zeros(int(count), bool)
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

    def wall_kick(self, char: int) -> None:
        """The jump key in the air on the next tick (as :meth:`WorldMover.wall_kick`)."""
        self._kick[int(char)] = True

    def queue(self, char: int, pose: int, blend: Optional[float] = None, mode: Optional[str] = None) -> bool:
        """Queue ``pose`` on the bound crowd the game's way (as :meth:`WorldMover.queue`)."""
        return queue_move(self, self.bodies, int(char), pose, blend, mode)

    def move(self, position: np.ndarray, delta: np.ndarray, dt: float) -> Moved:
        bodies = self.motion.bodies
        for i, b in enumerate(bodies):
            if not np.array_equal(position[i], b.position):
                b.controller.position = position[i]        # placed by the player: a teleport
        cr = self.crowd
        grav = xz = poses = None
        if cr is not None:
            for b, f in zip(bodies, cr.facing.tolist()):
                b.yaw = f
            grav, xz = pose_flags(cr, _started(cr, self._seen_starts))
            poses = cr.table.pose_ids[cr.pose]
        was = [b.climb_pose for b in bodies]
        jump, self._jump = self._jump, np.full(len(bodies), np.nan)
        kick, self._kick = self._kick, np.zeros(len(bodies), bool)
        tick = self.motion.step(dt, delta, jump, ignore_gravity=grav, xz_scale=xz, move=self._move,
                                move_speed=self._move_speed, pose=poses, kick=kick)
        if cr is not None:
            for i, b in enumerate(bodies):
                k = int(tick.kick_pose[i])
                _play_motion_pose(cr, i, was[i], b.climb_pose, None if k < 0 else k)
            self._seen_starts = cr.starts.copy()
        return Moved(tick.position.copy(), tick.on_ground.copy(), tick.touching_wall.copy())


def _yaw_facing(direction: np.ndarray) -> float:
    """The facing (radians about +Z, 0 = native -Y) that looks along ``direction`` (x, y)."""
    return math.atan2(float(direction[0]), -float(direction[1]))
