"""The fused ``sample_to_model`` job: :func:`sample` then :func:`local_to_model` in one pass."""
from __future__ import annotations

from typing import Optional, Union

import numpy as np

from . import _backend as _bk
from ._checks import (F32, _bank_inputs, _contig, _ints, _key_inputs, _out, _raise_parents, _root, _scratch,
                      _shape_error)
from .local_to_model import ModelPose, _levels, _ltm_numpy
from .sample import _raise_sample, _sample_numpy

__all__ = ["sample_to_model"]

_IDENTITY = np.array([1, 0, 0, 0], F32)
_NO_LOCAL_ROT = np.zeros((0, 0, 4), F32)
_NO_LOCAL_TRANS = np.zeros((0, 0, 3), F32)
_NO_MAT = np.zeros((0, 0, 4, 4), F32)


def sample_to_model(parents: np.ndarray, rotations: np.ndarray, translations: np.ndarray,
                    key_a: Union[int, np.ndarray], key_b: Union[int, np.ndarray], alpha: Union[float, np.ndarray],
                    *, root_rot: Optional[np.ndarray] = None, root_trans: Optional[np.ndarray] = None,
                    out_rot: Optional[np.ndarray] = None, out_pos: Optional[np.ndarray] = None,
                    out_local_rot: Optional[np.ndarray] = None, out_local_trans: Optional[np.ndarray] = None,
                    want_matrices: bool = False, out_mat: Optional[np.ndarray] = None) -> ModelPose:
    """:func:`sample` followed by :func:`local_to_model`, fused: the same results, faster.

    On the numba backend one kernel slerps each node of a block of characters and at once
    composes it with its parent's world transform, so the local pose never goes through
    memory (it is written out only into ``out_local_rot``/``out_local_trans`` when those
    are given).  The numpy backend simply calls the two jobs.

    Args:
        parents: (N,) ints with ``-1 <= parents[i] < i``.
        rotations, translations, key_a, key_b, alpha: as for :func:`sample` ((C,) keys and
            alphas, or scalars for one character).
        root_rot, root_trans: as for :func:`local_to_model`.
        out_rot, out_pos: optional (C,N,4)/(C,N,3) float32 world outputs.
        out_local_rot, out_local_trans: optional (C,N,4)/(C,N,3) float32 arrays that also
            receive the sampled local pose.
        want_matrices, out_mat: also the (C,N,4,4) model matrices (column vectors, as
            :func:`local_to_model` makes them), computed inside the fused kernel; into
            ``out_mat`` when given (which implies ``want_matrices``).

    Returns:
        ModelPose(rot (C,N,4), pos (C,N,3), mat (C,N,4,4) or None); without the C axis for
        one character.
    """
    rotations, translations, k, n = _bank_inputs(rotations, translations)
    par = _ints(parents, "parents")
    if par.shape != (n,):
        raise _shape_error("parents", f"(N,) = ({n},) to match the bank", par.shape)
    ka, kb, al, single = _key_inputs(key_a, key_b, alpha)
    c = ka.shape[0]
    rr, has_rr = _root(root_rot, c, 4, single, "root_rot")
    rt, has_rt = _root(root_trans, c, 3, single, "root_trans")
    if single:
        o_r = _out(out_rot, (n, 4), "out_rot")[None]
        o_p = _out(out_pos, (n, 3), "out_pos")[None]
        l_r = None if out_local_rot is None else _out(out_local_rot, (n, 4), "out_local_rot")[None]
        l_t = None if out_local_trans is None else _out(out_local_trans, (n, 3), "out_local_trans")[None]
    else:
        o_r = _out(out_rot, (c, n, 4), "out_rot")
        o_p = _out(out_pos, (c, n, 3), "out_pos")
        l_r = None if out_local_rot is None else _out(out_local_rot, (c, n, 4), "out_local_rot")
        l_t = None if out_local_trans is None else _out(out_local_trans, (c, n, 3), "out_local_trans")
    want = want_matrices or out_mat is not None
    o_m: Optional[np.ndarray] = None
    if want:
        o_m = _out(out_mat, (n, 4, 4), "out_mat")[None] if single else _out(out_mat, (c, n, 4, 4), "out_mat")
    if has_rr != has_rt:  # one given: the other is the identity / origin (reused, not allocated)
        if has_rr:
            rt = _scratch("s2m_origin", (c, 3))
            rt.fill(0)
        else:
            rr = _scratch("s2m_identity", (c, 4))
            rr[...] = _IDENTITY
        has_rr = has_rt = True
    _K = _bk.kernels(c * n, 0 if _bk.kernels_loaded() else len(_levels(par)))
    if _K is not None:
        want_local = l_r is not None or l_t is not None
        if want_local:
            if l_r is None:
                l_r = _scratch("s2m_local_rot", (c, n, 4))
            if l_t is None:
                l_t = _scratch("s2m_local_trans", (c, n, 3))
        cb = _K.FK_BLOCK
        # the kernel writes flat rows: strided outputs go through contiguous scratch copies
        f_r = o_r if o_r.flags.c_contiguous else _scratch("s2m_flat_r", o_r.shape)
        f_p = o_p if o_p.flags.c_contiguous else _scratch("s2m_flat_p", o_p.shape)
        f_lr = l_r if l_r is None or l_r.flags.c_contiguous else _scratch("s2m_flat_lr", l_r.shape)
        f_lt = l_t if l_t is None or l_t.flags.c_contiguous else _scratch("s2m_flat_lt", l_t.shape)
        f_m = o_m if o_m is None or o_m.flags.c_contiguous else _scratch("s2m_flat_m", o_m.shape)
        bad = _K.sample_to_model_kernel(
            par, _contig(rotations), _contig(translations), ka, kb, al, rr, rt, has_rr, f_r, f_p,
            f_lr if want_local else _NO_LOCAL_ROT, f_lt if want_local else _NO_LOCAL_TRANS, want_local,
            _scratch("s2m", (n, _K.FUSED_ROWS * cb)), _scratch("s2m_lanes", (_K.LANE_ROWS, cb)),
            _scratch("s2m_offs", (4, cb), np.int64), _NO_MAT if f_m is None else f_m, want)
        if bad < 0:
            _raise_parents(par, -bad - 1)
        if bad:
            _raise_sample(ka, kb, al, k, bad - 1)
        if f_r is not o_r:
            o_r[...] = f_r
        if f_p is not o_p:
            o_p[...] = f_p
        if l_r is not None and f_lr is not l_r:
            l_r[...] = f_lr
        if l_t is not None and f_lt is not l_t:
            l_t[...] = f_lt
        if o_m is not None and f_m is not o_m:
            o_m[...] = f_m
    else:
        bad_par = (par < -1) | (par >= np.arange(n))    # parents first, as the kernel checks them
        if bad_par.any():
            _raise_parents(par, int(np.argmax(bad_par)))
        l_r = np.empty((c, n, 4), F32) if l_r is None else l_r
        l_t = np.empty((c, n, 3), F32) if l_t is None else l_t
        _sample_numpy(rotations, translations, ka, kb, al, l_r, l_t)
        _ltm_numpy(par, l_r, l_t, rr if has_rr else None, rt if has_rt else None, o_r, o_p, o_m)
    if single:  # the caller's own arrays back, not views of them
        mat = None if o_m is None else (o_m[0] if out_mat is None else out_mat)
        return ModelPose(o_r[0] if out_rot is None else out_rot, o_p[0] if out_pos is None else out_pos, mat)
    return ModelPose(o_r, o_p, o_m)
