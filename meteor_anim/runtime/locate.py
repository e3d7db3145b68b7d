"""``locate``: play times of one clip's keys to ``(key_a, key_b, alpha)`` for :func:`sample`."""
from __future__ import annotations

from typing import Optional, Tuple, Union

import numpy as np

from ._checks import F32, JobError, _shape_error

__all__ = ["locate"]


def locate(key_times: np.ndarray, t: Union[float, np.ndarray], *,
           loop: Optional[Tuple[float, float]] = None, offset: int = 0
           ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Turn play times into ``(key_a, key_b, alpha)`` for :func:`sample`.

    Args:
        key_times: (M,) strictly increasing key times (seconds) of one clip.
        t: (C,) play times (or a float).
        loop: ``(t_loop_start, t_loop_end)``: once ``t`` passes ``t_loop_end`` it wraps
            to ``t_loop_start + (t - t_loop_start) mod (t_loop_end - t_loop_start)``, so a
            clip plays its intro once and then repeats the loop section.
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
        if not (np.isfinite(ls) and np.isfinite(le) and le > ls):
            raise JobError(f"loop must be (start, end) with start < end, got {loop!r}")
        tt = np.where(tt > le, ls + np.mod(tt - ls, le - ls), tt)
    m = len(kt)
    a = np.clip(np.searchsorted(kt, tt, side="right") - 1, 0, m - 1)
    b = np.minimum(a + 1, m - 1)
    span = kt[b] - kt[a]
    alpha = np.where(span > 0, (tt - kt[a]) / np.where(span > 0, span, 1.0), 0.0)
    alpha = np.clip(alpha, 0.0, 1.0).astype(F32)
    a = a.astype(np.int64) + offset
    b = b.astype(np.int64) + offset
    if scalar:
        return a[0], b[0], alpha[0]
    return a, b, alpha
