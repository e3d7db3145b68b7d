"""A clip bank: many clips' keys in one pair of arrays, located in one vectorised call.

Crowds play different clips at different times.  The runtime's ``sample`` job reads keys
by index from one (K,N,4)/(K,N,3) bank; :meth:`ClipBank.locate` turns (clip, time) pairs
for every character into those indices with each clip's own timing and loop, without a
Python loop over characters or clips.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence, Tuple

import numpy as np

from .clip import Clip


@dataclass(eq=False)
class ClipBank:
    clips: Tuple[Clip, ...]
    rotations: np.ndarray     # (K,N,4) float32, all keys of all clips
    translations: np.ndarray  # (K,N,3) float32
    offsets: np.ndarray       # (M,) first key of each clip in the bank
    _times: np.ndarray        # (K,) key start times on one bank-wide axis
    _base: np.ndarray         # (M,) where each clip starts on that axis
    _last_t: np.ndarray       # (M,) start time of each clip's last key
    _loop: np.ndarray         # (M,2) loop first/last key (bank indices), -1 if none
    _loop_t: np.ndarray       # (M,2) loop start / end time (clip time)
    _dur: np.ndarray          # (K,) how long each key lasts
    _last_key: np.ndarray     # (M,) bank index of each clip's last key

    @classmethod
    def build(cls, clips: Sequence[Clip]) -> "ClipBank":
        clips = tuple(clips)
        if not clips:
            raise ValueError("a clip bank needs at least one clip")
        n = {c.rotations.shape[1] for c in clips}
        if len(n) != 1:
            raise ValueError(f"clips of different skeletons in one bank (node counts {sorted(n)})")
        counts = np.array([c.num_keys for c in clips])
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        spans = np.array([c.timeline.duration for c in clips]) + 1.0   # a gap keeps clips apart
        base = np.concatenate([[0.0], np.cumsum(spans)[:-1]])
        times = np.concatenate([c.timeline.key_times + b for c, b in zip(clips, base)])
        loop = np.full((len(clips), 2), -1, np.int64)
        loop_t = np.zeros((len(clips), 2))
        for i, c in enumerate(clips):
            if c.timeline.loop is not None:
                a, b = c.timeline.loop
                loop[i] = (offsets[i] + a, offsets[i] + b)
                loop_t[i] = (c.timeline.key_times[a], c.timeline.key_times[b] + c.timeline.durations[b])
        last_t = np.array([c.timeline.key_times[-1] for c in clips])
        dur = np.concatenate([c.timeline.durations for c in clips])
        return cls(clips, np.concatenate([c.rotations for c in clips]),
                   np.concatenate([c.translations for c in clips]), offsets, times, base, last_t, loop, loop_t,
                   dur, offsets + counts - 1)

    @property
    def num_clips(self) -> int:
        return len(self.clips)

    def locate(self, clip: np.ndarray, t: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(key_a, key_b, alpha) bank indices for characters playing ``clip[i]`` at ``t[i]`` s."""
        clip = np.asarray(clip, dtype=np.int64)
        t = np.maximum(np.asarray(t, dtype=np.float64), 0.0)
        if clip.shape != t.shape:
            raise ValueError(f"clip {clip.shape} and t {t.shape} must have one shape")
        if clip.size and (clip.min() < 0 or clip.max() >= self.num_clips):
            raise ValueError(f"clip indices must be in [0, {self.num_clips})")
        has_loop = self._loop[clip, 0] >= 0
        t0, t1 = self._loop_t[clip, 0], self._loop_t[clip, 1]
        period = np.where(has_loop, t1 - t0, 1.0)
        wrapped = np.where(has_loop & (t >= t1), t0 + np.mod(t - t0, period), t)
        tt = np.where(has_loop, wrapped, np.minimum(t, self._last_t[clip]))
        first = self.offsets[clip]
        last = self._last_key[clip]
        k = np.clip(np.searchsorted(self._times, tt + self._base[clip], side="right") - 1, first, last)
        alpha = (tt + self._base[clip] - self._times[k]) / self._dur[k]
        nxt = np.where(has_loop & (k == self._loop[clip, 1]), self._loop[clip, 0], k + 1)
        end = nxt > last
        nxt = np.where(end, k, nxt)
        alpha = np.where(end, 0.0, np.clip(alpha, 0.0, 1.0))
        return k, nxt, alpha.astype(np.float32)
