"""The action player for a crowd: N characters of one skeleton, one batched tick.

Every per-character quantity lives in an array with one row per character (the pose's table
index, its clock, loop flag, blend, queued move, root-motion reference, position, facing,
window states), and one :meth:`Crowd.update` advances them all with array operations and
the runtime's jobs: no Python loop over characters.  The rules come from the game's clock
(:mod:`meteor_anim.model.timing`, :mod:`meteor_anim.model.clock`); this module only strings
them together and keeps the state.

A tick, ``update(dt)``:

1. blends progress; a freeze blend holds its pose's clock at the entry frame;
2. the other clocks advance (``TimingTable.advance``: loop snap, loop exit, end of pose);
3. every character's pose is sampled at its new clock (no lag: the pose shown at time ``t``
   is the clock's value at ``t``) and blended (:mod:`.blend`);
4. root motion: the change of ``d_base`` between the previous and this sample;
5. queued moves cut in at a Blend segment, finished poses chain (queued, link, idle/fall):
   the new poses start at once and are shown this tick;
6. windows (attack, NextPose, trail) are compared with the last tick and emit events;
7. forward kinematics to model-space matrices; the mover moves the characters.

Everything is float64 on the clock and in positions, float32 in poses, and no step depends
on how many characters share the tick, so the same inputs give bit-identical outputs.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..model import timing as T
from ..model.action_flags import GAME_FLAGS, ActionFlags, resolve_flags
from ..model.character import Character
from ..model.clock import DECIDE_AT_BLEND, DECIDE_NOW
from ..runtime import jobs
from . import root_motion as rm
from .blend import Inertialization, pair_blend, ramp
from .events import Event, EventLog, describe, rows_for
from .mover import Mover, PlaneMover
from .table import PlayerError, PoseTable

__all__ = ["Crowd", "MODES", "LOOP_MODES", "PlayerError"]

#: blend modes (codes 1..3 in the state arrays; 0 is "not blending")
MODES = ("freeze", "crossfade", "inertialize")
#: ``loop="game"`` applies the game's loop exits; ``"forever"`` keeps every loop looping (viewing)
LOOP_MODES = ("game", "forever")
_NONE, _FREEZE, _CROSSFADE, _INERTIALIZE = 0, 1, 2, 3
_WAIT_NONE, _WAIT_BLEND, _WAIT_END = 0, 1, 2
_EPS = 1e-9
#: most characters in one crowd (about 6 KB of state each for a 36-node skeleton)
MAX_CROWD = 100_000
Rows = Union[None, int, Sequence[int], np.ndarray]
Poses = Union[int, Sequence[int], np.ndarray]


def _mode_code(mode: str) -> int:
    if mode not in MODES:
        raise PlayerError(f"unknown blend mode {mode!r}; expected one of {', '.join(MODES)}")
    return MODES.index(mode) + 1


class Crowd:
    """``count`` characters of one :class:`~meteor_anim.model.character.Character`.

    Args:
        character: the loaded character (skeleton, poses, frames).
        count: number of characters.
        poses: ``.pos`` ids the crowd may play (default: every playable pose).
        idle: the pose a move ends into on the ground without a queued move or link.
        fall: the pose a move ends into in the air (the game's 152); idle when not playable.
        mode: default blend mode of :meth:`play` and :meth:`queue`.
        loop: ``"game"`` (the game's loop exits) or ``"forever"``.
        mover: where root motion takes the characters (default :class:`PlaneMover`).
        turn_with_root: let ``d_base``'s turn about Z turn the facing (off, as in the game).
        table: a prebuilt :class:`PoseTable` (default: ``PoseTable.of(character, poses)``, built once
            per character and pose list, then shared).
        flags: the per-pose movement flags (default the game's action table,
            :data:`~meteor_anim.model.action_flags.GAME_FLAGS`); poses in ``ignore_move`` give no
            root motion.  ``None`` or an empty :class:`ActionFlags`: every pose moves by its root motion.
    """

    def __init__(self, character: Character, count: int = 1, *, poses: Optional[Sequence[int]] = None,
                 idle: int = 0, fall: int = T.FALL_POSE, mode: str = "freeze", loop: str = "game",
                 mover: Optional[Mover] = None, turn_with_root: bool = False,
                 table: Optional[PoseTable] = None, flags: Optional[ActionFlags] = GAME_FLAGS) -> None:
        if not (isinstance(count, (int, np.integer)) and 1 <= int(count) <= MAX_CROWD):
            raise PlayerError(f"count must be an integer in [1, {MAX_CROWD}], got {count!r}")
        if loop not in LOOP_MODES:
            raise PlayerError(f"unknown loop mode {loop!r}; expected one of {', '.join(LOOP_MODES)}")
        self.default_mode = _mode_code(mode)
        self.table = table if table is not None else PoseTable.of(character, poses)
        self.character = self.table.character
        tb, c, n = self.table, int(count), self.table.num_nodes
        self.count, self.loop = c, loop
        self.mover: Mover = mover if mover is not None else PlaneMover()
        self.turn_with_root = bool(turn_with_root)
        self.flags = resolve_flags(flags)
        #: by pose index: the pose gives no root motion (the action table's IgnoreMove)
        self.ignore_move = np.array([int(i) in self.flags.ignore_move for i in tb.pose_ids], bool)
        self.idle = tb.optional_index(idle)
        if self.idle < 0:
            self.idle = 0
        fall_i = tb.optional_index(fall)
        self.fall = fall_i if fall_i >= 0 else self.idle
        self._fall_blend = T.blend_time(None, T.FALL)
        ck = tb.clock                        # d_base at each pose's LoopStart / LoopEnd key (M,2,4)
        keys = np.where(ck.has_loop[:, None], ck.offsets[:, None] - ck.start[:, None] + ck.loop_frames,
                        ck.offsets[:, None])
        self._loop_vals = tb.track[keys]
        self._parents = np.ascontiguousarray(self.character.skeleton.parents)
        self._leaves = tb.exit_kind
        self.time = 0.0
        # pose and clock
        self.pose = np.full(c, self.idle, np.int64)
        self.clock = np.zeros(c)
        self.looping = tb.clock.has_loop[self.pose].copy()
        self.fresh = np.ones(c, bool)        # the pose started since the last tick began (shown first now)
        self.starts = np.zeros(c, np.int64)  # poses started so far: a mover sees every start, a replay too
        self.frame = np.zeros(c, np.int64)
        # blends
        self.blend_mode = np.zeros(c, np.int8)
        self.blend_t = np.zeros(c)
        self.blend_len = np.zeros(c)
        self.old_pose = np.zeros(c, np.int64)            # crossfade: the pose faded out
        self.old_clock = np.zeros(c)
        self.old_looping = np.zeros(c, bool)
        self.old_prev = np.zeros((c, 4))
        self.old_held = np.zeros(c, bool)               # crossfade from a pose that was blending: held
        self._inert = Inertialization(c, n)
        # queued move
        self.q_pose = np.full(c, -1, np.int64)
        self.q_wait = np.zeros(c, np.int8)
        self.q_blend = np.full(c, np.nan)
        self.q_mode = np.zeros(c, np.int8)
        # character placement and root motion
        self.position = np.zeros((c, 3))
        self.velocity = np.zeros((c, 3))
        self.facing = np.zeros(c)                        # radians about +Z
        self.on_ground = np.ones(c, bool)
        self.touching_wall = np.zeros(c, bool)
        self.move_scale = np.ones(c)
        self.root_delta = np.zeros((c, 3))               # last tick's requested world move
        self.d_prev = np.zeros((c, 4))
        # windows
        self.attack = np.full(c, -1, np.int64)
        self.next_open = np.zeros(c, bool)
        self.drag = np.zeros(c, bool)
        # poses: rows [0, C) blend sources, rows [C, 2C) the shown local pose
        self._pair_rot = np.zeros((2 * c, n, 4), np.float32)
        self._pair_trans = np.zeros((2 * c, n, 3), np.float32)
        self._prev_rot = np.zeros((c, n, 4), np.float32)
        self._prev_trans = np.zeros((c, n, 3), np.float32)
        self._prev_valid = False
        self._last_dt = 1.0 / 30.0
        self._world_rot = np.zeros((c, n, 4), np.float32)
        self._world_pos = np.zeros((c, n, 3), np.float32)
        self._world_mat = np.zeros((c, n, 4, 4), np.float32)
        self._dirty = np.zeros(c, bool)      # started since the poses were last computed
        self._ka = np.zeros(c, np.int64)
        self._kb = np.zeros(c, np.int64)
        self._alpha = np.zeros(c, np.float32)
        self._log = EventLog()
        self.last_events = np.empty(0, self._log.take().dtype)
        self._sample(None)
        self.d_prev[:] = self._track_now(None)
        self._windows(None, None, None)
        self._kinematics()
        self._log.take()

    # views (poses started between ticks are computed when first read) ---------------------
    @property
    def local_rot(self) -> np.ndarray:
        """(C,N,4) float32 shown local rotations (``d_base`` at rest)."""
        self._flush()
        return self._pair_rot[self.count:]

    @property
    def local_trans(self) -> np.ndarray:
        self._flush()
        return self._pair_trans[self.count:]

    @property
    def world_rot(self) -> np.ndarray:
        """(C,N,4) float32 model-space rotations of the shown pose."""
        self._flush()
        return self._world_rot

    @property
    def world_pos(self) -> np.ndarray:
        self._flush()
        return self._world_pos

    @property
    def world_mat(self) -> np.ndarray:
        """(C,N,4,4) float32 model-space matrices of the shown pose (column vectors)."""
        self._flush()
        return self._world_mat

    def _flush(self, rows: Optional[np.ndarray] = None) -> None:
        """Compute the shown poses of characters started since the last tick (of ``rows``)."""
        d = self._dirty if rows is None else (self._dirty[rows] & True)
        if not d.any():
            return
        r = np.nonzero(self._dirty)[0] if rows is None else rows[d]
        self._sample(r)
        self._kinematics(r)
        self._dirty[r] = False

    @property
    def pose_ids(self) -> np.ndarray:
        """(C,) ``.pos`` id of the pose each character plays."""
        return self.table.pose_ids[self.pose]

    @property
    def blending(self) -> np.ndarray:
        return self.blend_mode != _NONE

    @property
    def facing_deg(self) -> np.ndarray:
        return np.degrees(self.facing)

    def _rows(self, chars: Rows) -> np.ndarray:
        if chars is None:
            return np.arange(self.count)
        r = np.atleast_1d(np.asarray(chars))
        if r.dtype.kind not in "iu" or r.ndim != 1:
            raise PlayerError("chars must be character indices (ints)")
        if r.size and (r.min() < 0 or r.max() >= self.count):
            raise PlayerError(f"character indices must be in [0, {self.count})")
        return np.unique(r.astype(np.int64))

    def _targets(self, pose: Poses, chars: Rows) -> Tuple[np.ndarray, np.ndarray]:
        """(rows, table index per row): one pose for every character, or one per character."""
        p = np.asarray(pose)
        if p.ndim == 0:
            if p.dtype.kind not in "iu":
                raise PlayerError(f"pose must be a .pos pose id (an integer), got {pose!r}")
            rows = self._rows(chars)
            return rows, np.full(rows.size, self.table.index_of(int(p)), np.int64)
        r = np.arange(self.count) if chars is None else np.atleast_1d(np.asarray(chars))
        if p.ndim != 1 or p.shape != r.shape or p.dtype.kind not in "iu":
            raise PlayerError(f"poses must be one pose id per character ({r.size}), got shape {p.shape}")
        rows = self._rows(r)
        if rows.size != r.size:
            raise PlayerError("each character may be given one pose per call")
        order = np.argsort(r, kind="stable")
        return rows, self.table.indices_of(p[order])

    # commands -----------------------------------------------------------------------------
    def play(self, pose: Poses, chars: Rows = None, blend: Optional[float] = None, mode: Optional[str] = None) -> None:
        """Start ``pose`` now (one id, or one per character of ``chars``).  ``blend=None``
        takes the game's time for an input that cuts in (the playing pose's NextPose Time,
        else 0; 0 when replaying the pose that plays)."""
        if blend is not None:
            self._check_blend(blend)
        self._mode_arg(mode, 0)                 # a bad mode is refused even with no character to start
        rows, new = self._targets(pose, chars)
        b = self._blend_arg(blend, rows, new, self.table.blend_cut)
        self._start(rows, new, b, self._mode_arg(mode, rows.size), self.time)

    def queue(self, pose: Poses, chars: Rows = None, blend: Optional[float] = None,
              mode: Optional[str] = None) -> np.ndarray:
        """Ask for ``pose`` next (one id, or one per character), the game's way; returns which
        characters took it (in the order of ``rows``: sorted character indices).

        Taken while the playing pose's NextPose window is open (a pose without NextPose
        takes it at any time: the game's action table, not in the files, decides there).  It
        then cuts in at once inside a Blend segment, waits before one, and after the last one
        waits for the end of the pose."""
        if blend is not None:
            self._check_blend(blend)
        self._mode_arg(mode, 0)
        rows, q = self._targets(pose, chars)
        ck, ids = self.table.clock, self.table.pose_ids
        p = self.pose[rows]
        ok = ck._input_open_unchecked(p, self.frame[rows]) | ~ck.has_next[p]
        self._log.add("queue_refused", rows[~ok], self.time, ids[p[~ok]], ids[q[~ok]])
        rows, q = rows[ok], q[ok]
        if not rows.size:
            return ok
        decision = ck._decide_unchecked(self.pose[rows], self.frame[rows])
        now = decision == DECIDE_NOW
        wait = rows[~now]
        self.q_pose[wait] = q[~now]
        self.q_wait[wait] = np.where(decision[~now] == DECIDE_AT_BLEND, _WAIT_BLEND, _WAIT_END)
        self.q_blend[wait] = np.nan if blend is None else self._check_blend(blend)
        self.q_mode[wait] = self._mode_arg(mode, 1)[0]
        self._log.add("queued", wait, self.time, ids[self.pose[wait]], ids[q[~now]])
        cut = rows[now]
        if cut.size:
            new = q[now]
            self._start(cut, new, self._blend_arg(blend, cut, new, self.table.blend_cut),
                        self._mode_arg(mode, cut.size), self.time)
        return ok

    def set_facing(self, degrees: Union[float, np.ndarray], chars: Rows = None) -> None:
        """Face ``degrees`` about +Z (0: the character's own axes; it walks towards -Y)."""
        d = np.asarray(degrees, dtype=np.float64)
        if not np.all(np.isfinite(d)):
            raise PlayerError("facing must be finite degrees")
        self.facing[self._rows(chars)] = np.radians(d)

    def place(self, position: Sequence[float], chars: Rows = None) -> None:
        """Put characters at ``position`` (x, y, z), native space."""
        p = np.asarray(position, dtype=np.float64)
        if p.shape[-1:] != (3,) or not np.all(np.isfinite(p)):
            raise PlayerError("position must be finite (x, y, z)")
        self.position[self._rows(chars)] = p

    def _check_blend(self, blend: float) -> float:
        b = float(blend)
        if not (np.isfinite(b) and 0.0 <= b <= 60.0):
            raise PlayerError(f"blend must be a number of seconds in [0, 60], got {blend!r}")
        return b

    def _blend_arg(self, blend: Optional[float], rows: np.ndarray, new: np.ndarray,
                   rule: np.ndarray) -> np.ndarray:
        if blend is not None:
            return np.full(rows.size, self._check_blend(blend))
        old = self.pose[rows]
        return np.where(new == old, 0.0, rule[old])

    def _mode_arg(self, mode: Optional[str], size: int) -> np.ndarray:
        code = self.default_mode if mode is None else _mode_code(mode)
        return np.full(size, code, np.int8)

    # starting a pose ------------------------------------------------------------------------
    def _start(self, rows: np.ndarray, new: np.ndarray, blend: np.ndarray, mode: np.ndarray, t: float,
               t_stop: Union[None, float, np.ndarray] = None, interrupted: Union[bool, np.ndarray] = True) -> None:
        """Switch ``rows`` to table poses ``new`` at time ``t`` (ChangeActionCore); the poses
        left stop at ``t_stop`` (default ``t``), cut off (``interrupted``) or at their end.

        The blend source is the pose shown now: for a pose changed during a tick, the pose
        shown at the previous tick, which is what the game snapshots (the bones applied in
        the frame in which the change happens)."""
        if not rows.size:
            return
        tb, ck = self.table, self.table.clock
        old = self.pose[rows]
        stop = t if t_stop is None else t_stop
        self._close_windows(rows, stop)
        self._log.add("pose_finished", rows, stop, tb.pose_ids[old], code=np.asarray(interrupted, dtype=np.int8))
        prev_ok = self._prev_valid
        self._flush(rows)                    # the pose shown now is the blend's source
        real = blend > T.BLEND_EPSILON
        # where each new pose starts (clock, keys, frame, root-motion reference): PoseTable.starts
        at = 4 * new + 2 * ck.is_attack[old] + real      # flat index of [pose, after attack, real blend]
        st = tb.starts
        start, ka, kb, al = (st.time.reshape(-1)[at], st.key_a.reshape(-1)[at], st.key_b.reshape(-1)[at],
                             st.alpha.reshape(-1)[at])
        code = np.where(real, mode, _NONE).astype(np.int8)
        c = self.count
        # blend sources before the state changes
        fr = rows[code == _FREEZE]
        if fr.size:
            self._pair_rot[fr] = self._pair_rot[c + fr]
            self._pair_trans[fr] = self._pair_trans[c + fr]
        cf = code == _CROSSFADE
        if cf.any():
            r = rows[cf]
            self.old_pose[r], self.old_clock[r], self.old_looping[r] = old[cf], self.clock[r], self.looping[r]
            self.old_prev[r] = self.d_prev[r]
            # a character that is blending shows a mix, not one playing pose: fade from what it
            # shows, held (no pop), with no root motion of its own
            held = self.blend_mode[r] != _NONE
            self.old_held[r] = held
            h = r[held]
            self._pair_rot[h] = self._pair_rot[c + h]
            self._pair_trans[h] = self._pair_trans[c + h]
        ii = code == _INERTIALIZE
        if ii.any():
            r = rows[ii]
            n_rot, n_trans = jobs.sample(tb.rotations, tb.translations, ka[ii], kb[ii], al[ii])
            cur_r, cur_t = self._pair_rot[c + r], self._pair_trans[c + r]
            prev_r, prev_t = (self._prev_rot[r], self._prev_trans[r]) if prev_ok else (cur_r, cur_t)
            self._inert.start(r, prev_r, prev_t, cur_r, cur_t, n_rot, n_trans, self._last_dt, blend[ii])
        self.pose[rows] = new
        self.clock[rows] = start
        self.looping[rows] = ck.has_loop[new]
        self.blend_mode[rows] = code
        self.blend_t[rows] = 0.0
        self.blend_len[rows] = np.where(real, blend, 0.0)
        self.q_pose[rows] = -1
        self.q_wait[rows] = _WAIT_NONE
        self.fresh[rows] = True
        self.starts[rows] += 1
        # what the tick needs at once (the frame for queued moves, the root-motion reference);
        # the pose itself is computed with the next tick or read (_flush)
        self._ka[rows], self._kb[rows], self._alpha[rows] = ka, kb, al
        self.frame[rows] = st.frame.reshape(-1)[at]
        self.d_prev[rows] = np.take(st.track.reshape(-1, 4), at, axis=0)
        self._dirty[rows] = True
        # a cut (code 0) is reported with the mode that was asked for
        self._log.add("pose_started", rows, t, tb.pose_ids[new], tb.pose_ids[old], np.where(real, blend, 0.0),
                      code=np.where(code > 0, code, mode).astype(np.int64) - 1)

    # sampling ------------------------------------------------------------------------------
    def _locate(self, rows: Optional[np.ndarray]) -> None:
        """Keys, weight and the game's current frame of ``rows`` (all when None) at their clocks."""
        ck = self.table.clock
        sel = slice(None) if rows is None else rows
        p, t = self.pose[sel], self.clock[sel]
        self._ka[sel], self._kb[sel], self._alpha[sel], self.frame[sel] = ck._locate_frame_unchecked(
            p, t, self.looping[sel])

    def _sample(self, rows: Optional[np.ndarray], locate: bool = True) -> None:
        """Shown local pose of ``rows`` (all when None) at their clocks, blends applied
        (``locate=False``: the keys in ``_ka``/``_kb``/``_alpha`` are already those)."""
        tb, ck, c = self.table, self.table.clock, self.count
        if locate:
            self._locate(rows)
        sel = slice(None) if rows is None else rows
        ka, kb, al = self._ka[sel], self._kb[sel], self._alpha[sel]
        if rows is None:
            jobs.sample(tb.rotations, tb.translations, ka, kb, al,
                        out_rot=self._pair_rot[c:], out_trans=self._pair_trans[c:])
            mode = self.blend_mode
            base = np.arange(c)
        else:
            r_, t_ = jobs.sample(tb.rotations, tb.translations, ka, kb, al)
            self._pair_rot[c + rows], self._pair_trans[c + rows] = r_, t_
            mode = self.blend_mode[rows]
            base = rows
        if not mode.any():
            return
        fr = base[mode == _FREEZE]
        cf = base[mode == _CROSSFADE]
        live = cf[~self.old_held[cf]]
        if live.size:
            oka, okb, oal = ck._locate_unchecked(self.old_pose[live], self.old_clock[live], self.old_looping[live])
            self._pair_rot[live], self._pair_trans[live] = jobs.sample(tb.rotations, tb.translations, oka, okb, oal)
        both = np.concatenate([fr, cf])
        if both.size:
            self._pair_rot[c + both], self._pair_trans[c + both] = pair_blend(
                self._pair_rot, self._pair_trans, both, ramp(self.blend_t[both], self.blend_len[both]))
        ii = base[mode == _INERTIALIZE]
        if ii.size:
            o_r = np.empty((ii.size,) + self._pair_rot.shape[1:], np.float32)
            o_t = np.empty((ii.size,) + self._pair_trans.shape[1:], np.float32)
            self._inert.apply(ii, self.blend_t[ii], self._pair_rot[c + ii], self._pair_trans[c + ii], o_r, o_t)
            self._pair_rot[c + ii], self._pair_trans[c + ii] = o_r, o_t

    def _track_now(self, rows: Optional[np.ndarray]) -> np.ndarray:
        sel = slice(None) if rows is None else rows
        return rm.sample_track(self.table.track, self._ka[sel], self._kb[sel], self._alpha[sel])

    def _kinematics(self, rows: Optional[np.ndarray] = None) -> None:
        c = self.count
        if rows is None:
            jobs.local_to_model(self._parents, self._pair_rot[c:], self._pair_trans[c:], want_matrices=True,
                                out_rot=self._world_rot, out_pos=self._world_pos, out_mat=self._world_mat)
        else:
            w = jobs.local_to_model(self._parents, self._pair_rot[c + rows], self._pair_trans[c + rows],
                                    want_matrices=True)
            self._world_rot[rows], self._world_pos[rows] = w.rot, w.pos
            assert w.mat is not None
            self._world_mat[rows] = w.mat
        if self.weapon is not None:        # issue 23: the holders follow the hands, every tick
            self.weapon.update(self._world_mat, rows)

    # weapons -------------------------------------------------------------------------------
    #: the weapon every character holds (:class:`~meteor_anim.play.weapons.CrowdWeapon`), or None
    weapon: Optional[Any] = None

    def set_weapon(self, weapon: Any) -> None:
        """Give every character ``weapon`` (a Weapon or HeldWeapon; None: empty hands); from
        then on each tick also computes :attr:`weapon_mat` and :attr:`weapon_trail`."""
        from .weapons import CrowdWeapon
        self.weapon = None if weapon is None else CrowdWeapon(self.character.skeleton, weapon, self.count)
        if self.weapon is not None:
            self._flush()
            self.weapon.update(self._world_mat, None)

    @property
    def weapon_mat(self) -> Optional[np.ndarray]:
        """(C,H,4,4) float32 model-space matrices of each character's weapon holders (the
        weapon meshes' matrices, one per hand held), or None without a weapon."""
        if self.weapon is None:
            return None
        self._flush()
        return self.weapon.mat

    @property
    def weapon_trail(self) -> Optional[np.ndarray]:
        """(C,H,2,3) model-space trail start/end points per hand (NaN without trail dummies)."""
        if self.weapon is None:
            return None
        self._flush()
        return self.weapon.trail

    # windows -------------------------------------------------------------------------------
    def _window_state(self, sel: Union[slice, np.ndarray]) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        ck, tb = self.table.clock, self.table
        p, t = self.pose[sel], self.clock[sel]
        attack = np.where(self.blend_mode[sel] == _FREEZE, -1, ck._attack_at_unchecked(p, t))
        nxt = ck._input_open_unchecked(p, self.frame[sel])
        span = np.take(tb.drag_times, p, axis=0)
        drag = (span[:, 0] <= t) & (t <= span[:, 1])
        return attack, nxt, drag

    def _windows(self, mask: Optional[np.ndarray], t0: Optional[float], c0: Optional[np.ndarray]) -> None:
        """Compare windows of ``mask`` rows (all when None) with their last state and emit
        on/off events.  With ``t0``/``c0`` (tick start time and clocks; NaN where the clock
        did not run smoothly), an edge is dated where the clock crossed it, else at ``self.time``."""
        rows = np.arange(self.count) if mask is None else np.nonzero(mask)[0]
        sel: Union[slice, np.ndarray] = slice(None) if mask is None else rows
        if not rows.size:
            return
        attack, nxt, drag = self._window_state(sel)
        tb, ck = self.table, self.table.clock
        p = self.pose[sel]
        now = self.time

        def emit(kind: str, r: np.ndarray, bound: np.ndarray, arg: Union[int, np.ndarray] = -1) -> None:
            if t0 is None or c0 is None:
                t: Union[float, np.ndarray] = now
            else:
                cc = c0[rows[r]]
                t = np.where(np.isfinite(cc), np.clip(t0 + (bound - cc), t0, now), now)
            self._log.add(kind, rows[r], t, tb.pose_ids[p[r]], arg)

        old_a = self.attack[sel]
        changed = old_a != attack
        off = np.nonzero((old_a >= 0) & changed)[0]
        if off.size:
            emit("attack_off", off, ck.attack_times[p[off], old_a[off], 1], old_a[off])
        on = np.nonzero((attack >= 0) & changed)[0]
        if on.size:
            emit("attack_on", on, ck.attack_times[p[on], attack[on], 0], attack[on])
        for kind_on, kind_off, old, new, span in (
                ("next_pose_open", "next_pose_close", self.next_open[sel], nxt, tb.next_times),
                ("drag_on", "drag_off", self.drag[sel], drag, tb.drag_times)):
            flip = old != new
            if not flip.any():
                continue
            o = np.nonzero(flip & old)[0]
            if o.size:
                emit(kind_off, o, span[p[o], 1])
            i = np.nonzero(flip & new)[0]
            if i.size:
                emit(kind_on, i, span[p[i], 0])
        self.attack[sel], self.next_open[sel], self.drag[sel] = attack, nxt, drag

    def _close_windows(self, rows: np.ndarray, t: Union[float, np.ndarray]) -> None:
        """Windows of the pose being left close when it stops (at ``t``, per row or one time)."""
        att = self.attack[rows]
        opened = (("attack_off", att >= 0), ("next_pose_close", self.next_open[rows]), ("drag_off", self.drag[rows]))
        if any(m.any() for _, m in opened):
            ids = self.table.pose_ids[self.pose[rows]]
            tt = np.broadcast_to(np.asarray(t, dtype=np.float64), rows.shape)
            for kind, m in opened:
                self._log.add(kind, rows[m], tt[m], ids[m], att[m] if kind == "attack_off" else -1)
        self.attack[rows] = -1
        self.next_open[rows] = False
        self.drag[rows] = False

    # the tick ------------------------------------------------------------------------------
    def update(self, dt: float) -> np.ndarray:
        """Advance every character by ``dt`` seconds; returns this tick's event rows
        (:data:`~meteor_anim.play.events.EVENT_DTYPE`, sorted by character, time, kind)."""
        dt = float(dt)
        if not (np.isfinite(dt) and 0.0 < dt <= 1.0):
            raise PlayerError(f"dt must be a number of seconds in (0, 1], got {dt!r}")
        tb, ck, c = self.table, self.table.clock, self.count
        t0, t1 = self.time, self.time + dt
        self._last_dt = dt
        self.fresh[:] = False
        # 1. blends progress; a freeze blend holds the clock
        blending = self.blend_mode != _NONE
        self.blend_t += np.where(blending, dt, 0.0)
        done = blending & (self.blend_t >= self.blend_len - _EPS)
        running = self.blend_mode != _FREEZE
        # 2. clocks
        p = self.pose.copy()
        c_prev = self.clock.copy()
        if self.loop == "game":
            leave = T.leaves_loop(self._leaves[p], self.on_ground)
        else:
            leave = np.zeros(c, bool)
        # the clock step alone (the crowd shows the pose at the new clock, step 3)
        t_new, lp_new, fin_new, end_new = ck._step_unchecked(p, self.clock, np.where(running, dt, 0.0),
                                                             self.looping, leave)
        finished = running & fin_new
        reach = running & end_new
        wrapped = reach & lp_new
        self.clock = np.where(running, np.where(finished, ck.duration[p], t_new), self.clock)
        self.looping = np.where(running, lp_new, self.looping)
        cf = np.nonzero(self.blend_mode == _CROSSFADE)[0]
        d_old = None
        if cf.size:
            op = self.old_pose[cf]
            o_t, o_lp, o_fin, o_end = ck._step_unchecked(op, self.old_clock[cf], dt, self.old_looping[cf])
            self.old_clock[cf] = np.where(o_fin, ck.duration[op], o_t)
            self.old_looping[cf] = o_lp
            oka, okb, oal = ck._locate_unchecked(op, self.old_clock[cf], self.old_looping[cf])
            o_cur = rm.sample_track(tb.track, oka, okb, oal)
            o_wrap = o_end & o_lp
            d_old = rm.tick_delta(self.old_prev[cf], o_cur, o_wrap, *self._loop_track(op))
            d_old[self.old_held[cf]] = 0.0
            self.old_prev[cf] = o_cur
        # 3. keys and current frame at the new clocks; 4. root motion
        self._locate(None)
        d_cur = self._track_now(None)
        w_rows = np.nonzero(wrapped)[0]
        delta = d_cur - self.d_prev                   # tick_delta's rule; its wrap case on the few that wrapped
        if w_rows.size:
            delta[w_rows] = rm.tick_delta(self.d_prev[w_rows], d_cur[w_rows], np.ones(w_rows.size, bool),
                                          *self._loop_track(p[w_rows]))
        delta[self.ignore_move[p]] = 0.0
        if d_old is not None:
            d_old[self.ignore_move[self.old_pose[cf]]] = 0.0
            w = ramp(self.blend_t[cf], self.blend_len[cf])[:, None]
            delta[cf] = w * delta[cf] + (1.0 - w) * d_old
        delta = np.where(running[:, None], delta, 0.0)
        self.d_prev = np.where(running[:, None], d_cur, self.d_prev)
        world = rm.to_world(delta, self.facing, self.move_scale)
        if self.turn_with_root:
            self.facing = self.facing + delta[:, 3]
        self.root_delta = world
        # events of the clocks
        if w_rows.size:
            at = t0 + (ck.loop_times[p[w_rows], 1] - c_prev[w_rows])
            self._log.add("loop_wrapped", w_rows, np.clip(at, t0, t1), tb.pose_ids[p[w_rows]])
        d_rows = np.nonzero(done)[0]
        if d_rows.size:
            self._log.add("blend_done", d_rows, np.clip(t1 - (self.blend_t[d_rows] - self.blend_len[d_rows]), t0, t1),
                          tb.pose_ids[p[d_rows]])
            self.blend_mode[d_rows] = _NONE
        self.time = t1
        # 5. queued moves cut in at a Blend segment; finished poses chain; one start for both
        smooth = running & ~reach & ~finished & ~done
        c0 = np.where(smooth, c_prev, np.nan)
        new = np.full(c, -1, np.int64)
        blend = np.zeros(c)
        mode = np.full(c, self.default_mode, np.int8)
        waiting = np.nonzero((self.q_wait == _WAIT_BLEND) & running & ~finished)[0]
        if waiting.size:
            cut = waiting[self._in_blend(self.pose[waiting], self.frame[waiting])]
            if cut.size:
                nq, cp = self.q_pose[cut], self.pose[cut]
                new[cut] = nq
                blend[cut] = np.where(np.isnan(self.q_blend[cut]), np.where(nq == cp, 0.0, tb.blend_cut[cp]),
                                      self.q_blend[cut])
                mode[cut] = self.q_mode[cut]
        fin = np.nonzero(finished)[0]
        stop = np.full(c, t1)
        if fin.size:
            stop[fin] = np.clip(t0 + (ck.duration[p[fin]] - c_prev[fin]), t0, t1)
            fp = self.pose[fin]
            queued = self.q_pose[fin]
            link = tb.link[fp]
            ground = self.on_ground[fin]
            nf = np.where(queued >= 0, queued, np.where(link >= 0, link, np.where(ground, self.idle, self.fall)))
            rule = np.where((queued < 0) & (link < 0) & ~ground, self._fall_blend, tb.blend_end[fp])
            new[fin] = nf
            blend[fin] = np.where((queued >= 0) & ~np.isnan(self.q_blend[fin]), self.q_blend[fin],
                                  np.where(nf == fp, 0.0, rule))
            mode[fin] = np.where(queued >= 0, self.q_mode[fin], self.default_mode)
        changed = np.nonzero(new >= 0)[0]
        if changed.size:
            self._start(changed, new[changed], blend[changed], mode[changed], t1, stop[changed], ~finished[changed])
            c0[changed] = np.nan
        # the shown pose of every character (those started since the last tick too); the one
        # it replaces is kept: an inertialization starting next takes the old pose's speed from it
        self._prev_rot[...] = self._pair_rot[c:]
        self._prev_trans[...] = self._pair_trans[c:]
        self._prev_valid = True
        self._sample(None, locate=False)
        # 6. windows, 7. kinematics and the move
        self._windows(None, t0, c0)
        self._kinematics()
        self._dirty[:] = False
        moved = self.mover.move(self.position, world, dt)
        self.velocity = (moved.position - self.position) / dt
        self.position = np.asarray(moved.position, dtype=np.float64)
        self.on_ground = np.asarray(moved.on_ground, dtype=bool)
        self.touching_wall = np.asarray(moved.touching_wall, dtype=bool)
        self.last_events = self._log.take()
        return self.last_events

    def _loop_track(self, p: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Track values at each pose's LoopEnd and LoopStart keys (C,4) each."""
        return self._loop_vals[p, 1], self._loop_vals[p, 0]

    def _in_blend(self, p: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """Whether the current frame is inside a Blend segment (the clock's decide says NOW
        and the pose has a Blend segment holding the frame)."""
        ck = self.table.clock
        f = frame[:, None]
        inside = (ck.blend_valid[p] & (ck.blend_frames[p, :, 0] <= f) & (f <= ck.blend_frames[p, :, 1])).any(axis=1)
        return inside & (ck._decide_unchecked(p, frame) == DECIDE_NOW)

    # reading events ------------------------------------------------------------------------
    def take_events(self) -> np.ndarray:
        """Events of commands given since the last tick (play, queue), sorted; they are not
        repeated by the next :meth:`update`."""
        return self._log.take()

    def events(self, char: int, records: Optional[np.ndarray] = None) -> List[Event]:
        """Readable events of character ``char`` from ``records`` (default: the last tick's)."""
        rec = self.last_events if records is None else records
        return describe(rows_for(rec, int(char)), self.table.window_info, MODES)

    def state(self, char: int) -> Dict[str, Any]:
        """One character's state as plain values (native space)."""
        i = int(char)
        return {"t": self.time, "position": [float(v) for v in self.position[i]],
                "velocity": [float(v) for v in self.velocity[i]], "facing_deg": float(np.degrees(self.facing[i])),
                "on_ground": bool(self.on_ground[i]), "touching_wall": bool(self.touching_wall[i]),
                "pose": int(self.table.pose_ids[self.pose[i]]), "frame": int(self.frame[i]),
                "blending": bool(self.blend_mode[i] != _NONE)}
