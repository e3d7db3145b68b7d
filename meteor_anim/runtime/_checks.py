"""Input checks shared by the jobs (cheap: they run on every tick), output and scratch arrays.

Each job checks shapes, dtypes and value ranges of its inputs and nothing else, raising
:class:`JobError`; the helpers here are the one wording of those checks.
"""
from __future__ import annotations

import threading
from typing import Dict, Optional, Tuple

import numpy as np

from ..errors import MeteorError

F32 = np.float32

#: vertices per output tile of the compiled skinning kernel (shared by ``skin.prepare_weights``,
#: which sorts each tile's vertices by influence count, and ``_skin_kernels``, which writes
#: each tile's outputs with vector stores)
SKIN_TILE = 16
_DT32 = np.dtype(np.float32)   # comparing against a dtype instance is cheaper than against the type


class JobError(MeteorError, ValueError):
    """A job was given arrays of the wrong shape, dtype or values."""


def _f32(a: object, name: str, shape_hint: str) -> np.ndarray:
    """A float32 ndarray as given (no conversion: big per-frame data must already be float32)."""
    if type(a) is not np.ndarray:
        if not isinstance(a, np.ndarray):
            raise JobError(f"{name} must be a float32 numpy array {shape_hint}, got {type(a).__name__}")
    if a.dtype != _DT32:
        raise JobError(f"{name} must be float32 {shape_hint}, got {a.dtype} (convert with .astype(np.float32))")
    return a


def _as_f32(a: object, name: str) -> np.ndarray:
    """Small per-character parameters may be any real numbers; converted only if needed."""
    arr = a if type(a) is np.ndarray else np.asarray(a)
    if arr.dtype == _DT32:
        return arr
    if arr.dtype.kind not in "fiub":
        raise JobError(f"{name} must be real numbers, got dtype {arr.dtype}")
    return arr.astype(F32)


def _ints(a: object, name: str) -> np.ndarray:
    arr = a if type(a) is np.ndarray else np.asarray(a)
    if arr.dtype.kind not in "iu":
        raise JobError(f"{name} must be integers, got dtype {arr.dtype}")
    return arr


def _shape_error(name: str, want: str, got: Tuple[int, ...]) -> JobError:
    return JobError(f"{name} must have shape {want}, got {got}")


def _out(out: Optional[np.ndarray], shape: Tuple[int, ...], name: str) -> np.ndarray:
    """The caller's output array (checked) or a new one."""
    if out is None:
        return np.empty(shape, dtype=F32)
    if not isinstance(out, np.ndarray) or out.dtype != _DT32:
        raise JobError(f"{name} must be a float32 numpy array of shape {shape}")
    if out.shape != shape:
        raise _shape_error(name, str(shape), out.shape)
    if not out.flags.writeable:
        raise JobError(f"{name} is read-only")
    return out


_tls = threading.local()


def _scratch(key: str, shape: Tuple[int, ...], dtype: type = F32) -> np.ndarray:
    """Per-thread reusable work array: allocated once per shape, then reused every tick."""
    cache: Optional[Dict[str, np.ndarray]] = getattr(_tls, "cache", None)
    if cache is None:
        cache = _tls.cache = {}
    a = cache.get(key)
    if a is None or a.shape != shape or a.dtype != dtype:
        a = cache[key] = np.empty(shape, dtype=dtype)
    return a


def _scratch_lines(key: str, n: int) -> np.ndarray:
    """:func:`_scratch` of ``n`` float32 starting on a 64-byte boundary: a kernel that
    loads whole 16-float vectors from it then reads one cache line per load, not two
    (measured: the skinning kernel is 10-20% slower on a misaligned scratch)."""
    cache: Optional[Dict[str, np.ndarray]] = getattr(_tls, "cache", None)
    if cache is None:
        cache = _tls.cache = {}
    a = cache.get(key)
    if a is None or a.shape != (n,):
        raw = np.empty(n + 16, dtype=F32)
        off = (-raw.ctypes.data % 64) // 4
        a = cache[key] = raw[off:off + n]
    return a


def _contig(a: np.ndarray) -> np.ndarray:
    """``a`` itself when C-contiguous (the common case: no copy), else a contiguous copy."""
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


_NO_ROT = np.zeros((0, 4), F32)
_NO_POS = np.zeros((0, 3), F32)
_NO_MAT = np.zeros((0, 0, 4, 4), F32)


def _pose_out(out_rot: Optional[np.ndarray], out_trans: Optional[np.ndarray], c: int, n: int,
              single: bool) -> Tuple[np.ndarray, np.ndarray]:
    """Checked (or new) (C,N,4)/(C,N,3) outputs; for one character the caller's (N,4)/(N,3)
    arrays are viewed with a leading axis of 1."""
    if single:
        return _out(out_rot, (n, 4), "out_rot")[None], _out(out_trans, (n, 3), "out_trans")[None]
    return _out(out_rot, (c, n, 4), "out_rot"), _out(out_trans, (c, n, 3), "out_trans")


def _bank_inputs(rotations: object, translations: object) -> Tuple[np.ndarray, np.ndarray, int, int]:
    """Checked float32 (K,N,4)/(K,N,3) key bank, with K and N."""
    rotations = _f32(rotations, "rotations", "(K,N,4)")
    translations = _f32(translations, "translations", "(K,N,3)")
    if rotations.ndim != 3 or rotations.shape[2] != 4:
        raise _shape_error("rotations", "(K,N,4)", rotations.shape)
    k, n = rotations.shape[0], rotations.shape[1]
    if translations.shape != (k, n, 3):
        raise _shape_error("translations", f"(K,N,3) = {(k, n, 3)} to match rotations", translations.shape)
    return rotations, translations, k, n


def _key_inputs(key_a: object, key_b: object, alpha: object) -> Tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Checked (C,) key indices and weights; scalars (one character) become (1,) and single=True."""
    ka = _ints(key_a, "key_a")
    kb = _ints(key_b, "key_b")
    al = _as_f32(alpha, "alpha")
    single = ka.ndim == 0
    if single:
        if kb.ndim != 0 or al.ndim != 0:
            raise JobError("key_a, key_b and alpha must all be scalars (one character) or all (C,) arrays")
        ka, kb, al = ka.reshape(1), kb.reshape(1), al.reshape(1)
    elif ka.ndim != 1 or kb.shape != ka.shape or al.shape != ka.shape:
        raise JobError(f"key_a, key_b and alpha must all have shape (C,), got {ka.shape}, {kb.shape}, {al.shape}")
    return ka, kb, al, single


def _root(a: Optional[np.ndarray], c: int, k: int, single: bool, name: str) -> Tuple[np.ndarray, bool]:
    if a is None:
        return (_NO_ROT if k == 4 else _NO_POS), False
    arr = _as_f32(a, name)
    if arr.shape == (k,):
        return np.broadcast_to(arr, (c, k)), True
    if single or arr.shape != (c, k):
        raise _shape_error(name, f"({k},)" if single else f"(C,{k}) = {(c, k)} or ({k},)", arr.shape)
    return arr, True


def _raise_parents(par: np.ndarray, i: int) -> None:
    raise JobError(f"parents[{i}] = {int(par[i])}: nodes must be ordered parents first "
                   f"(-1 <= parents[i] < i)")
