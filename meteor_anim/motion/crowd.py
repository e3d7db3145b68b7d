"""Many characters in one world, stepped together: arrays in, arrays out.

The batched path for crowds (and the benchmark): one call per tick for N characters, inputs
and outputs as ``(N, ...)`` arrays filled in place, no per-character Python objects on the
caller's side.  The collision queries stay one per character and pass (the world is shared,
the library answers one shape at a time); the rest of the tick is the same :class:`Body`
logic as for one character, so a crowd of one moves exactly like a Body.

The action table's movement flags come in as per-body arrays (the action player's
:class:`~meteor_anim.motion.driver.CrowdMover` derives them from the crowd's ``flags`` each
tick, as :class:`~meteor_anim.motion.driver.WorldMover` does for its bodies): ``ignore_gravity``
holds a body's vertical speed at 0 for the tick, ``xz_scale`` scales its horizontal speed
before the tick (pass it on the tick a flagged pose starts, 1 elsewhere).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from . import constants as K
from . import rules as R
from .body import Body
from .controller import CharacterController
from .world import Vec, World


@dataclass
class CrowdTick:
    """One tick of N characters (arrays owned by the crowd, overwritten by the next tick)."""
    position: np.ndarray        # (N, 3) feet
    velocity: np.ndarray        # (N, 3)
    on_ground: np.ndarray       # (N,) bool
    touching_wall: np.ndarray   # (N,) bool
    contact_normal: np.ndarray  # (N, 3); zeros where nothing was touched
    climb_pose: np.ndarray      # (N,) int16; -1 when not on a wall
    kick_pose: np.ndarray       # (N,) int16: the pose of a kick off a wall made this tick, else -1


class MotionCrowd:
    """N :class:`Body` objects sharing one :class:`World` (``integrator``: the Body's, for all)."""

    def __init__(self, world: World, positions: Sequence[Vec], yaw: Optional[Vec] = None, *,
                 integrator: str = "exact") -> None:
        pos = np.asarray(positions, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3 or not np.isfinite(pos).all():
            raise ValueError(f"positions must be (N, 3) finite numbers, got shape {pos.shape}")
        n = len(pos)
        yaws = np.zeros(n) if yaw is None else np.asarray(yaw, dtype=np.float64).reshape(n)
        self.world = world
        self.integrator = R.check_integrator(integrator)
        self.bodies = [Body(CharacterController(world, p), yaw=float(a), integrator=integrator)
                       for p, a in zip(pos, yaws)]
        self._out = CrowdTick(pos.copy(), np.zeros((n, 3)), np.zeros(n, bool), np.zeros(n, bool),
                              np.zeros((n, 3)), np.full(n, -1, np.int16), np.full(n, -1, np.int16))

    def __len__(self) -> int:
        return len(self.bodies)

    def step(self, dt: float, root_motion: Optional[np.ndarray] = None, jump: Optional[np.ndarray] = None,
             stick: Optional[np.ndarray] = None, *, ignore_gravity: Optional[np.ndarray] = None,
             xz_scale: Optional[np.ndarray] = None, move: Optional[np.ndarray] = None,
             move_speed: Optional[np.ndarray] = None, pose: Optional[np.ndarray] = None,
             kick: Optional[np.ndarray] = None) -> CrowdTick:
        """Advance every character by ``dt``.  ``root_motion`` (N, 3) world-space displacement;
        ``jump`` (N,) take-off speeds, NaN for no jump; ``stick`` (N,) bool (default held).
        The action table's flags: ``ignore_gravity`` (N,) bool, the Body's ``ignore_gravity``
        for this tick and on (True zeroes the vertical speed first; default: each body keeps
        its own); ``xz_scale`` (N,) in [0, 1], the horizontal speed is multiplied by it once,
        before this tick's move (default 1: unchanged).  ``move`` (N, 2): the stick held for
        walking and running, (right, forward) in [-1, 1], a row of NaN for none (the Body's
        ``move``: the game's ground speed, 135 forward and 45 otherwise at ``move_speed`` (N,)
        1000, the stick normalised first).  ``pose`` (N,) ints: the pose each character's
        player shows (the rules test it: a wall run starts only from 151, ...), -1 for none
        (the body then assumes its take-off's pose in the air; default: every body keeps its
        own); ``kick`` (N,) bool: the jump key in the air (:meth:`Body.wall_kick`)."""
        n = len(self.bodies)
        if not (math.isfinite(dt) and 0.0 < dt <= 1.0):
            raise ValueError(f"dt must be in (0, 1] seconds, got {dt!r}")
        rm = np.zeros((n, 3)) if root_motion is None else np.asarray(root_motion, dtype=np.float64)
        if rm.shape != (n, 3) or not np.isfinite(rm).all():
            raise ValueError(f"root_motion must be ({n}, 3) finite numbers")
        jumps = None if jump is None else np.asarray(jump, dtype=np.float64).reshape(n)
        sticks = np.ones(n, bool) if stick is None else np.asarray(stick, dtype=bool).reshape(n)
        grav = None if ignore_gravity is None else _bools("ignore_gravity", ignore_gravity, n)
        xz = None if xz_scale is None else np.asarray(xz_scale, dtype=np.float64)
        if xz is not None and (xz.shape != (n,) or not (np.isfinite(xz) & (xz >= 0.0) & (xz <= 1.0)).all()):
            raise ValueError(f"xz_scale must be ({n},) numbers in [0, 1], got shape {xz.shape}")
        sticks_held: list = [None] * n
        speeds = [K.MOVE_SPEED] * n
        if move is not None:
            mv = np.asarray(move, dtype=np.float64)
            if mv.shape != (n, 2):
                raise ValueError(f"move must be ({n}, 2) (right, forward) rows, got shape {mv.shape}")
            held = ~np.isnan(mv).any(axis=1)
            if not (np.abs(mv[held]) <= 1.0).all():
                raise ValueError("move components must be in [-1, 1] (NaN rows: no stick)")
            for i in np.nonzero(held)[0].tolist():
                sticks_held[i] = (float(mv[i, 0]), float(mv[i, 1]))
        if pose is not None:
            pz = np.asarray(pose)
            if pz.shape != (n,) or not np.issubdtype(pz.dtype, np.integer):
                raise ValueError(f"pose must be ({n},) integers (-1 for none), got shape {pz.shape} dtype {pz.dtype}")
        kicks = [False] * n if kick is None else _bools("kick", kick, n).tolist()
        if move_speed is not None:
            ms = np.asarray(move_speed, dtype=np.float64)
            if ms.shape != (n,) or not (np.isfinite(ms) & (ms >= 0.0) & (ms <= 1.0e5)).all():
                raise ValueError(f"move_speed must be ({n},) numbers in [0, 100000], got shape {ms.shape}")
            speeds = ms.tolist()
        # every argument checked: now the bodies change
        if grav is not None:
            for b, g in zip(self.bodies, grav.tolist()):
                b.ignore_gravity = g
                if g:
                    b.velocity[2] = 0.0
        if xz is not None:
            for i in np.nonzero(xz != 1.0)[0].tolist():
                self.bodies[i].velocity[:2] *= xz[i]
        if pose is not None:
            for b, q in zip(self.bodies, pz.tolist()):
                b.pose = None if q < 0 else int(q)
        o = self._out
        rows = rm.tolist()
        jl = None if jumps is None else jumps.tolist()
        sl = sticks.tolist()
        pos, vel, nrm = [], [], []
        ground, wall, climb, kicked = [], [], [], []
        zero = (0.0, 0.0, 0.0)
        for i, b in enumerate(self.bodies):
            j = None if jl is None or jl[i] != jl[i] else jl[i]      # NaN: no jump
            r = b.step(dt, rows[i], jump=j, stick=sl[i], move=sticks_held[i], move_speed=speeds[i], kick=kicks[i])
            pos.append(r.position)
            vel.append(r.velocity)
            ground.append(r.on_ground)
            wall.append(r.touching_wall)
            cn = r.contact_normal
            nrm.append(zero if cn is None else cn)
            climb.append(-1 if r.climb_pose is None else r.climb_pose)
            kicked.append(-1 if r.kick_pose is None else r.kick_pose)
        o.position[:] = pos
        o.velocity[:] = vel
        o.on_ground[:] = ground
        o.touching_wall[:] = wall
        o.contact_normal[:] = nrm
        o.climb_pose[:] = climb
        o.kick_pose[:] = kicked
        return o


def _bools(name: str, value: np.ndarray, n: int) -> np.ndarray:
    """A per-body flag array: (n,) of bools (or 0/1), else a ValueError naming it."""
    a = np.asarray(value)
    if a.shape != (n,) or not (a.dtype == bool or (np.issubdtype(a.dtype, np.number) and np.isin(a, (0, 1)).all())):
        raise ValueError(f"{name} must be ({n},) bools, got shape {a.shape} dtype {a.dtype}")
    return a.astype(bool)
