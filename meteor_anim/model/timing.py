"""The game's clock for one pose: how long each frame lasts.

A frame inside a ``Blend`` or ``Action`` segment lasts ``1 / (fps * speed)``; a speed of
0 or none counts as 1; frames outside every segment play at ``1 / fps``.  When segments
overlap, the later one in the file wins (as a later statement overrides an earlier one).
This module is the one place that rule lives.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np


def effective_speed(speed: Optional[float]) -> float:
    """Segment speed as the game uses it: missing or 0 (or negative) means 1."""
    if speed is None or not speed > 0:
        return 1.0
    return float(speed)


def frame_durations(start: int, end: int, fps: float, segments: Sequence) -> np.ndarray:
    """Seconds each frame ``start..end`` (inclusive) lasts, with segment speeds applied."""
    if end < start:
        raise ValueError(f"pose ends (frame {end}) before it starts (frame {start})")
    frames = np.arange(start, end + 1)
    speed = np.ones(frames.shape, dtype=np.float64)
    for seg in segments:
        s = effective_speed(getattr(seg, "speed", None))
        lo, hi = int(seg.start), int(seg.end)
        speed[(frames >= lo) & (frames <= hi)] = s
    return 1.0 / (float(fps) * speed)


@dataclass(frozen=True)
class Timeline:
    """Key start times and durations of one clip, with an optional loop range of keys."""

    key_times: np.ndarray        # (K,) float64: when each key starts
    durations: np.ndarray        # (K,) float64: how long each key lasts
    loop: Optional[Tuple[int, int]] = None   # (first, last) key index, inclusive

    @classmethod
    def build(cls, start: int, end: int, fps: float, segments: Sequence = (),
              loop_start: Optional[int] = None, loop_end: Optional[int] = None) -> "Timeline":
        """Timeline of frames ``start..end``; a loop range is clamped into the pose (the files
        hold ``LoopStart`` values below ``Start``), and dropped if it is empty after that."""
        d = frame_durations(start, end, fps, segments)
        t = np.concatenate([[0.0], np.cumsum(d[:-1])])
        loop = None
        if loop_start is not None and loop_end is not None:
            ls = min(max(int(loop_start), start), end) - start
            le = min(max(int(loop_end), start), end) - start
            if le >= ls:
                loop = (ls, le)
        return cls(t, d, loop)

    @property
    def num_keys(self) -> int:
        return len(self.key_times)

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the end of the last (one pass, no looping)."""
        return float(self.key_times[-1] + self.durations[-1])

    def frame_time(self, key: int) -> float:
        """Time at which key ``key`` is shown exactly."""
        return float(self.key_times[key])

    def wrap(self, t: np.ndarray) -> np.ndarray:
        """Map play time to clip time: loops wrap inside the loop range, others clamp."""
        t = np.maximum(np.asarray(t, dtype=np.float64), 0.0)
        if self.loop is None:
            return np.minimum(t, self.key_times[-1])
        ls, le = self.loop
        t0 = self.key_times[ls]
        t1 = self.key_times[le] + self.durations[le]
        period = t1 - t0
        return np.where(t >= t1, t0 + np.mod(t - t0, period), t)

    def locate(self, t) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(key_a, key_b, alpha) for play times ``t``: sample = interp(key_a, key_b, alpha).

        Inside a loop the key after the loop's last is its first, so a looping clip moves
        smoothly across the seam; past the end of a one-shot clip the last key holds."""
        tt = self.wrap(t)
        k = np.searchsorted(self.key_times, tt, side="right") - 1
        k = np.clip(k, 0, self.num_keys - 1)
        alpha = (tt - self.key_times[k]) / self.durations[k]
        nxt = k + 1
        if self.loop is not None:
            nxt = np.where(k == self.loop[1], self.loop[0], nxt)
        last = nxt >= self.num_keys
        nxt = np.where(last, k, nxt)
        alpha = np.where(last, 0.0, np.clip(alpha, 0.0, 1.0))
        return k.astype(np.int64), nxt.astype(np.int64), alpha.astype(np.float32)
