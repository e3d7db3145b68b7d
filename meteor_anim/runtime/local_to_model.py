"""The ``local_to_model`` job: forward kinematics from local poses to world (model-space) poses."""
from __future__ import annotations

from typing import Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from . import _backend as _bk
from . import quat
from ._checks import (F32, _NO_MAT, _f32, _ints, _out, _raise_parents, _root, _scratch, _shape_error)

__all__ = ["ModelPose", "local_to_model"]


class ModelPose(NamedTuple):
    """World (model-space) pose from :func:`local_to_model`; ``mat`` is None unless asked for."""

    rot: np.ndarray
    pos: np.ndarray
    mat: Optional[np.ndarray]


def local_to_model(parents: np.ndarray, local_rot: np.ndarray, local_trans: np.ndarray, *,
                   root_rot: Optional[np.ndarray] = None, root_trans: Optional[np.ndarray] = None,
                   want_matrices: bool = False, out_rot: Optional[np.ndarray] = None,
                   out_pos: Optional[np.ndarray] = None, out_mat: Optional[np.ndarray] = None) -> ModelPose:
    """Forward kinematics: local poses to world (model-space) poses.

    ``world_rot = parent_world_rot * local_rot`` and
    ``world_pos = parent_world_pos + rotate(parent_world_rot, local_pos)``; root nodes
    (parent -1) take ``root_rot``/``root_trans`` (each character's placement, default
    identity) as their parent.

    Args:
        parents: (N,) ints with ``-1 <= parents[i] < i``.
        local_rot: (C,N,4) float32 (or (N,4)); local_trans: (C,N,3) float32 (or (N,3)).
        root_rot: optional (C,4) (or (4,)); root_trans: optional (C,3) (or (3,)).
        want_matrices: also return (C,N,4,4) float32 matrices (implied by ``out_mat``);
            column-vector convention, ``p_world = M @ (p, 1)``.

    Returns:
        ModelPose(rot (C,N,4), pos (C,N,3), mat (C,N,4,4) or None).
    """
    local_rot = _f32(local_rot, "local_rot", "(C,N,4)")
    local_trans = _f32(local_trans, "local_trans", "(C,N,3)")
    single = local_rot.ndim == 2
    if single:
        local_rot = local_rot[None]
        local_trans = local_trans[None] if local_trans.ndim == 2 else local_trans
    if local_rot.ndim != 3 or local_rot.shape[2] != 4:
        raise _shape_error("local_rot", "(C,N,4) or (N,4)", local_rot.shape)
    c, n = local_rot.shape[0], local_rot.shape[1]
    if local_trans.shape != (c, n, 3):
        raise _shape_error("local_trans", str((n, 3) if single else (c, n, 3)),
                           local_trans.shape[1:] if single and local_trans.ndim == 3 else local_trans.shape)
    par = _ints(parents, "parents")
    if par.shape != (n,):
        raise _shape_error("parents", f"(N,) = ({n},)", par.shape)
    rr, has_rr = _root(root_rot, c, 4, single, "root_rot")
    rt, has_rt = _root(root_trans, c, 3, single, "root_trans")
    if single:
        o_r = _out(out_rot, (n, 4), "out_rot")[None]
        o_p = _out(out_pos, (n, 3), "out_pos")[None]
    else:
        o_r = _out(out_rot, (c, n, 4), "out_rot")
        o_p = _out(out_pos, (c, n, 3), "out_pos")
    want = want_matrices or out_mat is not None
    if want:
        o_m = _out(out_mat, (n, 4, 4), "out_mat")[None] if single else _out(out_mat, (c, n, 4, 4), "out_mat")
    else:
        o_m = _NO_MAT
    if has_rr != has_rt:  # one given: the other is the identity / origin
        if has_rr:
            rt = np.zeros((c, 3), F32)
        else:
            rr = quat.identity(c, F32)
        has_rr = has_rt = True
    _K = _bk.kernels(c * n, 0 if _bk.kernels_loaded() else len(_levels(par)))
    if _K is not None:
        if c >= _K.FK_BLOCK:
            bad = _K.local_to_model_blocked(par, local_rot, local_trans, rr, rt, has_rr, o_r, o_p, o_m, want,
                                            _scratch("fk", (n, 14, _K.FK_BLOCK)))
        else:
            bad = _K.local_to_model_kernel(par, local_rot, local_trans, rr, rt, has_rr, o_r, o_p, o_m, want)
        if bad:
            _raise_parents(par, bad - 1)
    else:
        _ltm_numpy(par, local_rot, local_trans, rr if has_rr else None, rt if has_rt else None,
                   o_r, o_p, o_m if want else None)
    if single:
        return ModelPose(o_r[0], o_p[0], o_m[0] if want else None)
    return ModelPose(o_r, o_p, o_m if want else None)


def _levels(par: np.ndarray) -> List[Tuple[np.ndarray, np.ndarray]]:
    """The nodes grouped by depth, parents-first: (node indices, their parents) per level.

    The numpy path composes a whole level in one step (P0: 12 levels for 36 nodes), each
    node with the same operations as one at a time, so the bits do not change.  Cached by
    the parents' bytes (a character's skeleton is asked for again and again)."""
    key = par.tobytes()
    got = _LEVELS.get(key)
    if got is None:
        depth = [0] * len(par)
        for i, p in enumerate(par.tolist()):
            depth[i] = depth[p] + 1 if 0 <= p < i else 0   # bad parents: raised before use
        d = np.asarray(depth)
        got = []
        for lv in range(int(d.max()) + 1 if len(depth) else 0):
            idx = np.flatnonzero(d == lv)
            got.append((idx, par[idx].astype(np.intp)))
        if len(_LEVELS) >= 64:
            _LEVELS.clear()
        _LEVELS[key] = got
    return got


_LEVELS: Dict[bytes, List[Tuple[np.ndarray, np.ndarray]]] = {}


def _ltm_numpy(par: np.ndarray, lr: np.ndarray, lt: np.ndarray, rr: Optional[np.ndarray],
               rt: Optional[np.ndarray], o_r: np.ndarray, o_p: np.ndarray, o_m: Optional[np.ndarray]) -> None:
    n = len(par)
    bad = (par < -1) | (par >= np.arange(n))
    if bad.any():
        _raise_parents(par, int(np.argmax(bad)))
    for lv, (idx, pidx) in enumerate(_levels(par)):
        if lv:
            pr = o_r[:, pidx]
            o_r[:, idx] = quat.mul(pr, lr[:, idx])
            o_p[:, idx] = o_p[:, pidx] + quat.rotate(pr, lt[:, idx])
        elif rr is not None and rt is not None:
            o_r[:, idx] = quat.mul(rr[:, None], lr[:, idx])
            o_p[:, idx] = rt[:, None] + quat.rotate(rr[:, None], lt[:, idx])
        else:
            o_r[:, idx] = lr[:, idx]
            o_p[:, idx] = lt[:, idx]
    if o_m is not None:
        o_m[..., :3, :3] = quat.to_matrix(o_r)
        o_m[..., :3, 3] = o_p
        o_m[..., 3, :3] = 0
        o_m[..., 3, 3] = 1
