"""The character controller's rules, each a small function named for what the game does.

Written from the Unity remake (MU = ``MeteorUnit.cs``, MC = ``MeteorController.cs``, MB =
``MeteorBehaviour.cs``, P = ``ResLoader/PoseStatus.cs``; lines approximate, at its HEAD); the
numbers are in :mod:`.constants`.  :class:`~meteor_anim.motion.body.Body` and the movers apply
them; a batched mover can call the same functions row by row.  Directions are native space
(Z up); ``front`` is the character's front (its facing), ``(x, y)`` or ``(x, y, 0)``.
"""
from __future__ import annotations

import math
from typing import AbstractSet, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import constants as K

#: how the Body turns a tick's velocity into motion: ``exact`` (this project's default: the
#: exact integral for the tick's constant accelerations, so a trajectory does not depend on the
#: tick) or ``game`` (the remake's per-frame order: move by ``v * dt``, then add gravity)
INTEGRATORS = ("exact", "game")
#: a direction: two or three numbers (only x and y are read)
Direction = Union[Sequence[float], np.ndarray]


def check_integrator(integrator: str) -> str:
    """``integrator`` if it is one of :data:`INTEGRATORS`, else a ValueError naming them."""
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    return integrator


# ---------------------------------------------------------------- rule 8: the stick (MC ~1781)
def stick_direction(right: float, forward: float) -> Optional[Tuple[float, float]]:
    """The stick as the game reads it: ``mInputVector.normalized`` (MC ~1781), so every held
    stick has length 1 (a diagonal is (0.707, 0.707), a half-pushed stick a full one); None
    for a stick at rest (Unity's ``normalized`` gives zero under 1e-5: UpdateMoveInput returns)."""
    m = math.hypot(right, forward)
    if not m > 1e-5:
        return None
    return right / m, forward / m


def ground_speed(right: float, forward: float, speed: float) -> Tuple[float, float]:
    """(sideways, forward) ground speed for a normalised stick (MC ~1831-1833): forward
    ``0.135 x speed``, back and sideways ``0.045 x speed``; a diagonal at 1000 is 95.5 / 31.8."""
    fwd = forward * speed * (K.MOVE_FORWARD if forward >= 0 else K.MOVE_OTHER)
    return right * speed * K.MOVE_OTHER, fwd


# ---------------------------------------------------------------- jump poses
def jump_pose(direction: Optional[str]) -> int:
    """The pose a jump plays (MB ``Jump`` ~70-86): 151 standing or forward, 157 back, 153
    right, 155 left."""
    return {None: K.POSE_JUMP, "forward": K.POSE_JUMP, "back": K.POSE_JUMP_BACK,
            "right": K.POSE_JUMP_RIGHT, "left": K.POSE_JUMP_LEFT}[direction]


# ---------------------------------------------------------------- rule 11: starting a wall run
def wall_run_may_start(pose: Optional[int], climbing: bool, floating: bool) -> bool:
    """The pose condition of a wall run's start (MU ~1607-1613): only from jump 151, while
    climbing, or from 180 (JumpFallOnGround) while floating; a side or back jump, a kick or
    any other rising pose does not start one."""
    return pose == K.POSE_JUMP or climbing or (pose == K.POSE_JUMP_FALL_ON_GROUND and floating)


# ---------------------------------------------------------------- rule 7: kicks off a wall
def _axes(front: Direction) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(front, left, right) of a facing, horizontal unit vectors."""
    f = np.array([float(front[0]), float(front[1]), 0.0])
    left = np.array([-f[1], f[0], 0.0])
    return f, left, -left


def wall_run_kick(climb_pose: int, front: Direction, wall_normal: Optional[Direction],
                  rising_on_wall: bool) -> Tuple[np.ndarray, int]:
    """The jump key on a wall run: (the new velocity, the pose it plays).

    Rising and touching the wall (MB ~333-336): ProcessTouchWallJump (MU ~1465-1478): from
    161, 100 back and 100 up (157); from 163 (ClimbRight), 200 to the right, 100 along the
    wall's normal (off the wall) and 200 up (160); from 162, the same to the left (159).
    Otherwise (MB ~338-340) ProcessJump2 on the wall (MU ~1413-1424): 100 back and 100 up
    from 161, 100 right and 100 up from 163, 100 left and 100 up from 162.  Never 447.2 up:
    that is :func:`mid_jump_kick`'s."""
    f, left, right = _axes(front)
    up = np.array([0.0, 0.0, 1.0])
    n = np.zeros(3) if wall_normal is None else np.array([float(wall_normal[0]), float(wall_normal[1]), 0.0])
    v = K.JUMP2_VELOCITY
    if climb_pose == K.POSE_CLIMB_RIGHT:
        side, pose = right, K.POSE_WALL_LEFT_JUMP
    elif climb_pose == K.POSE_CLIMB_LEFT:
        side, pose = left, K.POSE_WALL_RIGHT_JUMP
    else:
        return (-f + up) * v, K.POSE_JUMP_BACK
    if rising_on_wall:
        return (2.0 * side + n + 2.0 * up) * v, pose
    return (side + up) * v, pose


def kicks_off_nearby_wall(pose: Optional[int], vertical_speed: float) -> bool:
    """Whether the jump key, off a wall run, looks for a wall to kick off (MB ~342-347):
    in a jump pose (151-160) while rising."""
    return pose in K.KICK_FROM_POSES and vertical_speed > 0.0


def kick_rays(front: Direction) -> List[Tuple[np.ndarray, int]]:
    """ProcessJump2's three rays from the feet (MU ~1432-1444), in the game's order, with the
    pose each plays when it finds the nearest wall: front-left 45 degrees (160, WallLeftJump),
    front (157, JumpBack), front-right 45 degrees (159, WallRightJump); length 13."""
    f, _, _ = _axes(front)
    a = math.radians(K.KICK_RAY_ANGLE_DEG)
    ca, sa = math.cos(a), math.sin(a)
    fl = np.array([f[0] * ca - f[1] * sa, f[0] * sa + f[1] * ca, 0.0])
    fr = np.array([f[0] * ca + f[1] * sa, -f[0] * sa + f[1] * ca, 0.0])
    return [(fl, K.POSE_WALL_LEFT_JUMP), (f, K.POSE_JUMP_BACK), (fr, K.POSE_WALL_RIGHT_JUMP)]


def nearest_kick_ray(distances: Sequence[Optional[float]]) -> Optional[int]:
    """Which of :func:`kick_rays` hit the nearest wall (the first of equals, as the game's
    strict ``<``), or None when none hit."""
    best, found = 100.0, None
    for i, d in enumerate(distances):
        if d is not None and d < best:
            best, found = d, i
    return found


def mid_jump_kick(ray: Direction) -> np.ndarray:
    """The velocity of ProcessJump2's kick off the wall a ray found (MU ~1445-1459): 100
    horizontally away from the wall (from the hit point toward the feet: against the ray) and
    CalcVelocity(100) = 447.2 up, a jump that rises 100."""
    return np.array([-float(ray[0]) * K.JUMP2_VELOCITY, -float(ray[1]) * K.JUMP2_VELOCITY, K.WALL_KICK_UP])


# ---------------------------------------------------------------- rule 9: a move started in the air
def move_start_zeroes_vertical(on_ground: bool, pose: Optional[int]) -> bool:
    """LinkAction (P ~340-341, 360-361): a move started by input (cut in at once, or taken to
    wait for the end of the pose) while not ``IsOnGround()`` zeroes the vertical speed; in a
    jump pose (:data:`~.constants.JUMP_POSES`) IsOnGround is false (MU ~590-593).  A move that
    waits for a Blend segment does not (P ~349-352 returns before)."""
    return not on_ground or pose in K.JUMP_POSES


# ---------------------------------------------------------------- rule 10: the facing snap
#: the outgoing poses after which a pose start does not face a locked target (P ~748)
NO_SNAP_FROM = K.DEFENCE_POSES | K.HURT_POSES
#: the incoming poses that do not face it: idle, for the player (P ~758, ``idx != Idle``)
NO_SNAP_INTO = frozenset({K.POSE_IDLE})


def snap_to_target(outgoing: int, incoming: int, no_snap_from: AbstractSet[int] = NO_SNAP_FROM,
                   no_snap_into: AbstractSet[int] = NO_SNAP_INTO) -> bool:
    """Whether a pose start faces a locked target (ChangeAction, P ~748-769): the test is on
    the pose being **left** (``!onDefence && !onhurt`` of the active action before the change:
    defence 11-19, 40-88, 480-482, 490-500, 513-519, hurt 90-121), and the player does not
    turn into idle."""
    return outgoing not in no_snap_from and incoming not in no_snap_into


# ---------------------------------------------------------------- rule 12: the 500 cap
def clamp_fall(vertical_speed: float) -> float:
    """ProcessVelocity's only cap (MU ~932-933): the falling speed at -500 (SpeedMax); rising
    speed and horizontal speed are not capped there.  The game's other use of the cap,
    AddWorldVelocity (MU ~1759-1765, each axis of the sum within +-500), serves pushes this
    project does not model (off a wall while floating, by another character)."""
    return vertical_speed if vertical_speed >= -K.SPEED_MAX else -K.SPEED_MAX

