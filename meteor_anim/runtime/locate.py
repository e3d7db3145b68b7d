"""``locate``: play times to ``(key_a, key_b, alpha)`` for :func:`sample`.

The array cores here (:func:`wrap_loop`, :func:`search_keys`, :func:`locate_keys`) are the
project's one key locator: the ``locate`` job (one clip), the game's clock for one pose
(``model.timing.PoseTiming``) and for many (``model.clock.TimingTable``, ``ClipBank``) all
call them, so they follow one loop rule (docs/timing.md): past the loop's end the time wraps
back into the loop, a loop of zero length holds its frame, and no key interpolates from the
loop's end back to its start.
"""
from __future__ import annotations

from typing import Any, Optional, Tuple, Union

import numpy as np

from ._checks import F32, JobError, _shape_error

__all__ = ["locate", "wrap_loop", "search_keys", "locate_keys"]


def wrap_loop(t: np.ndarray, t_loop_start: Any, t_loop_end: Any) -> np.ndarray:
    """Times past ``t_loop_end`` wrapped into ``t_loop_start..t_loop_end`` (element-wise):
    ``t0 + (t - t0) mod (t1 - t0)``, or ``t0`` itself for a loop of zero length (a hold)."""
    t0, t1 = np.asarray(t_loop_start, np.float64), np.asarray(t_loop_end, np.float64)
    period = t1 - t0
    wrapped = np.where(period > 0, t0 + np.mod(t - t0, np.where(period > 0, period, 1.0)), t0)
    return np.where(t > t1, wrapped, t)


def search_keys(axis: np.ndarray, g: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(left, right) insertion points of ``g`` in ``axis`` from one binary search: how many
    keys lie before / at-or-before each time (``right == left + 1`` on a key exactly)."""
    left = np.searchsorted(axis, g, side="left")
    at = np.minimum(left, len(axis) - 1)
    return left, left + ((left < len(axis)) & (axis[at] == g))


def locate_keys(key_times: np.ndarray, axis: np.ndarray, first: Any, last: Any, tt: np.ndarray,
                base: Any = 0.0, right: Optional[np.ndarray] = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(key_a, key_b, alpha) at times ``tt`` (already wrapped): the sample is
    interp(key_a, key_b, alpha).  ``axis`` is ``key_times`` shifted by each clip's ``base``
    onto one increasing axis (the clip's own key times for a single clip); ``first``/``last``
    are each time's clip's first and last key; ``right`` a ready :func:`search_keys` result.
    Before the first key the first holds, after the last the last (alpha 0)."""
    if right is None:
        right = np.searchsorted(axis, tt + base, side="right")
    k = np.clip(right - 1, first, last)
    kb = np.minimum(k + 1, last)
    span = key_times[kb] - key_times[k]
    alpha = np.where(kb > k, (tt - key_times[k]) / np.where(kb > k, span, 1.0), 0.0)
    return (np.asarray(k, np.int64), np.asarray(kb, np.int64),
            np.clip(alpha, 0.0, 1.0).astype(F32))


def locate(key_times: np.ndarray, t: Union[float, np.ndarray], *,
           loop: Optional[Tuple[float, float]] = None, offset: int = 0
           ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Turn play times into ``(key_a, key_b, alpha)`` for :func:`sample`.

    Args:
        key_times: (M,) strictly increasing key times (seconds) of one clip.
        t: (C,) play times (or a float).
        loop: ``(t_loop_start, t_loop_end)``: once ``t`` passes ``t_loop_end`` it wraps
            to ``t_loop_start + (t - t_loop_start) mod (t_loop_end - t_loop_start)``, so a
            clip plays its intro once and then repeats the loop section (equal values hold
            that time: the game's ``LoopStart == LoopEnd``).
        offset: added to both key indices (the clip's first key in a bank).

    Returns:
        key_a, key_b (C,) int64 and alpha (C,) float32.  Before the first key the first
        key holds, after the last key the last key holds (``key_a == key_b``, alpha 0).
    """
    kt = np.asarray(key_times, dtype=np.float64)
    if kt.ndim != 1 or len(kt) == 0:
        raise _shape_error("key_times", "(M,) with M >= 1", kt.shape)
    if not np.all(np.isfinite(kt)) or np.any(np.diff(kt) <= 0):
        raise JobError("key_times must be finite and strictly increasing")
    tt = np.asarray(t, dtype=np.float64)
    scalar = tt.ndim == 0
    tt = np.atleast_1d(tt)
    if tt.ndim != 1:
        raise _shape_error("t", "(C,)", tt.shape)
    if not np.all(np.isfinite(tt)):
        raise JobError("t must be finite")
    if loop is not None:
        ls, le = (float(x) for x in loop)
        if not (np.isfinite(ls) and np.isfinite(le) and le >= ls):
            raise JobError(f"loop must be (start, end) with start <= end, got {loop!r}")
        tt = wrap_loop(tt, ls, le)
    a, b, alpha = locate_keys(kt, kt, 0, len(kt) - 1, tt)
    a = a + offset
    b = b + offset
    if scalar:
        return a[0], b[0], alpha[0]
    return a, b, alpha
