"""A clip bank: many clips' keys in one pair of arrays, located in one vectorised call.

Crowds play different clips at different times.  The runtime's ``sample`` job reads keys
by index from one (K,N,4)/(K,N,3) bank; :meth:`ClipBank.locate` turns (clip, time) pairs
for every character into those indices with each clip's own clock and loop
(:meth:`TimingTable.locate`, the project's one key locator), without a Python loop over
characters or clips.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from .clip import Clip
from .clock import ArrayLike, ClockError, TimingTable


@dataclass(eq=False)
class ClipBank:
    clips: Tuple[Clip, ...]
    rotations: np.ndarray     # (K,N,4) float32, all keys of all clips
    translations: np.ndarray  # (K,N,3) float32
    table: TimingTable        # the clips' clocks; key k of the bank is key k of the table

    @classmethod
    def build(cls, clips: Sequence[Clip]) -> "ClipBank":
        clips = tuple(clips)
        if not clips:
            raise ClockError("a clip bank needs at least one clip")
        n = {c.rotations.shape[1] for c in clips}
        if len(n) != 1:
            raise ClockError(f"clips of different skeletons in one bank (node counts {sorted(n)})")
        return cls(clips, np.concatenate([c.rotations for c in clips]),
                   np.concatenate([c.translations for c in clips]), TimingTable.build([c.timing for c in clips]))

    @property
    def num_clips(self) -> int:
        return len(self.clips)

    @property
    def offsets(self) -> np.ndarray:
        """(M,) first key of each clip in the bank."""
        return self.table.offsets

    def locate(self, clip: ArrayLike, t: ArrayLike, looping: Optional[ArrayLike] = None
               ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(key_a, key_b, alpha) bank indices for characters playing ``clip[i]`` at ``t[i]`` s
        (looping clips wrap in their loop unless ``looping`` is False for that character)."""
        c, tt = np.asarray(clip), np.asarray(t)
        if c.shape != tt.shape:
            raise ClockError(f"clip {c.shape} and t {tt.shape} must have one shape")
        return self.table.locate(c, tt, looping)
