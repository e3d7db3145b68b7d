"""The ``sample`` job: local poses between two keys of a clip bank (slerp / lerp).

Clip bank (K,N,4)/(K,N,3) --sample--> local poses (C,N,4)/(C,N,3), for C characters at
once; see :mod:`meteor_anim.runtime.jobs` for the whole pipeline.
"""
from __future__ import annotations

from typing import Optional, Tuple, Union

import numpy as np

from . import _backend as _bk
from . import quat
from ._checks import F32, JobError, _bank_inputs, _contig, _key_inputs, _pose_out, _scratch

__all__ = ["sample"]


def sample(rotations: np.ndarray, translations: np.ndarray, key_a: Union[int, np.ndarray],
           key_b: Union[int, np.ndarray], alpha: Union[float, np.ndarray], *,
           out_rot: Optional[np.ndarray] = None, out_trans: Optional[np.ndarray] = None
           ) -> Tuple[np.ndarray, np.ndarray]:
    """Local poses between two keys of a clip bank.

    Args:
        rotations: (K,N,4) float32 local rotations of every key of every clip (w x y z).
        translations: (K,N,3) float32 local translations.
        key_a, key_b: (C,) int key indices into K (or ints for one character).
        alpha: (C,) in [0, 1]: 0 gives key_a, 1 gives key_b (or a float).
        out_rot, out_trans: optional (C,N,4)/(C,N,3) float32 outputs to fill.

    Returns:
        (rot (C,N,4), trans (C,N,3)) float32: shortest-arc slerp of rotations (unit
        length), lerp of translations.
    """
    rotations, translations, k, n = _bank_inputs(rotations, translations)
    ka, kb, al, single = _key_inputs(key_a, key_b, alpha)
    c = ka.shape[0]
    o_r, o_t = _pose_out(out_rot, out_trans, c, n, single)
    _K = _bk.kernels(c * n)
    if _K is not None:
        # the kernel walks flat rows: strided arrays go through contiguous copies
        t_r = None if o_r.flags.c_contiguous else np.empty(o_r.shape, F32)
        t_t = None if o_t.flags.c_contiguous else np.empty(o_t.shape, F32)
        cb = _K.FK_BLOCK
        bad = _K.sample_kernel(_contig(rotations), _contig(translations), ka, kb, al,
                               o_r if t_r is None else t_r, o_t if t_t is None else t_t,
                               _scratch("sample", (_K.FUSED_ROWS * cb,)), _scratch("sample_lanes", (_K.LANE_ROWS, cb)),
                               _scratch("sample_offs", (4, cb), np.int64))
        if bad:
            _raise_sample(ka, kb, al, k, bad - 1)
        if t_r is not None:
            o_r[...] = t_r
        if t_t is not None:
            o_t[...] = t_t
    else:
        _sample_numpy(rotations, translations, ka, kb, al, o_r, o_t)
    return (o_r[0], o_t[0]) if single else (o_r, o_t)


def _raise_sample(ka: np.ndarray, kb: np.ndarray, al: np.ndarray, k: int, i: int) -> None:
    for name, keys in (("key_a", ka), ("key_b", kb)):
        if not 0 <= int(keys[i]) < k:
            raise JobError(f"{name}[{i}] = {int(keys[i])} is outside the bank's {k} keys [0, {k})")
    raise JobError(f"alpha[{i}] = {float(al[i])!r} is outside [0, 1]")


def _sample_numpy(rot: np.ndarray, trans: np.ndarray, ka: np.ndarray, kb: np.ndarray, al: np.ndarray,
                  o_r: np.ndarray, o_t: np.ndarray) -> None:
    k = rot.shape[0]
    bad = (ka < 0) | (ka >= k) | (kb < 0) | (kb >= k) | ~((al >= 0) & (al <= 1))
    if bad.any():
        _raise_sample(ka, kb, al, k, int(np.argmax(bad)))
    o_r[...] = quat.slerp(rot[ka], rot[kb], al[:, None])
    ta = trans[ka]
    o_t[...] = ta + al[:, None, None] * (trans[kb] - ta)
