"""The action player for a crowd: N characters of one skeleton, one batched tick.

Every per-character quantity lives in an array with one row per character (the pose's table
index, its clock, loop flag, blend, queued move, stun, root-motion reference, position,
facing, window states), and one :meth:`Crowd.update` advances them all with array
operations and the runtime's jobs: no Python loop over characters.  The rules come from the
game's clock (:mod:`meteor_anim.model.timing`, :mod:`meteor_anim.model.clock`) and its
per-frame code, ``PoseStatus.UpdateAnimation2`` (P 926-1010) and ``PlayNextKeyFrame``
(P 793-898) of the Unity remake; docs/player.md names the lines of every rule.

A tick, ``update(dt)``, is the animation half of one game frame (MeteorUnit.NetUpdate runs
the animation, MU 696, then the input, MU 704: the commands given between two ticks are that
input, judged on the frame the tick showed):

1. a freeze blend that has not reached its time adds ``dt`` and shows the mix (P 949-952);
   one that has is cleared with the clock still held at the entry frame (P 996-999);
2. every other character shows its pose at its clock, **then** the clock adds ``dt``
   (P 929-938): ``clock`` and ``frame`` are the shown time and the game's current frame;
3. root motion: the change of ``d_base`` since the last shown sample of the same pose;
4. windows (attack, trail, NextPose) at the shown time, with events;
5. a queued move waiting for a Blend segment cuts in when the shown frame is inside one
   (TestInputLink, P 815, 1420-1440); a loop reaching LoopEnd snaps back, holds for a stun
   or leaves (P 818-842, PlayPosEvent 1122-1169); a pose whose clock reached End chains
   (OnActionFinished, P 381-518): queued move, link, idle or fall.  The new poses are
   shown from the next tick, blending from the pose shown now;
6. forward kinematics of the shown poses; the mover moves the characters.

Everything is float64 on the clock and in positions, float32 in poses, and no step depends
on how many characters share the tick, so the same inputs give bit-identical outputs.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..model import input_gate as G
from ..model import timing as T
from ..model.action_flags import GAME_FLAGS, ActionFlags, resolve_flags
from ..model.character import Character
from ..model.clock import DECIDE_AT_BLEND, DECIDE_NOW
from ..runtime import jobs
from . import root_motion as rm
from .blend import Inertialization, pair_blend, ramp
from .controls import KeyPresses
from .events import QUEUE_REASONS, Event, EventLog, describe, rows_for
from .mover import Mover, PlaneMover
from .table import PlayerError, PoseTable

__all__ = ["Crowd", "MODES", "LOOP_MODES", "SWALLOW_MODES", "REPLAY_MODES", "ROOT_MODES", "PlayerError",
           "QUEUE_REASONS"]

#: blend modes (codes 1..3 in the state arrays; 0 is "not blending")
MODES = ("freeze", "crossfade", "inertialize")
#: ``loop="game"`` applies the game's loop exits; ``"forever"`` keeps every loop looping (viewing)
LOOP_MODES = ("game", "forever")
#: a move queued past the last Blend of a non-attack pose with NextPose: ``"game"`` starts it
#: and at once its link or idle in its place (P 397-402, 473-477, 510-515); ``"take"`` plays it
SWALLOW_MODES = ("game", "take")
#: replaying the pose that plays: ``"game"`` always cuts (P 771-772); ``"asked"`` honours an
#: explicit ``blend=``
REPLAY_MODES = ("game", "asked")
#: root motion: ``"game"`` as ApplyPose (P 1065-1092: the reference is the entry frame's
#: d_base, P 1302-1306, and a loop's wrap takes the plain difference, stepping back);
#: ``"smooth"``: the reference is the first shown sample and a wrap adds the loop's last stretch
ROOT_MODES = ("game", "smooth")
_NONE, _FREEZE, _CROSSFADE, _INERTIALIZE = 0, 1, 2, 3
#: queued move: none; waits for a Blend segment (LinkInput, P 348); waits for the end of an
#: attack pose (LinkInput, P 366); queued at the end of a non-attack pose with NextPose
#: (QueuedAction2, P 370, swallowed at the end by default)
_WAIT_NONE, _WAIT_BLEND, _WAIT_END, _WAIT_SWALLOW = 0, 1, 2, 3
_EPS = 1e-9
#: most characters in one crowd (about 6 KB of state each for a 36-node skeleton)
MAX_CROWD = 100_000
Rows = Union[None, int, Sequence[int], np.ndarray]
Poses = Union[int, Sequence[int], np.ndarray]


def _choice(name: str, value: str, allowed: Tuple[str, ...]) -> str:
    if value not in allowed:
        raise PlayerError(f"unknown {name} {value!r}; expected one of {', '.join(allowed)}")
    return value


def _mode_code(mode: str) -> int:
    if mode not in MODES:
        raise PlayerError(f"unknown blend mode {mode!r}; expected one of {', '.join(MODES)}")
    return MODES.index(mode) + 1


class Crowd(KeyPresses):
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
        swallow: :data:`SWALLOW_MODES` (``"game"``: a move queued at the end of a non-attack pose
            with NextPose is replaced by its link or idle; ``"take"``: it plays).
        replay: :data:`REPLAY_MODES` (``"game"``: replaying the playing pose cuts; ``"asked"``:
            an explicit blend is kept).
        root: :data:`ROOT_MODES` (``"game"``: the remake's root motion; ``"smooth"``: loop-safe).
        combos: the combo table :meth:`queue` and :meth:`press` follow: ``"game"`` (default) the
            folder's ``characteract`` (``Character.combos``; none when the folder has none), a
            :class:`~meteor_anim.model.combos.ComboGraph`, or None (no table: any move may follow).
    """

    def __init__(self, character: Character, count: int = 1, *, poses: Optional[Sequence[int]] = None,
                 idle: int = 0, fall: int = T.FALL_POSE, mode: str = "freeze", loop: str = "game",
                 mover: Optional[Mover] = None, turn_with_root: bool = False,
                 table: Optional[PoseTable] = None, flags: Optional[ActionFlags] = GAME_FLAGS,
                 swallow: str = "game", replay: str = "game", root: str = "game",
                 combos: Any = "game") -> None:
        if not (isinstance(count, (int, np.integer)) and 1 <= int(count) <= MAX_CROWD):
            raise PlayerError(f"count must be an integer in [1, {MAX_CROWD}], got {count!r}")
        self.loop = _choice("loop mode", loop, LOOP_MODES)
        self.swallow = _choice("swallow mode", swallow, SWALLOW_MODES)
        self.replay = _choice("replay mode", replay, REPLAY_MODES)
        self.root = _choice("root-motion mode", root, ROOT_MODES)
        self.default_mode = _mode_code(mode)
        self.table = table if table is not None else PoseTable.of(character, poses)
        self.character = self.table.character
        tb, c, n = self.table, int(count), self.table.num_nodes
        ck = tb.clock
        self.count = c
        self.mover: Mover = mover if mover is not None else PlaneMover()
        self.turn_with_root = bool(turn_with_root)
        self.flags = resolve_flags(flags)
        self.combos = self.character.combos if isinstance(combos, str) and combos == "game" else combos
        self._controls: Any = None           # play.controls.Controls, made when first needed
        #: by pose index: the pose gives no root motion (the action table's IgnoreMove)
        self.ignore_move = np.array([int(i) in self.flags.ignore_move for i in tb.pose_ids], bool)
        #: by pose index: the input gate's answer before the NextPose window (model.input_gate)
        self.gate_kind = G.gate_kind(tb.pose_ids, ck.has_next)
        #: by pose index: the pose never ends by itself (struggle 112/113, P 394-395)
        self.no_end = np.isin(tb.pose_ids, T.STRUGGLE_POSES)
        #: by pose index: d_base at each pose's entry frame [after a non-attack, after an attack]
        #: (the root-motion reference of a new pose, ChangeActionCore P 1302-1306)
        self._entry_track = tb.track[ck.offsets[:, None] + ck.entry_frames - ck.start[:, None]]
        self.idle = tb.optional_index(idle)
        if self.idle < 0:
            self.idle = 0
        fall_i = tb.optional_index(fall)
        self.fall = fall_i if fall_i >= 0 else self.idle
        self._fall_blend = T.blend_time(None, T.FALL)
        keys = np.where(ck.has_loop[:, None], ck.offsets[:, None] - ck.start[:, None] + ck.loop_frames,
                        ck.offsets[:, None])       # d_base at each pose's LoopStart / LoopEnd key (M,2,4)
        self._loop_vals = tb.track[keys]
        self._parents = np.ascontiguousarray(self.character.skeleton.parents)
        self._leaves = tb.exit_kind
        self.time = 0.0
        # pose and clock
        self.pose = np.full(c, self.idle, np.int64)
        self.clock = np.zeros(c)             # the shown time (PoseStatus.playedTimeFadeInWrapped)
        self.next_clock = np.zeros(c)        # the clock the next tick shows (playedTimeFadeIn)
        self.looping = ck.has_loop[self.pose].copy()
        self.fresh = np.ones(c, bool)        # the pose started since the last tick began (shown from the next)
        self.starts = np.zeros(c, np.int64)  # poses started so far: a mover sees every start, a replay too
        self.frame = np.zeros(c, np.int64)   # the game's current frame (curIndex)
        self.stun = np.zeros(c)              # seconds of stun left (PoseStraight); > 0 refuses input
        self._locked = np.zeros(c, bool)     # the stun counts down in the loop (LockCurrentFrame)
        self._rm_same = np.zeros(c, bool)    # the pose was shown last tick (lastPosIdx == pose)
        self._jumped = np.ones(c, bool)      # the clock was set (start, snap): no crossing to date
        self._c0 = np.full(c, np.nan)        # during a tick: the clocks shown by the last one (NaN: jumped)
        self._wrapped = np.zeros(c, bool)    # the clock snapped to LoopStart at the last tick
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
        self._ka = np.zeros(c, np.int64)
        self._kb = np.zeros(c, np.int64)
        self._alpha = np.zeros(c, np.float32)
        self._log = EventLog()
        self.last_events = np.empty(0, self._log.take().dtype)
        # the first pose is shown at once (its clock at 0), as if one tick had shown it
        self._locate(None)
        self._sample(None, locate=False)
        self.frame[:] = ck.entry_frames[self.pose, 0]
        self.d_prev[:] = self._entry_track[self.pose, 0] if self.root == "game" else self._track_now(None)
        self._kinematics()

    # views --------------------------------------------------------------------------------
    @property
    def local_rot(self) -> np.ndarray:
        """(C,N,4) float32 shown local rotations (``d_base`` at rest): the pose the last tick
        showed (a pose started since is shown from the next tick, as in the game)."""
        return self._pair_rot[self.count:]

    @property
    def local_trans(self) -> np.ndarray:
        return self._pair_trans[self.count:]

    @property
    def world_rot(self) -> np.ndarray:
        """(C,N,4) float32 model-space rotations of the shown pose."""
        return self._world_rot

    @property
    def world_pos(self) -> np.ndarray:
        return self._world_pos

    @property
    def world_mat(self) -> np.ndarray:
        """(C,N,4,4) float32 model-space matrices of the shown pose (column vectors)."""
        return self._world_mat

    @property
    def pose_ids(self) -> np.ndarray:
        """(C,) ``.pos`` id of the pose each character plays."""
        return self.table.pose_ids[self.pose]

    @property
    def blending(self) -> np.ndarray:
        """A blend is running (the game's ``InTransition``: its hold frame included)."""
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

    # commands ----------------------------------------------------------------------------
    def play(self, pose: Poses, chars: Rows = None, blend: Optional[float] = None, mode: Optional[str] = None) -> None:
        """Start ``pose`` now (one id, or one per character of ``chars``), ChangeAction.
        ``blend=None`` takes the game's time for an input that cuts in (the playing pose's
        NextPose Time, else 0).  Replaying the pose that plays cuts (P 771-772) unless the
        crowd was made with ``replay="asked"`` and ``blend`` is given.  Not gated: a hit or a
        script's command (the game's own ChangeAction calls are not gated either)."""
        if blend is not None:
            self._check_blend(blend)
        self._mode_arg(mode, 0)                 # a bad mode is refused even with no character to start
        rows, new = self._targets(pose, chars)
        b = self._blend_arg(blend, rows, new, self.table.blend_cut)
        self._start(rows, new, b, self._mode_arg(mode, rows.size), self.time)

    def accepts(self, chars: Rows = None) -> np.ndarray:
        """Why each character would refuse a move now (:data:`model.input_gate.REASONS` codes,
        0 = it takes one): the game's ``AcceptInput`` on the frame shown (MC 257-325) and
        the stun (MC 1932).  ``queue`` (and a controls layer's key presses) ask this."""
        rows = self._rows(chars)
        p = self.pose[rows]
        ck = self.table.clock
        return G.gate(self.gate_kind[p], self.frame[rows], ck._next_f0[p], ck._next_f1[p], self.stun[rows])

    def queue(self, pose: Poses, chars: Rows = None, blend: Optional[float] = None,
              mode: Optional[str] = None, allow_any: bool = False) -> np.ndarray:
        """Ask for ``pose`` next (one id, or one per character), the game's way; returns which
        characters took it (in the order of ``rows``: sorted character indices).

        Refused (event ``queue_refused``, its code the reason, :meth:`accepts`) in the poses
        that take no input, outside the NextPose window, during a stun.  Taken, it follows
        PoseStatus.LinkAction (P 325-377) at the frame shown: inside a Blend segment it cuts
        in at once; before one it waits for it; past the last one an attack pose keeps it
        for its end and another pose with NextPose queues it for its end (where the game
        replaces it by its link or idle: ``swallow``); a pose without either takes it at once.

        With a combo table (``combos``), a move of the table (a pose in one of its groups) that
        the table does not let follow the playing pose is refused too (``queue_refused`` with
        reason ``table_refuses``); ``allow_any=True`` skips that check."""
        if blend is not None:
            self._check_blend(blend)
        self._mode_arg(mode, 0)
        rows, q = self._targets(pose, chars)
        ck, ids = self.table.clock, self.table.pose_ids
        p = self.pose[rows]
        why = G.gate(self.gate_kind[p], self.frame[rows], ck._next_f0[p], ck._next_f1[p], self.stun[rows])
        ok = why == G.OK
        self._log.add("queue_refused", rows[~ok], self.time, ids[p[~ok]], ids[q[~ok]], code=why[~ok])
        if self.combos is not None and not allow_any:
            table_no = ok & ~self.controls.allowed[p, q]
            self._log.add("queue_refused", rows[table_no], self.time, ids[p[table_no]], ids[q[table_no]],
                          code=QUEUE_REASONS.index("table_refuses"))
            ok &= ~table_no
        rows, q = rows[ok], q[ok]
        if not rows.size:
            return ok
        p = self.pose[rows]
        decision = ck._decide_unchecked(p, self.frame[rows])
        now = decision == DECIDE_NOW
        wait_kind = np.where(decision == DECIDE_AT_BLEND, _WAIT_BLEND,
                             np.where(ck.is_attack[p], _WAIT_END, _WAIT_SWALLOW)).astype(np.int8)
        # QueueAction2 keeps the first move queued (P 308-311); LinkInput the last (P 348, 366)
        keep = ~now & (wait_kind == _WAIT_SWALLOW) & (self.q_wait[rows] == _WAIT_SWALLOW)
        take = ~now & ~keep
        wait = rows[take]
        self.q_pose[wait] = q[take]
        self.q_wait[wait] = wait_kind[take]
        self.q_blend[wait] = np.nan if blend is None else self._check_blend(blend)
        self.q_mode[wait] = self._mode_arg(mode, 1)[0]
        self._log.add("queued", wait, self.time, ids[p[take]], ids[q[take]], code=wait_kind[take])
        cut = rows[now]
        if cut.size:
            new = q[now]
            self._start(cut, new, self._blend_arg(blend, cut, new, self.table.blend_cut),
                        self._mode_arg(mode, cut.size), self.time)
        return ok

    def set_stun(self, seconds: Union[float, np.ndarray], chars: Rows = None) -> None:
        """Stun characters for ``seconds`` (PoseStatus.LockTime: a hit's TargetValue or
        DefenseValue, MU 2541-2737): no queued move is taken while it lasts (MC 1932), and a
        looping pose holds its loop until it runs out (P 818-829, 1124-1128), counting from
        the first time it reaches LoopEnd.  Struggle 112/113 set 0.32 s themselves."""
        d = np.asarray(seconds, dtype=np.float64)
        if not np.all(np.isfinite(d)) or np.any(d < 0) or np.any(d > 3600):
            raise PlayerError("stun must be seconds in [0, 3600]")
        self.stun[self._rows(chars)] = d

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
        """The blend of each start: ``blend`` when given, else ``rule`` of the playing pose;
        a replay cuts unless ``replay="asked"`` and ``blend`` was given (P 771-772)."""
        old = self.pose[rows]
        b = rule[old] if blend is None else np.full(rows.size, self._check_blend(blend))
        if blend is None or self.replay == "game":
            b = np.where(new == old, 0.0, b)
        return b

    def _mode_arg(self, mode: Optional[str], size: int) -> np.ndarray:
        code = self.default_mode if mode is None else _mode_code(mode)
        return np.full(size, code, np.int8)

    # starting a pose ------------------------------------------------------------------------
    def _start(self, rows: np.ndarray, new: np.ndarray, blend: np.ndarray, mode: np.ndarray, t: float,
               interrupted: Union[bool, np.ndarray] = True) -> None:
        """Switch ``rows`` to table poses ``new`` at time ``t`` (PoseStatus.ChangeActionCore,
        P 1240-1362); the poses left stop then, cut off (``interrupted``) or at their end.

        The blend source is the pose shown now (GetCurrentSnapShot, P 1311: the bones of the
        last tick, which for a change during a tick is that tick's pose).  The new pose's
        current frame is its entry frame (P 1295-1299), its clock the entry frame's key
        time for a real blend (held there while it lasts) or 0 for a cut (P 1308-1324); it
        is shown from the next tick."""
        if not rows.size:
            return
        tb, ck = self.table, self.table.clock
        old = self.pose[rows]
        self._close_windows(rows, t)
        self._log.add("pose_finished", rows, t, tb.pose_ids[old], code=np.asarray(interrupted, dtype=np.int8))
        prev_ok = self._prev_valid
        real = blend > T.BLEND_EPSILON
        # where each new pose starts (clock, keys, frame, root-motion reference): PoseTable.starts
        after = ck.is_attack[old]
        at = 4 * new + 2 * after + real      # flat index of [pose, after attack, real blend]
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
            self.old_pose[r], self.old_clock[r], self.old_looping[r] = old[cf], self.next_clock[r], self.looping[r]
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
        # lastPosIdx = the pose left (P 1267-1268): only a replay moves on its first shown tick
        self._rm_same[rows] = (new == old) if self.root == "game" else False
        self.pose[rows] = new
        self.clock[rows] = start
        self.next_clock[rows] = start
        self.looping[rows] = ck.has_loop[new]
        self.blend_mode[rows] = code
        self.blend_t[rows] = 0.0
        self.blend_len[rows] = np.where(real, blend, 0.0)
        self.q_pose[rows] = -1
        self.q_wait[rows] = _WAIT_NONE
        self.q_blend[rows] = np.nan
        self.fresh[rows] = True
        self.starts[rows] += 1
        self._jumped[rows] = True
        self._wrapped[rows] = False
        self._locked[rows] = False
        strug = self.no_end[new]                  # struggle: a stun of at least 0.32 s (P 1357-1360)
        if strug.any():
            sr = rows[strug]
            self.stun[sr] = np.where(self.stun[sr] <= T.STRUGGLE_STUN, T.STRUGGLE_STUN, self.stun[sr])
        # the entry pose's keys (a freeze blend blends into them); the frame is the entry
        # frame, the root-motion reference its d_base (the game's) or the first sample's
        self._ka[rows], self._kb[rows], self._alpha[rows] = ka, kb, al
        self.frame[rows] = ck.entry_frames[new, after.astype(np.int64)]
        if self.root == "game":
            self.d_prev[rows] = self._entry_track[new, after.astype(np.int64)]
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
            self.weapon.update(self._world_mat, None)

    @property
    def weapon_mat(self) -> Optional[np.ndarray]:
        """(C,H,4,4) float32 model-space matrices of each character's weapon holders (the
        weapon meshes' matrices, one per hand held), or None without a weapon."""
        if self.weapon is None:
            return None
        return self.weapon.mat

    @property
    def weapon_trail(self) -> Optional[np.ndarray]:
        """(C,H,2,3) model-space trail start/end points per hand (NaN without trail dummies)."""
        if self.weapon is None:
            return None
        return self.weapon.trail

    # windows -------------------------------------------------------------------------------
    def _window_state(self, sel: Union[slice, np.ndarray], shown: Union[bool, np.ndarray]
                      ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Attack block, NextPose window, trail of ``sel``: at the shown time where the clock
        ran this tick (``shown``, one flag or one per row), else (blending, just started) no
        attack and no trail; the NextPose window always at the current frame (what
        AcceptInput reads, MC 296-302)."""
        ck, tb = self.table.clock, self.table
        p = self.pose[sel]
        nxt = ck._input_open_unchecked(p, self.frame[sel])
        if shown is False:
            return np.full(p.shape, -1, np.int64), nxt, np.zeros(p.shape, bool)
        t = self.clock[sel]
        attack = ck._attack_at_unchecked(p, t)
        span = np.take(tb.drag_times, p, axis=0)
        drag = (span[:, 0] <= t) & (t <= span[:, 1])
        if shown is not True:
            attack = np.where(shown, attack, -1)
            drag &= shown
        return attack, nxt, drag

    def _windows(self, mask: Optional[np.ndarray], t0: Optional[float], c0: Optional[np.ndarray],
                 shown: Union[bool, np.ndarray] = True) -> None:
        """Compare windows of ``mask`` rows (all when None) with their last state and emit
        on/off events.  With ``t0``/``c0`` (tick start time and clocks; NaN where the clock
        did not run smoothly), an edge is dated where the clock crossed it, else at ``self.time``."""
        rows = np.arange(self.count) if mask is None else np.nonzero(mask)[0]
        sel: Union[slice, np.ndarray] = slice(None) if mask is None else rows
        if not rows.size:
            return
        attack, nxt, drag = self._window_state(sel, shown)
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
        """Advance every character by ``dt`` seconds, one game frame (see the module);
        returns this tick's event rows (:data:`~meteor_anim.play.events.EVENT_DTYPE`, sorted
        by character, time, kind)."""
        dt = float(dt)
        if not (np.isfinite(dt) and 0.0 < dt <= 1.0):
            raise PlayerError(f"dt must be a number of seconds in (0, 1], got {dt!r}")
        tb, ck, c = self.table, self.table.clock, self.count
        t0, t1 = self.time, self.time + dt
        self.time = t1
        self._last_dt = dt
        self.fresh[:] = False
        mode = self.blend_mode
        # 1. freeze blends: a frame of the blend (P 949-952), or the hold that ends it (P 996-999)
        frz = mode == _FREEZE
        hold = frz & (self.blend_t >= self.blend_len - _EPS)
        self.blend_t = np.where(frz & ~hold, self.blend_t + dt, self.blend_t)
        h_rows = np.nonzero(hold)[0]
        if h_rows.size:
            self._log.add("blend_done", h_rows, t1, tb.pose_ids[self.pose[h_rows]])
            self.blend_mode[h_rows] = _NONE
            self.blend_t[h_rows] = 0.0
            self.blend_len[h_rows] = 0.0
        # 2. the other clocks: show the pose at the clock, then add dt (P 929-938)
        run = ~frz
        r = np.nonzero(run)[0]
        p = self.pose[r]
        c_prev = self.clock.copy()
        cont = run & ~self._jumped                     # shown last tick too, the clock ran smoothly
        s_t = ck._wrap_unchecked(p, self.next_clock[r], self.looping[r])
        self.clock[r] = s_t
        self._ka[r], self._kb[r], self._alpha[r], self.frame[r] = ck._locate_frame_unchecked(p, s_t, self.looping[r])
        self.next_clock[r] = self.next_clock[r] + dt
        self._jumped[r] = False
        # crossfade / inertialize: the weight runs with the clock
        other = run & (mode != _NONE)
        self.blend_t = np.where(other, self.blend_t + dt, self.blend_t)
        o_done = np.nonzero(other & (self.blend_t >= self.blend_len - _EPS))[0]
        # 3. root motion of the shown samples (ApplyPose, P 1071-1087)
        d_cur = rm.sample_track(tb.track, self._ka[r], self._kb[r], self._alpha[r])
        same = self._rm_same[r]
        delta = np.zeros((c, 4))
        dr = np.where(same[:, None], d_cur - self.d_prev[r], 0.0)
        if self.root == "smooth":
            w = np.nonzero(same & self._wrapped[r])[0]
            if w.size:
                dr[w] = rm.tick_delta(self.d_prev[r[w]], d_cur[w], np.ones(w.size, bool), *self._loop_track(p[w]))
        dr[self.ignore_move[p]] = 0.0
        delta[r] = dr
        upd = same if self.root == "game" else np.ones(r.size, bool)
        self.d_prev[r[upd]] = d_cur[upd]
        self._wrapped[r] = False
        cf = np.nonzero(self.blend_mode == _CROSSFADE)[0]
        if cf.size:
            op = self.old_pose[cf]
            # the old pose too: shown at its clock (old_clock, sampled by _sample), then + dt
            o_s = ck._wrap_unchecked(op, self.old_clock[cf], self.old_looping[cf])
            o_t, o_lp, o_fin, _ = ck._step_unchecked(op, self.old_clock[cf], dt, self.old_looping[cf])
            o_next = np.where(o_fin, ck.duration[op], o_t)
            self.old_clock[cf] = o_s
            oka, okb, oal = ck._locate_unchecked(op, o_s, self.old_looping[cf])
            o_cur = rm.sample_track(tb.track, oka, okb, oal)
            d_old = o_cur - self.old_prev[cf]
            d_old[self.old_held[cf] | self.ignore_move[op]] = 0.0
            self.old_prev[cf] = o_cur
            wgt = ramp(self.blend_t[cf], self.blend_len[cf])[:, None]
            delta[cf] = wgt * delta[cf] + (1.0 - wgt) * d_old
        world = rm.to_world(delta, self.facing, self.move_scale)
        if self.turn_with_root:
            self.facing = self.facing + delta[:, 3]
        self.root_delta = world
        # the shown poses (the one they replace is kept for an inertialization starting next)
        self._prev_rot[...] = self._pair_rot[c:]
        self._prev_trans[...] = self._pair_trans[c:]
        self._prev_valid = True
        self._sample(None, locate=False)
        if cf.size:
            self.old_clock[cf], self.old_looping[cf] = o_next, o_lp
        if o_done.size:
            self._log.add("blend_done", o_done, t1, tb.pose_ids[self.pose[o_done]])
            self.blend_mode[o_done] = _NONE
        # 5. TestInputLink (P 815), loops (P 818-842), OnActionFinished (P 844-846); the
        # windows of a pose left are taken at its shown time first (_start_changes)
        self._c0 = np.where(cont, c_prev, np.nan)
        self._advance(r, p, t1)
        # 4. windows at the shown time (ChangeAttack, ChangeWeaponTrail, P 796-797); none for
        # the characters that did not show their pose's clock (blending, just started)
        self._windows(None, t0, self._c0, shown=run & ~self.fresh)
        # 6. kinematics and the move
        self._kinematics()
        moved = self.mover.move(self.position, world, dt)
        self.velocity = (moved.position - self.position) / dt
        self.position = np.asarray(moved.position, dtype=np.float64)
        self.on_ground = np.asarray(moved.on_ground, dtype=bool)
        self.touching_wall = np.asarray(moved.touching_wall, dtype=bool)
        self.last_events = self._log.take()
        return self.last_events

    def _advance(self, r: np.ndarray, p: np.ndarray, t1: float) -> None:
        """The rest of PlayNextKeyFrame for the characters ``r`` (playing poses ``p``) whose
        clock ran this tick: queued moves cutting in at a Blend, loops, ends, new poses."""
        tb, ck, c = self.table, self.table.clock, self.count
        n_clock = self.next_clock[r]
        new = np.full(r.size, -1, np.int64)
        blend = np.zeros(r.size)
        mode = np.full(r.size, self.default_mode, np.int8)
        early = np.zeros(r.size, bool)               # PlayNextKeyFrame returned before its end
        # TestInputLink: a move waiting for a Blend segment cuts in when the frame is in one
        wq = self.q_wait[r] == _WAIT_BLEND
        if wq.any():
            wi = np.nonzero(wq)[0]
            wq[wi] = self._in_blend(p[wi], self.frame[r[wi]])
        if wq.any():
            qp = self.q_pose[r[wq]]
            new[wq] = qp
            qb = self.q_blend[r[wq]]
            blend[wq] = np.where(np.isnan(qb), tb.blend_cut[p[wq]], qb)
            mode[wq] = self.q_mode[r[wq]]
            early |= wq
        # loops
        lp = self.looping[r] & ~wq
        if lp.any():
            t_ls, t_le = ck._loop_t0[p], ck._loop_t1[p]
            locked = lp & self._locked[r]
            if locked.any():                          # the stun counts down (P 819-828)
                lr = r[locked]
                self.stun[lr] = np.where(self.stun[lr] > 0.0, self.stun[lr] - self._last_dt, self.stun[lr])
            expired = locked & (self.stun[r] <= 0.0)
            if expired.any():
                er = r[expired]
                self.looping[er] = False
                self._locked[er] = False
                n_clock[expired] = t_le[expired]
                self._jumped[er] = True
                early |= expired
            reach = lp & ~expired & (n_clock >= t_le - _EPS)
            if reach.any():                           # PlayPosEvent (P 1122-1169)
                stunned = reach & (self.stun[r] > 0.0)
                self._locked[r[stunned]] = True
                leave = np.zeros(r.size, bool)
                if self.loop == "game":
                    ri = np.nonzero(reach & ~stunned)[0]
                    leave[ri] = T.leaves_loop(self._leaves[p[ri]], self.on_ground[r[ri]])
                stay = reach & ~leave
                self.looping[r[leave]] = False
                n_clock = np.where(stay, t_ls, np.where(leave, t_le, n_clock))
                rr = r[reach]
                self._jumped[rr] = True
                self._wrapped[r[stay]] = True
                self._log.add("loop_wrapped", r[stay], t1, tb.pose_ids[p[stay]])
                early |= reach
        # the end of the pose (P 844-846)
        fin = ~lp & ~wq & (n_clock >= ck.duration[p] - _EPS) & ~self.no_end[p]
        self.next_clock[r] = n_clock
        if fin.any():
            early |= fin
            fr = r[fin]
            fp = p[fin]
            queued = self.q_pose[fr]
            qw = self.q_wait[fr]
            link = tb.link[fp]
            ground = self.on_ground[fr]
            swallow = (qw == _WAIT_SWALLOW) & (self.swallow == "game")
            has_q = queued >= 0
            # the queued move (LinkInput or QueuedAction2, P 397-402 / 501-507), else the link,
            # idle or fall (P 470-515)
            nf = np.where(has_q, queued, np.where(link >= 0, link, np.where(ground, self.idle, self.fall)))
            rule = np.where(~has_q & (link < 0) & ~ground, self._fall_blend, tb.blend_end[fp])
            qb = self.q_blend[fr]
            new[fin] = nf
            blend[fin] = np.where(has_q & ~np.isnan(qb), qb, rule)
            mode[fin] = np.where(has_q, self.q_mode[fr], self.default_mode)
            self._rm_same[r[~early]] = True
            ch = np.nonzero(new >= 0)[0]
            self._start_changes(r[ch], new[ch], blend[ch], mode[ch], t1, ~fin[ch])
            sw = fr[swallow]
            if sw.size:                   # QueuedAction2 falls through (no return, P 397-402):
                q_i = self.pose[sw]       # the move's own link, or idle / fall, at once (P 470-515)
                q_link = tb.link[q_i]
                g = self.on_ground[sw]
                nf2 = np.where(q_link >= 0, q_link, np.where(g, self.idle, self.fall))
                rule2 = np.where((q_link < 0) & ~g, self._fall_blend, tb.blend_end[q_i])
                self._start_changes(sw, nf2, rule2, np.full(sw.size, self.default_mode, np.int8), t1, True)
            return
        self._rm_same[r[~early]] = True
        ch = np.nonzero(new >= 0)[0]
        if ch.size:
            self._start_changes(r[ch], new[ch], blend[ch], mode[ch], t1, True)

    def _start_changes(self, rows: np.ndarray, new: np.ndarray, blend: np.ndarray, mode: np.ndarray,
                       t: float, interrupted: Union[bool, np.ndarray]) -> None:
        """Start the poses a tick chose; a replay cuts (ChangeAction, P 771-772)."""
        if not rows.size:
            return
        ran = rows[~self.fresh[rows]]            # windows of the pose left, at its shown time first
        if ran.size:
            m = np.zeros(self.count, bool)
            m[ran] = True
            self._windows(m, t - self._last_dt, self._c0, shown=True)
        keep = self.replay == "asked"
        explicit = ~np.isnan(self.q_blend[rows]) if keep else np.zeros(rows.size, bool)
        b = np.where((new == self.pose[rows]) & ~explicit, 0.0, blend)
        self._start(rows, new, b, mode, t, interrupted)

    def _loop_track(self, p: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Track values at each pose's LoopEnd and LoopStart keys (C,4) each."""
        return self._loop_vals[p, 1], self._loop_vals[p, 0]

    def _in_blend(self, p: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """Whether the current frame is inside one of the pose's Blend segments, inclusive
        (TestInputLink, P 1424-1426)."""
        ck = self.table.clock
        f = frame[:, None]
        return (ck.blend_valid[p] & (ck.blend_frames[p, :, 0] <= f) & (f <= ck.blend_frames[p, :, 1])).any(axis=1)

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
