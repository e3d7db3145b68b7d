"""Transition blends as batched array jobs over flat float32 local poses.

Three ways to go from the pose a character shows to a new pose, each for many characters
at once (rows of ``(C,N,4)`` rotations / ``(C,N,3)`` translations, ``out=`` buffers):

- **freeze** (the game's, PoseStatus.UpdateAnimation2): the shown pose is snapshotted;
  the new pose is held at its entry frame while every node slerps (translations lerp)
  from the snapshot to it.  :func:`pair_blend` does the slerp.
- **crossfade**: the old and the new pose both keep playing while the weight of the new
  one ramps from 0 to 1; the same :func:`pair_blend` mixes them.
- **inertialize** (D. Bollo, "Inertialization: High-Performance Animation Transitions in
  Gears of War", GDC 2018; D. Holden's dead blending is the same idea with an
  extrapolated source): the new pose plays at once and the *offset* from it to the old
  pose, with the old pose's velocity, decays to zero along a quintic that reaches zero
  with zero velocity and acceleration at the blend time: no pop at the switch, nothing
  left over after it.  :class:`Inertialization`.

:func:`pair_blend` is the runtime's ``sample`` job on a "pair bank": rows ``[0, C)`` hold the
poses blended *from*, rows ``[C, 2C)`` the poses blended *to*, so a blend of rows ``r`` is one
shortest-arc slerp job call with ``key_a = r``, ``key_b = C + r``, and no copies.
"""
from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np

from ..runtime import jobs, quat

#: the compiled kernels, imported with the runtime's (numba is loaded lazily, see runtime/_backend.py)
_K: Any = None  # the module, once imported (ModuleType attributes are untyped anyway)

__all__ = ["pair_blend", "ramp", "Inertialization", "bollo_coefficients", "bollo_eval"]

F32 = np.float32


def ramp(elapsed: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Blend weight of the new pose: ``elapsed / length`` clamped into [0, 1] (the game's ratio)."""
    e = np.asarray(elapsed, dtype=np.float64)
    n = np.asarray(length, dtype=np.float64)
    w = np.where(n > 0, e / np.where(n > 0, n, 1.0), 1.0)
    return np.clip(w, 0.0, 1.0)


def pair_blend(pair_rot: np.ndarray, pair_trans: np.ndarray, rows: np.ndarray, weight: np.ndarray, *,
               out_rot: Optional[np.ndarray] = None, out_trans: Optional[np.ndarray] = None
               ) -> Tuple[np.ndarray, np.ndarray]:
    """Slerp (rotations, shortest arc) / lerp (translations) from row ``r`` to row ``C + r``.

    Args:
        pair_rot, pair_trans: (2C,N,4)/(2C,N,3) float32 pair bank (from-poses, then to-poses).
        rows: (M,) int rows in ``[0, C)`` to blend.
        weight: (M,) weight of the to-pose, in [0, 1].
        out_rot, out_trans: optional (M,N,4)/(M,N,3) float32 outputs.
    """
    if pair_rot.ndim != 3 or pair_rot.shape[0] % 2:
        raise jobs.JobError(f"pair_rot must have shape (2C,N,4), got {pair_rot.shape}")
    c = pair_rot.shape[0] // 2
    r = np.asarray(rows, dtype=np.int64)
    if r.size and (r.min() < 0 or r.max() >= c):
        raise jobs.JobError(f"rows must be in [0, {c}), got {int(r.min())}..{int(r.max())}")
    w = np.asarray(weight, dtype=F32)
    return jobs.sample(pair_rot, pair_trans, r, r + c, w, out_rot=out_rot, out_trans=out_trans)


# ---------------------------------------------------------------------------------------
# inertialization
# ---------------------------------------------------------------------------------------
def bollo_coefficients(x0: np.ndarray, v0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """(..., 7) coefficients ``(A, B, C, a0/2, v0, x0, t1)`` of Bollo's decay polynomial.

    ``x(t) = A t^5 + B t^4 + C t^3 + a0/2 t^2 + v0 t + x0`` for ``t < t1``, then 0, with
    ``x0 >= 0`` the offset's size and ``v0`` its rate of change.  A ``v0`` pointing away from
    zero is dropped (it would overshoot); one pointing towards zero may shorten ``t1`` so the
    curve does not cross zero; the initial acceleration is clamped at 0 (Bollo's rules)."""
    x0 = np.maximum(np.asarray(x0, dtype=np.float64), 0.0)
    v0 = np.minimum(np.asarray(v0, dtype=np.float64), 0.0)
    v0 = np.where(x0 > 1e-12, v0, 0.0)               # no offset, nothing to decay
    t1 = np.broadcast_to(np.asarray(t1, dtype=np.float64), x0.shape).copy()
    shorter = v0 < -1e-12
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        t_cross = np.where(shorter, -5.0 * x0 / np.where(shorter, v0, -1.0), np.inf)
    t1 = np.minimum(t1, t_cross)
    # an offset that would be gone within a microsecond is dropped at once (x = 0 from t = 0)
    gone = ~(t1 >= 1e-6)
    t1 = np.where(gone, 1.0, t1)
    a0 = np.maximum((-8.0 * v0 * t1 - 20.0 * x0) / (t1 * t1), 0.0)
    t2, t3 = t1 * t1, t1 * t1 * t1
    a = -(a0 * t2 + 6.0 * v0 * t1 + 12.0 * x0) / (2.0 * t3 * t2)
    b = (3.0 * a0 * t2 + 16.0 * v0 * t1 + 30.0 * x0) / (2.0 * t2 * t2)
    c = -(3.0 * a0 * t2 + 12.0 * v0 * t1 + 20.0 * x0) / (2.0 * t3)
    out = np.stack([a, b, c, 0.5 * a0, v0, x0, t1], axis=-1)
    return np.where(gone[..., None], 0.0, out)


def bollo_eval(coef: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The decayed offset ``x(t)`` for coefficients from :func:`bollo_coefficients`."""
    tt = np.minimum(np.asarray(t, dtype=np.float64), coef[..., 6])
    x = ((((coef[..., 0] * tt + coef[..., 1]) * tt + coef[..., 2]) * tt + coef[..., 3]) * tt
         + coef[..., 4]) * tt + coef[..., 5]
    return np.where(np.asarray(t) < coef[..., 6], x, 0.0)


def _fast() -> bool:
    """Use the compiled kernels: they follow the runtime's backend choice, and are imported
    once the runtime has loaded numba (until then the numpy code below runs)."""
    global _K
    if jobs.get_backend() != "numba" or not jobs.kernels_loaded():
        return False
    if _K is None:
        try:
            from . import _kernels
        except ImportError:  # numba missing or disabled: the numpy code below
            return False
        _K = _kernels
    return True


class Inertialization:
    """Per-node offsets of C characters decaying from the old pose onto the new one.

    :meth:`start` records, for the rows that switch, the offset of the pose shown now
    (``cur``) from the new pose and how fast it was changing (from the pose shown one tick
    earlier, ``prev``); :meth:`apply` adds the decayed offset to the new pose as it plays.
    Rotation offsets decay about a fixed axis, translation offsets along a fixed direction.
    """

    def __init__(self, num_characters: int, num_nodes: int) -> None:
        c, n = int(num_characters), int(num_nodes)
        self.axis = np.zeros((c, n, 3))        # rotation offset axis per node
        self.rcoef = np.zeros((c, n, 7))       # rotation angle polynomial
        self.dirn = np.zeros((c, n, 3))        # translation offset direction
        self.tcoef = np.zeros((c, n, 7))       # translation length polynomial

    def start(self, rows: np.ndarray, prev_rot: np.ndarray, prev_trans: np.ndarray, cur_rot: np.ndarray,
              cur_trans: np.ndarray, new_rot: np.ndarray, new_trans: np.ndarray, dt: float,
              length: np.ndarray) -> None:
        """Begin offsets for ``rows`` (M,); the pose arrays are (M,N,·) for those rows."""
        r = np.asarray(rows, dtype=np.int64)
        if not r.size:
            return
        dt = max(float(dt), 1e-9)
        if _fast():
            c = np.ascontiguousarray
            _K.inert_start(r, c(prev_rot), c(prev_trans), c(cur_rot), c(cur_trans), c(new_rot), c(new_trans), dt,
                           c(np.asarray(length, dtype=np.float64)), self.axis, self.rcoef, self.dirn, self.tcoef)
            return
        t1 = np.asarray(length, dtype=np.float64)[:, None]
        nq = new_rot.astype(np.float64)
        inv_new = quat.conj(nq)
        off = quat.canonical(quat.mul(cur_rot.astype(np.float64), inv_new))     # cur = off * new
        axis, x0 = quat.to_axis_angle(off)
        prev_off = quat.mul(prev_rot.astype(np.float64), inv_new)
        # the previous offset's angle about the same axis (twist), signed
        x_prev = 2.0 * np.arctan2(np.einsum("...i,...i->...", prev_off[..., 1:], axis), prev_off[..., 0])
        x_prev = np.where(x_prev > np.pi, x_prev - 2 * np.pi, np.where(x_prev < -np.pi, x_prev + 2 * np.pi, x_prev))
        self.axis[r] = axis
        self.rcoef[r] = bollo_coefficients(x0, (x0 - x_prev) / dt, t1)
        d = cur_trans.astype(np.float64) - new_trans.astype(np.float64)
        x0t = np.linalg.norm(d, axis=-1)
        dirn = np.where(x0t[..., None] > 1e-12, d / np.where(x0t > 1e-12, x0t, 1.0)[..., None], 0.0)
        xpt = np.einsum("...i,...i->...", prev_trans.astype(np.float64) - new_trans.astype(np.float64), dirn)
        self.dirn[r] = dirn
        self.tcoef[r] = bollo_coefficients(x0t, (x0t - xpt) / dt, t1)

    def apply(self, rows: np.ndarray, elapsed: np.ndarray, new_rot: np.ndarray, new_trans: np.ndarray,
              out_rot: np.ndarray, out_trans: np.ndarray) -> None:
        """``out = offset(elapsed) * new`` for ``rows``; poses (M,N,·), elapsed (M,) seconds."""
        r = np.asarray(rows, dtype=np.int64)
        if not r.size:
            return
        if _fast() and out_rot.flags.c_contiguous and out_trans.flags.c_contiguous:
            c = np.ascontiguousarray
            _K.inert_apply(r, c(np.asarray(elapsed, dtype=np.float64)), c(new_rot), c(new_trans), self.axis,
                           self.rcoef, self.dirn, self.tcoef, out_rot, out_trans)
            return
        e = np.asarray(elapsed, dtype=np.float64)[:, None]
        ang = bollo_eval(self.rcoef[r], e)
        q = quat.from_axis_angle(self.axis[r], ang)
        out_rot[...] = quat.normalize(quat.mul(q, new_rot.astype(np.float64))).astype(F32)
        dist = bollo_eval(self.tcoef[r], e)
        out_trans[...] = (new_trans.astype(np.float64) + self.dirn[r] * dist[..., None]).astype(F32)

    def duration(self, rows: np.ndarray) -> np.ndarray:
        """(M,) time after which every offset of each row is zero."""
        r = np.asarray(rows, dtype=np.int64)
        return np.maximum(self.rcoef[r, :, 6].max(axis=1), self.tcoef[r, :, 6].max(axis=1))
