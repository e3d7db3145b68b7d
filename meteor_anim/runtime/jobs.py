"""Batched animation jobs over flat float32 arrays (after ozz-animation's job model).

Pipeline for one tick, C characters, N nodes (parents first: ``parents[i] < i``)::

    clip bank (K,N,4)/(K,N,3) --sample--> local poses (C,N,4)/(C,N,3)
        [L layers of local poses --blend--> local pose]
    local pose --local_to_model--> world rot (C,N,4), pos (C,N,3), [mat (C,N,4,4)]
    (no blend layers: clip bank --sample_to_model--> world rot, pos, in one fused job)
    world mats[bones] @ inverse bind --skinning_matrices--> (C,B,4,4) --skin--> (C,V,3)

Every job is a plain function that checks shapes, dtypes and value ranges of its
inputs and nothing else, raising :class:`JobError`.  Each accepts preallocated
``out_*`` arrays, so a steady-state tick can run without allocating; and each works on
a single character too: drop the leading C axis from every per-character argument
(scalar key indices / alpha) and the results lose it as well.

Two backends compute the same results: ``"numba"`` (compiled kernels in
:mod:`._kernels`, the default when numba is importable) and ``"numpy"`` (pure numpy,
used automatically otherwise; force it with ``METEOR_ANIM_BACKEND=numpy`` or
:func:`use_backend`).
"""
from __future__ import annotations

import os
import threading
from contextlib import contextmanager
from typing import Dict, Iterator, NamedTuple, Optional, Tuple, Union

import numpy as np

from ..formats.errors import MeteorError
from . import quat

try:
    from . import _kernels as _K
except ImportError:  # numba missing or disabled: numpy path
    _K = None  # type: ignore[assignment]  # only used when _backend == "numba", which needs _K

__all__ = ["JobError", "ModelPose", "sample", "locate", "blend", "local_to_model", "sample_to_model", "skin",
           "skinning_matrices", "inverse_bind_matrices", "get_backend", "set_backend", "use_backend",
           "available_backends"]

F32 = np.float32
_DT32 = np.dtype(np.float32)   # comparing against a dtype instance is cheaper than against the type


class JobError(MeteorError, ValueError):
    """A job was given arrays of the wrong shape, dtype or values."""


class ModelPose(NamedTuple):
    """World (model-space) pose from :func:`local_to_model`; ``mat`` is None unless asked for."""

    rot: np.ndarray
    pos: np.ndarray
    mat: Optional[np.ndarray]


# --------------------------------------------------------------------------------------
# backend selection
# --------------------------------------------------------------------------------------
def available_backends() -> Tuple[str, ...]:
    return ("numba", "numpy") if _K is not None else ("numpy",)


_env_backend = os.environ.get("METEOR_ANIM_BACKEND", "").strip().lower()
_backend = _env_backend if _env_backend in available_backends() else available_backends()[0]


def get_backend() -> str:
    """The backend jobs run on: ``"numba"`` or ``"numpy"``."""
    return _backend


def set_backend(name: str) -> None:
    """Choose the backend for every job (process-wide)."""
    global _backend
    if name not in ("numba", "numpy"):
        raise ValueError(f"unknown backend {name!r}; valid: 'numba', 'numpy'")
    if name not in available_backends():
        raise ValueError("backend 'numba' is unavailable (numba is not installed or NUMBA_DISABLE_JIT is set)")
    _backend = name


@contextmanager
def use_backend(name: str) -> Iterator[None]:
    """Run a block on one backend (tests use it to compare numba with numpy)."""
    old = _backend
    set_backend(name)
    try:
        yield
    finally:
        set_backend(old)


# --------------------------------------------------------------------------------------
# validation helpers (cheap: they run on every tick)
# --------------------------------------------------------------------------------------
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


def _contig(a: np.ndarray) -> np.ndarray:
    """``a`` itself when C-contiguous (the common case: no copy), else a contiguous copy."""
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


_NO_ROT = np.zeros((0, 4), F32)
_NO_POS = np.zeros((0, 3), F32)
_NO_MAT = np.zeros((0, 0, 4, 4), F32)


# --------------------------------------------------------------------------------------
# sample
# --------------------------------------------------------------------------------------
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
    if _backend == "numba":
        # the kernel walks flat rows: strided arrays go through contiguous copies
        t_r = None if o_r.flags.c_contiguous else np.empty(o_r.shape, F32)
        t_t = None if o_t.flags.c_contiguous else np.empty(o_t.shape, F32)
        bad = _K.sample_kernel(_contig(rotations), _contig(translations), ka, kb, al,
                               o_r if t_r is None else t_r, o_t if t_t is None else t_t,
                               _scratch("sample", (7, _K.SAMPLE_CHUNK * max(n, 1))))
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


# --------------------------------------------------------------------------------------
# blend
# --------------------------------------------------------------------------------------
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
    if _backend == "numba":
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


# --------------------------------------------------------------------------------------
# local_to_model
# --------------------------------------------------------------------------------------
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
    if _backend == "numba":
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


def _ltm_numpy(par: np.ndarray, lr: np.ndarray, lt: np.ndarray, rr: Optional[np.ndarray],
               rt: Optional[np.ndarray], o_r: np.ndarray, o_p: np.ndarray, o_m: Optional[np.ndarray]) -> None:
    n = len(par)
    bad = (par < -1) | (par >= np.arange(n))
    if bad.any():
        _raise_parents(par, int(np.argmax(bad)))
    for i in range(n):
        p = int(par[i])
        if p >= 0:
            o_r[:, i] = quat.mul(o_r[:, p], lr[:, i])
            o_p[:, i] = o_p[:, p] + quat.rotate(o_r[:, p], lt[:, i])
        elif rr is not None:
            o_r[:, i] = quat.mul(rr, lr[:, i])
            o_p[:, i] = rt + quat.rotate(rr, lt[:, i])
        else:
            o_r[:, i] = lr[:, i]
            o_p[:, i] = lt[:, i]
    if o_m is not None:
        o_m[..., :3, :3] = quat.to_matrix(o_r)
        o_m[..., :3, 3] = o_p
        o_m[..., 3, :3] = 0
        o_m[..., 3, 3] = 1


# --------------------------------------------------------------------------------------
# sample_to_model: sample + local_to_model in one job
# --------------------------------------------------------------------------------------
_IDENTITY = np.array([1, 0, 0, 0], F32)
_NO_LOCAL_ROT = np.zeros((0, 0, 4), F32)
_NO_LOCAL_TRANS = np.zeros((0, 0, 3), F32)


def sample_to_model(parents: np.ndarray, rotations: np.ndarray, translations: np.ndarray,
                    key_a: Union[int, np.ndarray], key_b: Union[int, np.ndarray], alpha: Union[float, np.ndarray],
                    *, root_rot: Optional[np.ndarray] = None, root_trans: Optional[np.ndarray] = None,
                    out_rot: Optional[np.ndarray] = None, out_pos: Optional[np.ndarray] = None,
                    out_local_rot: Optional[np.ndarray] = None, out_local_trans: Optional[np.ndarray] = None
                    ) -> ModelPose:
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

    Returns:
        ModelPose(rot (C,N,4), pos (C,N,3), mat None); without the C axis for one character.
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
    if has_rr != has_rt:  # one given: the other is the identity / origin (reused, not allocated)
        if has_rr:
            rt = _scratch("s2m_origin", (c, 3))
            rt.fill(0)
        else:
            rr = _scratch("s2m_identity", (c, 4))
            rr[...] = _IDENTITY
        has_rr = has_rt = True
    if _backend == "numba":
        want_local = l_r is not None or l_t is not None
        if want_local:
            if l_r is None:
                l_r = _scratch("s2m_local_rot", (c, n, 4))
            if l_t is None:
                l_t = _scratch("s2m_local_trans", (c, n, 3))
        bad = _K.sample_to_model_kernel(par, _contig(rotations), _contig(translations), ka, kb, al, rr, rt,
                                        has_rr, o_r, o_p, l_r if want_local else _NO_LOCAL_ROT,
                                        l_t if want_local else _NO_LOCAL_TRANS, want_local,
                                        _scratch("s2m", (n, _K.FUSED_ROWS * _K.FK_BLOCK)),
                                        _scratch("s2m_lanes", (2, _K.FK_BLOCK)))
        if bad < 0:
            _raise_parents(par, -bad - 1)
        if bad:
            _raise_sample(ka, kb, al, k, bad - 1)
    else:
        bad_par = (par < -1) | (par >= np.arange(n))    # parents first, as the kernel checks them
        if bad_par.any():
            _raise_parents(par, int(np.argmax(bad_par)))
        l_r = np.empty((c, n, 4), F32) if l_r is None else l_r
        l_t = np.empty((c, n, 3), F32) if l_t is None else l_t
        _sample_numpy(rotations, translations, ka, kb, al, l_r, l_t)
        _ltm_numpy(par, l_r, l_t, rr if has_rr else None, rt if has_rt else None, o_r, o_p, None)
    if single:  # the caller's own arrays back, not views of them
        return ModelPose(o_r[0] if out_rot is None else out_rot, o_p[0] if out_pos is None else out_pos, None)
    return ModelPose(o_r, o_p, None)


# --------------------------------------------------------------------------------------
# skinning
# --------------------------------------------------------------------------------------
def inverse_bind_matrices(world_mats_at_rest: np.ndarray) -> np.ndarray:
    """(B,4,4) float32 inverses of the bones' rest-pose world matrices (in float64)."""
    m = np.asarray(world_mats_at_rest)
    if m.ndim < 2 or m.shape[-2:] != (4, 4):
        raise _shape_error("world_mats_at_rest", "(B,4,4)", m.shape)
    if m.dtype.kind not in "fiu":
        raise JobError(f"world_mats_at_rest must be real numbers, got {m.dtype}")
    try:
        inv = np.linalg.inv(m.astype(np.float64))
    except np.linalg.LinAlgError:
        raise JobError("a rest-pose world matrix is singular; it has no inverse") from None
    if not np.all(np.isfinite(inv)):
        raise JobError("a rest-pose world matrix is singular; it has no inverse")
    return inv.astype(F32)


def skinning_matrices(world_mats: np.ndarray, inverse_bind: np.ndarray, out: Optional[np.ndarray] = None, *,
                      nodes: Optional[np.ndarray] = None) -> np.ndarray:
    """``world_mats[..., b] @ inverse_bind[b]`` for every bone: what :func:`skin` consumes.

    Args:
        world_mats: (C,N,4,4) float32 world matrices (or (N,4,4)).
        inverse_bind: (B,4,4) inverse bind matrices.
        out: optional (C,B,4,4) float32 output.
        nodes: optional (B,) node index of each bone; default: bone b is node b (B == N).
    """
    wm = _f32(world_mats, "world_mats", "(C,N,4,4)")
    ib = _as_f32(inverse_bind, "inverse_bind")
    if wm.ndim not in (3, 4) or wm.shape[-2:] != (4, 4):
        raise _shape_error("world_mats", "(C,N,4,4) or (N,4,4)", wm.shape)
    if ib.ndim != 3 or ib.shape[1:] != (4, 4):
        raise _shape_error("inverse_bind", "(B,4,4)", ib.shape)
    if nodes is not None:
        idx = _ints(nodes, "nodes")
        if idx.shape != (ib.shape[0],):
            raise _shape_error("nodes", f"(B,) = ({ib.shape[0]},)", idx.shape)
        if len(idx) and (idx.min() < 0 or idx.max() >= wm.shape[-3]):
            raise JobError(f"nodes must index the {wm.shape[-3]} world matrices")
        wm = wm[..., idx, :, :]
    elif wm.shape[-3] != ib.shape[0]:
        raise JobError(f"world_mats has {wm.shape[-3]} matrices but inverse_bind {ib.shape[0]}; "
                       "pass nodes= to pick the bones")
    o = _out(out, wm.shape, "out")
    return np.matmul(wm, ib, out=o)


def _skin_inputs(positions: np.ndarray, normals: Optional[np.ndarray], bone_indices: np.ndarray,
                 bone_weights: np.ndarray, b: int) -> Tuple[np.ndarray, Optional[np.ndarray], np.ndarray, np.ndarray]:
    """Checked float32 positions/normals and int32 indices with normalised weights."""
    pos = _as_f32(positions, "positions")
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise _shape_error("positions", "(V,3)", pos.shape)
    v = pos.shape[0]
    nrm = None
    if normals is not None:
        nrm = _as_f32(normals, "normals")
        if nrm.shape != (v, 3):
            raise _shape_error("normals", f"(V,3) = {(v, 3)}", nrm.shape)
    idx = _ints(bone_indices, "bone_indices")
    wt = np.asarray(bone_weights)
    if idx.ndim == 1:
        idx = idx[:, None]
    if wt.ndim == 1:
        wt = wt[:, None]
    if idx.ndim != 2 or idx.shape[0] != v or idx.shape[1] < 1:
        raise _shape_error("bone_indices", f"(V,K) with V = {v}, K >= 1", idx.shape)
    if wt.shape != idx.shape:
        raise _shape_error("bone_weights", f"{idx.shape} like bone_indices", wt.shape)
    if wt.dtype.kind not in "fiu":
        raise JobError(f"bone_weights must be real numbers, got {wt.dtype}")
    w = wt.astype(np.float64)
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise JobError("bone_weights must be finite and >= 0")
    total = w.sum(axis=1, keepdims=True)
    zero = total[:, 0] <= 0
    w = np.where(total > 0, w / np.where(total > 0, total, 1.0), 0.0)
    w[zero, 0] = 1.0                       # no weight at all: rigidly bound to the first index
    used = w > 0
    if np.any(used & ((idx < 0) | (idx >= b))):
        r = int(np.argmax(np.any(used & ((idx < 0) | (idx >= b)), axis=1)))
        raise JobError(f"bone_indices[{r}] = {idx[r].tolist()} reaches outside the {b} skinning matrices")
    idx32 = np.where(used, idx, 0).astype(np.int32)
    return pos, nrm, idx32, w.astype(F32)


def skin(positions: np.ndarray, normals: Optional[np.ndarray], bone_indices: np.ndarray,
         bone_weights: np.ndarray, skin_matrices: np.ndarray, *, out_pos: Optional[np.ndarray] = None,
         out_nrm: Optional[np.ndarray] = None) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """Linear blend skinning of one mesh for C poses.

    Args:
        positions: (V,3) rest positions; normals: (V,3) or None.
        bone_indices: (V,K) ints, any K >= 1; bone_weights: (V,K) >= 0, normalised here
            per vertex (a row summing to 0 binds the vertex to its first index).
        skin_matrices: (C,B,4,4) float32 ``world @ inverse_bind`` per bone (or (B,4,4));
            only the top three rows are read (affine, no projective part).
        out_pos, out_nrm: optional (C,V,3) float32 outputs.

    Returns:
        (positions (C,V,3), normals (C,V,3) or None): normals go through the same blended
        matrix's 3x3 part and are renormalised.
    """
    sm = _f32(skin_matrices, "skin_matrices", "(C,B,4,4)")
    single = sm.ndim == 3
    if single:
        sm = sm[None]
    if sm.ndim != 4 or sm.shape[2:] != (4, 4):
        raise _shape_error("skin_matrices", "(C,B,4,4) or (B,4,4)", sm.shape)
    c, b = sm.shape[0], sm.shape[1]
    pos, nrm, idx, w = _skin_inputs(positions, normals, bone_indices, bone_weights, b)
    v = pos.shape[0]
    shape = (v, 3) if single else (c, v, 3)
    o_p = _out(out_pos, shape, "out_pos")
    o_n = _out(out_nrm, shape, "out_nrm") if nrm is not None else None
    if single:
        o_p = o_p[None]
        o_n = o_n[None] if o_n is not None else None
    if _backend == "numba":
        _skin_numba(pos, nrm, idx, w, sm, o_p, o_n)
    else:
        _skin_numpy(pos, nrm, idx, w, sm, o_p, o_n)
    if single:
        return o_p[0], (o_n[0] if o_n is not None else None)
    return o_p, o_n


def _skin_numba(pos: np.ndarray, nrm: Optional[np.ndarray], idx: np.ndarray, w: np.ndarray, sm: np.ndarray,
                o_p: np.ndarray, o_n: Optional[np.ndarray]) -> None:
    has_n = nrm is not None
    _K.skin_kernel(pos, nrm if has_n else _NO_POS, has_n, idx, w, sm, o_p, o_n if has_n else o_p)


def _skin_numpy(pos: np.ndarray, nrm: Optional[np.ndarray], idx: np.ndarray, w: np.ndarray, sm: np.ndarray,
                o_p: np.ndarray, o_n: Optional[np.ndarray]) -> None:
    c = sm.shape[0]
    v = pos.shape[0]
    m = sm[:, :, :3, :]                                            # (C,B,3,4)
    blended = np.zeros((c, v, 3, 4), F32)
    for j in range(idx.shape[1]):                                  # one influence column at a time
        blended += w[None, :, j, None, None] * m[:, idx[:, j]]
    o_p[...] = np.einsum("cvij,vj->cvi", blended[..., :3], pos) + blended[..., 3]
    if o_n is not None and nrm is not None:      # o_n is allocated only when nrm is given
        nn = np.einsum("cvij,vj->cvi", blended[..., :3], nrm)
        ln = np.linalg.norm(nn, axis=-1, keepdims=True)
        o_n[...] = np.where(ln > 0, nn / np.where(ln > 0, ln, 1), 0)
