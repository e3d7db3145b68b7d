"""The ``blend`` job: a weighted blend of L local-pose layers, per character or per node."""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from . import _backend as _bk
from ._checks import JobError, _as_f32, _f32, _pose_out, _shape_error

__all__ = ["blend"]


def blend(poses_rot: np.ndarray, poses_trans: np.ndarray, weights: np.ndarray, *,
          out_rot: Optional[np.ndarray] = None, out_trans: Optional[np.ndarray] = None
          ) -> Tuple[np.ndarray, np.ndarray]:
    """Weighted blend of L local-pose layers.

    Args:
        poses_rot: (L,C,N,4) float32 layers (or (L,N,4) for one character).
        poses_trans: (L,C,N,3) float32 (or (L,N,3)).
        weights: (L,C) per character or (L,C,N) per node (or (L,) / (L,N)); >= 0.
        out_rot, out_trans: optional (C,N,4)/(C,N,3) float32 outputs.

    Each layer's quaternion is flipped into the hemisphere of layer 0 before the
    weighted sum (q and -q are one rotation; without this two near-identical poses can
    cancel), the sum is normalised; weights are normalised per character (per node)
    and where they sum to zero the result is layer 0 unchanged.
    """
    poses_rot = _f32(poses_rot, "poses_rot", "(L,C,N,4)")
    poses_trans = _f32(poses_trans, "poses_trans", "(L,C,N,3)")
    single = poses_rot.ndim == 3
    if single:
        poses_rot = poses_rot[:, None]
        poses_trans = poses_trans[:, None] if poses_trans.ndim == 3 else poses_trans
    if poses_rot.ndim != 4 or poses_rot.shape[3] != 4 or poses_rot.shape[0] < 1:
        raise _shape_error("poses_rot", "(L,C,N,4) with L >= 1", poses_rot.shape)
    l, c, n = poses_rot.shape[:3]
    if poses_trans.shape != (l, c, n, 3):
        raise _shape_error("poses_trans", str((l, c, n, 3) if not single else (l, n, 3)), poses_trans.shape)
    w = _as_f32(weights, "weights")
    if single:
        w = w[:, None] if w.ndim >= 1 else w
    if w.shape == (l, c):
        w = np.broadcast_to(w[:, :, None], (l, c, n))
    elif w.shape != (l, c, n):
        want = f"(L,) = {(l,)} or (L,N) = {(l, n)}" if single else f"(L,C) = {(l, c)} or (L,C,N) = {(l, c, n)}"
        got = w.shape[:1] + w.shape[2:] if single and w.ndim >= 2 else w.shape
        raise _shape_error("weights", want, got)
    o_r, o_t = _pose_out(out_rot, out_trans, c, n, single)
    _K = _bk.kernels(l * c * n)
    if _K is not None:
        if _K.blend_kernel(poses_rot, poses_trans, w, o_r, o_t):
            raise JobError("weights must be finite and >= 0")
    else:
        _blend_numpy(poses_rot, poses_trans, w, o_r, o_t)
    return (o_r[0], o_t[0]) if single else (o_r, o_t)


def _blend_numpy(rot: np.ndarray, trans: np.ndarray, w: np.ndarray, o_r: np.ndarray, o_t: np.ndarray) -> None:
    if not np.all((w >= 0) & np.isfinite(w)):
        raise JobError("weights must be finite and >= 0")
    w = w.astype(np.float64)
    total = w.sum(axis=0)                                   # (C,N)
    has = total > 0
    wn = w / np.where(has, total, 1.0)
    r = rot.astype(np.float64)
    sign = np.where(np.sum(r * r[:1], axis=-1) < 0, -1.0, 1.0)   # (L,C,N)
    q = np.sum((wn * sign)[..., None] * r, axis=0)
    qn = np.linalg.norm(q, axis=-1, keepdims=True)
    ok = has[..., None] & (qn > 1e-12)
    o_r[...] = np.where(ok, q / np.where(ok, qn, 1.0), r[0])
    tr = np.sum(wn[..., None] * trans.astype(np.float64), axis=0)
    o_t[...] = np.where(has[..., None], tr, trans[0])
