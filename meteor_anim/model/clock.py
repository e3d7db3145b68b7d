"""Many poses' clocks as flat arrays: what a player calls each tick for thousands of characters.

:class:`TimingTable` packs the :class:`~meteor_anim.model.timing.PoseTiming` of every pose a
crowd may play (key times, loop, NextPose, Blend and Attack windows, entry frames) into arrays,
so one call answers for every character at once, without a Python loop over characters:

* :meth:`TimingTable.advance`: one game tick (sample time, current frame, new clock, loop snap
  and exit, end of pose), PoseStatus.UpdateAnimation2 / PlayNextKeyFrame;
* :meth:`TimingTable.locate`: the one key locator (keys and interpolation weight at a clock
  time); per-pose (PoseTiming) and bank-wide sampling both go through it;
* :meth:`TimingTable.frame_at`, :meth:`input_open`, :meth:`decide`, :meth:`attack_at`,
  :meth:`start_time`: the game's current frame and the window rules.

Pose indices are positions in the table (``table.poses[i]``), not ``.pos`` ids.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from ..errors import MeteorError
from ..runtime.locate import locate_keys, search_keys
from .timing import AT_BLEND, AT_END, BLEND_EPSILON, FRAME_SLACK, NOW, PoseTiming, current_frame, wrap_time

ArrayLike = Union[float, int, bool, np.ndarray, Sequence[float]]

#: :meth:`TimingTable.decide` codes -> names (timing.NOW, timing.AT_BLEND, timing.AT_END)
DECISIONS = (NOW, AT_BLEND, AT_END)
DECIDE_NOW, DECIDE_AT_BLEND, DECIDE_AT_END = 0, 1, 2

#: slack when comparing an accumulated clock with a key time (the sum of n ticks of 1/30 s
#: and the key time of frame n differ in the last bits; the game compares float32 values)
_EPS = 1e-9
#: from this many queries on, key searches sort them first (TimingTable._search)
_SORTED_SEARCH = 256


class ClockError(MeteorError, ValueError):
    """A bad argument to the clock (pose index out of range, NaN time, shapes that differ)."""


class Tick(NamedTuple):
    """What one :meth:`TimingTable.advance` call tells the player, per character."""

    sample_time: np.ndarray   # clock time whose pose is shown this tick (before dt is added)
    frame: np.ndarray         # the game's current frame at sample_time (windows, queued moves)
    time: np.ndarray          # the clock after this tick (loop snap applied)
    looping: np.ndarray       # still looping after this tick
    finished: np.ndarray      # the pose reached its End: change pose now (OnActionFinished)
    loop_end: np.ndarray      # reached LoopEnd this tick (snapped back, or left the loop)
    key_a: np.ndarray         # keys and weight of the pose at sample_time (TimingTable.locate)
    key_b: np.ndarray
    alpha: np.ndarray


@dataclass(frozen=True, eq=False)
class TimingTable:
    """Timings of M poses as arrays; build with :meth:`build`."""

    poses: Tuple[PoseTiming, ...]
    offsets: np.ndarray        # (M,) int64 first key of each pose in key_times
    counts: np.ndarray         # (M,) int64 keys per pose
    key_times: np.ndarray      # (K,) float64 clock time of every key, pose by pose
    axis: np.ndarray           # (K,) float64 key_times shifted onto one increasing axis
    base: np.ndarray           # (M,) float64 shift of each pose on that axis
    start: np.ndarray          # (M,) int64 Start frame
    end: np.ndarray            # (M,) int64 End frame
    duration: np.ndarray       # (M,) float64 key time of End
    has_loop: np.ndarray       # (M,) bool
    loop_frames: np.ndarray    # (M,2) int64 LoopStart/LoopEnd (0 when no loop)
    loop_times: np.ndarray     # (M,2) float64 t(LoopStart)/t(LoopEnd) (0 when no loop)
    has_next: np.ndarray       # (M,) bool: a NextPose block
    next_frames: np.ndarray    # (M,2) int64 NextPose start/end
    next_time: np.ndarray      # (M,) float64 NextPose Time (0 without)
    is_attack: np.ndarray      # (M,) bool
    entry_frames: np.ndarray   # (M,2) int64 entry frame [after a non-attack, after an attack]
    blend_frames: np.ndarray   # (M,B,2) int64 Blend segments, file order, padded
    blend_valid: np.ndarray    # (M,B) bool
    attack_times: np.ndarray   # (M,A,2) float64 Attack windows t0/t1, file order, padded
    attack_valid: np.ndarray   # (M,A) bool
    # contiguous copies of columns above, gathered by the unchecked cores (set in __post_init__)
    _loop_t0: np.ndarray = field(init=False, repr=False)
    _loop_t1: np.ndarray = field(init=False, repr=False)
    _next_f0: np.ndarray = field(init=False, repr=False)
    _next_f1: np.ndarray = field(init=False, repr=False)
    _attack_lo: np.ndarray = field(init=False, repr=False)   # earliest t0 / latest t1 of a pose's Attack blocks
    _attack_hi: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cols = {"_loop_t0": self.loop_times[:, 0], "_loop_t1": self.loop_times[:, 1],
                "_next_f0": self.next_frames[:, 0], "_next_f1": self.next_frames[:, 1],
                "_attack_lo": np.where(self.attack_valid, self.attack_times[..., 0], np.inf).min(axis=1),
                "_attack_hi": np.where(self.attack_valid, self.attack_times[..., 1], -np.inf).max(axis=1)}
        for name, col in cols.items():
            object.__setattr__(self, name, np.ascontiguousarray(col))

    @classmethod
    def build(cls, timings: Sequence[PoseTiming]) -> "TimingTable":
        poses = tuple(timings)
        if not poses:
            raise ClockError("a timing table needs at least one pose")
        m = len(poses)
        counts = np.array([p.num_keys for p in poses], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        dur = np.array([p.duration for p in poses], dtype=np.float64)
        base = np.concatenate([[0.0], np.cumsum(dur + 1.0)[:-1]])     # a 1 s gap keeps poses apart
        kt = np.concatenate([p.key_times for p in poses]).astype(np.float64)
        axis = kt + np.repeat(base, counts)
        if not np.all(np.diff(axis) > 0):    # search_keys' right side relies on it
            raise ClockError("the poses' key times must be finite and strictly increasing")
        has_loop = np.array([p.loop is not None for p in poses], dtype=bool)
        loop_frames = np.array([p.loop or (0, 0) for p in poses], dtype=np.int64).reshape(m, 2)
        loop_times = np.array([p.loop_seconds or (0.0, 0.0) for p in poses], dtype=np.float64).reshape(m, 2)
        has_next = np.array([p.next_pose is not None for p in poses], dtype=bool)
        next_frames = np.array([(p.next_pose.start, p.next_pose.end) if p.next_pose else (0, 0) for p in poses],
                               dtype=np.int64).reshape(m, 2)
        next_time = np.array([p.next_pose.time if p.next_pose else 0.0 for p in poses], dtype=np.float64)
        nb = max(1, max(len(p.blends) for p in poses))
        blend_frames = np.zeros((m, nb, 2), dtype=np.int64)
        blend_valid = np.zeros((m, nb), dtype=bool)
        na = max(1, max(len(p.attacks) for p in poses))
        attack_times = np.zeros((m, na, 2), dtype=np.float64)
        attack_valid = np.zeros((m, na), dtype=bool)
        for i, p in enumerate(poses):
            if p.blends:
                blend_frames[i, :len(p.blends)] = p.blends
                blend_valid[i, :len(p.blends)] = True
            if p.attacks:
                attack_times[i, :len(p.attacks)] = [(a.t0, a.t1) for a in p.attacks]
                attack_valid[i, :len(p.attacks)] = True
        return cls(poses, offsets, counts, kt, axis, base,
                   np.array([p.start for p in poses], dtype=np.int64),
                   np.array([p.end for p in poses], dtype=np.int64), dur, has_loop, loop_frames, loop_times,
                   has_next, next_frames, next_time, np.array([p.is_attack for p in poses], dtype=bool),
                   np.array([(p.entry_frame, p.entry_frame_after_attack) for p in poses], dtype=np.int64),
                   blend_frames, blend_valid, attack_times, attack_valid)

    @property
    def num_poses(self) -> int:
        return len(self.poses)

    # argument checks -----------------------------------------------------------------
    def _pose(self, pose: ArrayLike) -> np.ndarray:
        p = np.asarray(pose)
        if p.dtype.kind not in "iu":
            raise ClockError(f"pose indices must be integers, got {p.dtype}")
        p = p.astype(np.int64, copy=False)
        if p.size and (p.min() < 0 or p.max() >= self.num_poses):
            raise ClockError(f"pose (clip) indices must be in [0, {self.num_poses})")
        return p

    @staticmethod
    def _time(t: ArrayLike, shape: Tuple[int, ...], name: str = "t") -> np.ndarray:
        a = np.asarray(t, dtype=np.float64)
        if not np.all(np.isfinite(a)):
            raise ClockError(f"{name} must be finite")
        try:
            return np.broadcast_to(a, shape)
        except ValueError:
            raise ClockError(f"{name} of shape {a.shape} does not match the poses' shape {shape}") from None

    @staticmethod
    def _flag(v: Optional[ArrayLike], shape: Tuple[int, ...], default: Union[bool, np.ndarray]) -> np.ndarray:
        if v is None:
            return np.broadcast_to(np.asarray(default, dtype=bool), shape)
        try:
            return np.broadcast_to(np.asarray(v, dtype=bool), shape)
        except ValueError:
            raise ClockError(f"a flag of shape {np.shape(v)} does not match the poses' shape {shape}") from None

    def _search(self, g: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """runtime.locate.search_keys(axis, g), with many queries sorted first: a binary
        search per query costs about half on sorted queries (the bounds carry over), and
        the insertion points do not depend on the queries' order."""
        if g.ndim != 1 or g.size < _SORTED_SEARCH:
            return search_keys(self.axis, g)
        order = np.argsort(g)
        ls, rs = search_keys(self.axis, g[order])
        left, right = np.empty_like(ls), np.empty_like(rs)
        left[order], right[order] = ls, rs
        return left, right

    # the clock -----------------------------------------------------------------------
    # Each public method is the argument checks + its ``_..._unchecked`` core, which holds
    # the one implementation.  The cores take what the checks produce (``p`` int64 table
    # indices in range, times finite float64 and flags bool, of ``p``'s shape or scalars) and
    # check nothing: only callers that own valid arrays (the action player's state) use them.
    def wrap(self, pose: ArrayLike, t: ArrayLike, looping: Optional[ArrayLike] = None) -> np.ndarray:
        """Clock time to sample for play time ``t`` (PoseStatus.WrapperTime): a looping pose
        past t(LoopEnd) wraps into t(LoopStart)..t(LoopEnd) (a hold when they are equal);
        otherwise the time is clamped to 0..duration.  ``looping`` defaults to the pose's loop."""
        p = self._pose(pose)
        tt = self._time(t, p.shape)
        return self._wrap_unchecked(p, tt, None if looping is None else self._flag(looping, p.shape, False))

    def _wrap_unchecked(self, p: np.ndarray, t: np.ndarray, looping: Optional[np.ndarray] = None) -> np.ndarray:
        hl = self.has_loop[p]
        lp = hl if looping is None else looping & hl
        return wrap_time(t, self.duration[p], lp, self._loop_t0[p], self._loop_t1[p])

    def frame_at(self, pose: ArrayLike, t: ArrayLike) -> np.ndarray:
        """The game's current frame at clock time ``t`` (already wrapped; timing.current_frame)."""
        p = self._pose(pose)
        return self._frame_at_unchecked(p, self._time(t, p.shape))

    def _frame_at_unchecked(self, p: np.ndarray, t: np.ndarray) -> np.ndarray:
        tt = np.clip(t, 0.0, self.duration[p])
        return current_frame(self.axis, self.offsets[p], self.counts[p], self.start[p], self.end[p], tt, self.base[p])

    def locate(self, pose: ArrayLike, t: ArrayLike, looping: Optional[ArrayLike] = None
               ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(key_a, key_b, alpha) for characters playing ``pose[i]`` at play time ``t[i]``:
        the sample is interp(key_a, key_b, alpha) (positions lerp, rotations slerp).  Keys
        index :attr:`key_times` (pose by pose).  ``looping`` defaults to each pose's loop
        (wrapped per :meth:`wrap`); the search is timing.locate_keys, shared with PoseTiming."""
        p = self._pose(pose)
        tt = self._time(t, p.shape)
        return self._locate_unchecked(p, tt, None if looping is None else self._flag(looping, p.shape, False))

    def _locate_unchecked(self, p: np.ndarray, t: np.ndarray, looping: Optional[np.ndarray] = None
                          ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        first = self.offsets[p]
        return locate_keys(self.key_times, self.axis, first, first + self.counts[p] - 1,
                           self._wrap_unchecked(p, t, looping), self.base[p])

    def _locate_frame_unchecked(self, p: np.ndarray, t: np.ndarray, looping: Optional[np.ndarray] = None
                                ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`locate` and :meth:`frame_at` of the same poses and times, each pose's
        columns gathered once (the same arithmetic as the two calls)."""
        first, count, dur, base = self.offsets[p], self.counts[p], self.duration[p], self.base[p]
        hl = self.has_loop[p]
        lp = hl if looping is None else looping & hl
        sample = wrap_time(t, dur, lp, self._loop_t0[p], self._loop_t1[p])
        clamped = np.clip(t, 0.0, dur)
        q = sample + base
        right = self._search(q)[1]                      # the keys at the sample
        if np.array_equal(sample, clamped):             # the frame's search from the same one: keys are
            below = self.axis[np.maximum(right - 1, 0)]  # far apart, so at most the key just below is
            left = right - ((right > 0) & (below >= q - FRAME_SLACK))   # within the slack
        else:                                           # (a looping clock past LoopEnd, a time out of range)
            left = self._search(clamped - FRAME_SLACK + base)[0]
        ka, kb, al = locate_keys(self.key_times, self.axis, first, first + count - 1, sample, right=right)
        frame = current_frame(self.axis, first, count, self.start[p], self.end[p], clamped, left=left)
        return ka, kb, al, frame

    def advance(self, pose: ArrayLike, t: ArrayLike, dt: ArrayLike, looping: ArrayLike,
                leave: Optional[ArrayLike] = None, exit_now: Optional[ArrayLike] = None) -> Tick:
        """One game tick of the clock for characters not blending (PoseStatus.UpdateAnimation2,
        PlayNextKeyFrame): the pose at ``t`` is shown (``sample_time``, ``frame`` and its keys
        ``key_a``/``key_b``/``alpha``), then ``t += dt``.  A looping character
        reaching t(LoopEnd) snaps back to t(LoopStart) (the overshoot is dropped) unless
        ``leave`` (the exit rule's answer, see timing.leaves_loop), which sets it to t(LoopEnd)
        and lets it play on to End.  ``exit_now`` (a stun ran out) leaves the loop at once
        from t(LoopEnd).  A non-looping character whose clock reaches t(End) is finished.
        Start a pose with ``looping = table.has_loop[pose]``; during a blend do not advance."""
        p = self._pose(pose)
        t = self._time(t, p.shape)
        d = self._time(dt, p.shape, "dt")
        if np.any(d < 0):
            raise ClockError("dt must be >= 0")
        lv = None if leave is None else self._flag(leave, p.shape, False)
        ex = None if exit_now is None else self._flag(exit_now, p.shape, False)
        return self._advance_unchecked(p, t, d, self._flag(looping, p.shape, False), lv, ex)

    def _advance_unchecked(self, p: np.ndarray, t: np.ndarray, d: ArrayLike, looping: np.ndarray,
                           leave: Optional[np.ndarray] = None, exit_now: Optional[np.ndarray] = None) -> Tick:
        lp = looping & self.has_loop[p]
        sample = wrap_time(t, self.duration[p], lp, self._loop_t0[p], self._loop_t1[p])
        right = self._search(sample + self.base[p])[1]
        left = self._search(sample - FRAME_SLACK + self.base[p])[0]
        first = self.offsets[p]
        frame = current_frame(self.axis, first, self.counts[p], self.start[p], self.end[p], sample, left=left)
        ka, kb, alpha = locate_keys(self.key_times, self.axis, first, first + self.counts[p] - 1, sample,
                                    right=right)
        t2, still, finished, reach = self._step_unchecked(p, t, d, looping, leave, exit_now)
        return Tick(sample, frame, t2, still, finished, reach, ka, kb, alpha)

    def _step_unchecked(self, p: np.ndarray, t: np.ndarray, d: ArrayLike, looping: np.ndarray,
                        leave: Optional[np.ndarray] = None, exit_now: Optional[np.ndarray] = None
                        ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The clock step of :meth:`advance` alone, without the shown pose's keys:
        (time, looping, finished, loop_end) after the tick."""
        lp = looping & self.has_loop[p]
        t_le = self._loop_t1[p]
        t2 = t + d
        if exit_now is None:
            reach = lp & (t2 >= t_le - _EPS)
            gone = reach & leave if leave is not None else np.zeros_like(reach)
        else:
            ex = exit_now & lp
            reach = lp & ~ex & (t2 >= t_le - _EPS)
            gone = ex | (reach & leave) if leave is not None else ex
        t2 = np.where(gone, t_le, np.where(reach, self._loop_t0[p], t2))
        finished = ~lp & (t2 >= self.duration[p] - _EPS)
        return t2, lp & ~gone, finished, reach

    # windows and pose changes ----------------------------------------------------------
    def input_open(self, pose: ArrayLike, frame: ArrayLike) -> np.ndarray:
        """NextPose accepts an input: ``start < frame < end`` (False without NextPose)."""
        p = self._pose(pose)
        return self._input_open_unchecked(p, np.broadcast_to(np.asarray(frame, dtype=np.int64), p.shape))

    def _input_open_unchecked(self, p: np.ndarray, f: np.ndarray) -> np.ndarray:
        return self.has_next[p] & (self._next_f0[p] < f) & (f < self._next_f1[p])

    def decide(self, pose: ArrayLike, frame: ArrayLike) -> np.ndarray:
        """:data:`DECISIONS` code for a queued move at ``frame`` (see PoseTiming.decide)."""
        p = self._pose(pose)
        return self._decide_unchecked(p, np.broadcast_to(np.asarray(frame, dtype=np.int64), p.shape))

    def _decide_unchecked(self, p: np.ndarray, frame: np.ndarray) -> np.ndarray:
        f = frame[..., None]
        a, b, ok = self.blend_frames[p, :, 0], self.blend_frames[p, :, 1], self.blend_valid[p]
        inside = ok & (a <= f) & (f <= b)
        hit = inside | (ok & (f < a))
        first = np.argmax(hit, axis=-1)
        any_hit = hit.any(axis=-1)
        in_first = np.take_along_axis(inside, first[..., None], axis=-1)[..., 0]
        tail = np.where(self.is_attack[p] | self.has_next[p], DECIDE_AT_END, DECIDE_NOW)
        return np.where(any_hit, np.where(in_first, DECIDE_NOW, DECIDE_AT_BLEND), tail).astype(np.int8)

    def attack_at(self, pose: ArrayLike, t: ArrayLike) -> np.ndarray:
        """Index of the active Attack block at clock time ``t`` (first in file order), or -1."""
        p = self._pose(pose)
        return self._attack_at_unchecked(p, self._time(t, p.shape))

    def _attack_at_unchecked(self, p: np.ndarray, t: np.ndarray) -> np.ndarray:
        out = np.full(p.shape, -1, np.int64)
        has = (self._attack_lo[p] <= t) & (t <= self._attack_hi[p])   # outside every block: -1
        if has.any():
            q = p[has]
            tt = (t[has] if np.shape(t) == p.shape else np.broadcast_to(t, p.shape)[has])[..., None]
            span = np.take(self.attack_times, q, axis=0)
            on = np.take(self.attack_valid, q, axis=0) & (span[..., 0] <= tt) & (tt <= span[..., 1])
            out[has] = np.where(on.any(axis=-1), np.argmax(on, axis=-1), -1)
        return out

    def entry(self, pose: ArrayLike, after_attack: ArrayLike) -> np.ndarray:
        """Entry frame of each pose given whether the previous pose was an attack."""
        p = self._pose(pose)
        return self._entry_unchecked(p, self._flag(after_attack, p.shape, False))

    def _entry_unchecked(self, p: np.ndarray, after_attack: np.ndarray) -> np.ndarray:
        return self.entry_frames[p, after_attack.astype(np.int64)]

    def start_time(self, pose: ArrayLike, after_attack: ArrayLike, blend: ArrayLike) -> np.ndarray:
        """Clock value each new pose starts from: the entry frame's key time for a real blend
        (> 0.01 s, the clock frozen there while it lasts), else 0 (ChangeActionCore)."""
        p = self._pose(pose)
        return self._start_time_unchecked(p, self._flag(after_attack, p.shape, False),
                                          self._time(blend, p.shape, "blend"))

    def _start_time_unchecked(self, p: np.ndarray, after_attack: np.ndarray, blend: np.ndarray) -> np.ndarray:
        k = self.offsets[p] + self._entry_unchecked(p, after_attack) - self.start[p]
        return np.where(blend > BLEND_EPSILON, self.key_times[k], 0.0)
