"""Skinning: inverse bind matrices, skinning matrices and the linear-blend ``skin`` job."""
from __future__ import annotations

from typing import NamedTuple, Optional, Tuple, Union

import numpy as np

from . import _backend as _bk
from ._checks import F32, SKIN_TILE, JobError, _NO_POS, _as_f32, _contig, _f32, _ints, _out, _scratch_lines, _shape_error

__all__ = ["inverse_bind_matrices", "skinning_matrices", "skin", "SkinWeights", "prepare_weights", "SKIN_TILE"]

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


class SkinWeights(NamedTuple):
    """A mesh's influences prepared once (when the mesh is built) for :func:`skin`.

    ``indices`` (V,K) int32 with unused slots 0, ``weights`` (V,K) float32 whose rows sum
    to 1 (a row without weight binds its vertex to its first index), ``max_index`` the
    largest index a weight uses (-1 for none): the per-call check is then one comparison.

    The partition the compiled kernel runs on: the vertices in tiles of
    :data:`SKIN_TILE` consecutive vertices (tile t holds vertices ``16t..16t+15``, the
    kernel writes each tile's outputs with vector stores), inside each tile grouped by
    how many influences they use (one straight-line loop per count).  ``order`` (V,)
    int32 lists the vertices tile by tile, group by group (in their original order
    inside a group); group k of tile t is ``order[starts[t*K + k-1]:starts[t*K + k]]``
    with K = ``group_indices.shape[0]``, the largest count; ``group_indices`` /
    ``group_weights`` (K,V) the used influences of ``order[v]`` in column v (slot-major,
    so consecutive vertices are contiguous), unused slots 0.
    """

    indices: np.ndarray
    weights: np.ndarray
    max_index: int
    order: np.ndarray
    starts: np.ndarray
    group_indices: np.ndarray
    group_weights: np.ndarray


def prepare_weights(bone_indices: np.ndarray, bone_weights: np.ndarray, num_matrices: Optional[int] = None,
                    *, num_vertices: Optional[int] = None) -> SkinWeights:
    """Checked int32 indices with weights normalised per vertex: the one place a skin's
    weights are normalised.  With ``num_matrices`` an index a weight uses must be below it."""
    idx = _ints(bone_indices, "bone_indices")
    wt = np.asarray(bone_weights)
    if idx.ndim == 1:
        idx = idx[:, None]
    if wt.ndim == 1:
        wt = wt[:, None]
    v = idx.shape[0] if num_vertices is None else num_vertices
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
    b = np.iinfo(np.int64).max if num_matrices is None else num_matrices
    if np.any(used & ((idx < 0) | (idx >= b))):
        r = int(np.argmax(np.any(used & ((idx < 0) | (idx >= b)), axis=1)))
        if num_matrices is None:
            raise JobError(f"bone_indices[{r}] = {idx[r].tolist()} holds a negative index")
        raise JobError(f"bone_indices[{r}] = {idx[r].tolist()} reaches outside the {b} skinning matrices")
    idx32 = np.where(used, idx, 0).astype(np.int32)
    w32 = w.astype(F32)
    return SkinWeights(idx32, w32, int(idx32.max(initial=-1)) if idx32.size else -1,
                       *_partition(idx32, w32, w32 > 0))


def _partition(idx: np.ndarray, w: np.ndarray, used: np.ndarray
               ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vertices in tiles of :data:`SKIN_TILE`, grouped inside each tile by influence
    count, used slots first (in their original order, so the sums run in the same order
    as over the raw rows): see :class:`SkinWeights`."""
    count = used.sum(axis=1) if used.size else np.zeros(len(idx), np.int64)
    v = len(idx)
    kmax = int(count.max(initial=0))
    tile = np.arange(v) // SKIN_TILE
    order = np.lexsort((count, tile)).astype(np.int32)               # stable: by tile, then count
    key = tile[order] * kmax + count[order] - 1                      # (tile, count) as one sorted key
    starts = np.searchsorted(key, np.arange(-(-v // SKIN_TILE) * kmax + 1), side="left").astype(np.int64)
    slots = np.argsort(~used, axis=1, kind="stable")                  # used slots first
    gi = np.take_along_axis(idx, slots, axis=1)[order, :kmax]
    gw = np.take_along_axis(w, slots, axis=1)[order, :kmax]
    return order, starts, np.ascontiguousarray(gi.T, np.int32), np.ascontiguousarray(gw.T, F32)


def _skin_inputs(positions: np.ndarray, normals: Optional[np.ndarray],
                 bone_indices: Union[np.ndarray, SkinWeights], bone_weights: Optional[np.ndarray], b: int
                 ) -> Tuple[np.ndarray, Optional[np.ndarray], SkinWeights]:
    """Checked float32 positions/normals and int32 indices with normalised weights
    (prepared here from raw arrays, or taken as they are from a :class:`SkinWeights`)."""
    pos = _as_f32(positions, "positions")
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise _shape_error("positions", "(V,3)", pos.shape)
    v = pos.shape[0]
    nrm = None
    if normals is not None:
        nrm = _as_f32(normals, "normals")
        if nrm.shape != (v, 3):
            raise _shape_error("normals", f"(V,3) = {(v, 3)}", nrm.shape)
    if isinstance(bone_indices, SkinWeights):
        sw = bone_indices
        if bone_weights is not None:
            raise JobError("bone_weights must be None when bone_indices is a SkinWeights")
        if sw.indices.shape[0] != v:
            raise _shape_error("bone_indices", f"(V,K) with V = {v}", sw.indices.shape)
        if sw.max_index >= b:
            raise JobError(f"the influences reach bone {sw.max_index}, outside the {b} skinning matrices")
    else:
        if bone_weights is None:
            raise JobError("bone_weights are needed unless bone_indices is a SkinWeights")
        sw = prepare_weights(bone_indices, bone_weights, b, num_vertices=v)
    return pos, nrm, sw


def skin(positions: np.ndarray, normals: Optional[np.ndarray], bone_indices: Union[np.ndarray, SkinWeights],
         bone_weights: Optional[np.ndarray], skin_matrices: np.ndarray, *, out_pos: Optional[np.ndarray] = None,
         out_nrm: Optional[np.ndarray] = None) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """Linear blend skinning of one mesh for C poses.

    Args:
        positions: (V,3) rest positions; normals: (V,3) or None.
        bone_indices: (V,K) ints, any K >= 1; bone_weights: (V,K) >= 0, normalised here
            per vertex (a row summing to 0 binds the vertex to its first index).  Or,
            for a mesh skinned every tick, ``bone_indices`` a :class:`SkinWeights` made
            once by :func:`prepare_weights` and ``bone_weights`` None: no per-call work.
        skin_matrices: (C,B,4,4) float32 ``world @ inverse_bind`` per bone (or (B,4,4));
            only the top three rows are read (affine, no projective part).
        out_pos, out_nrm: optional (C,V,3) float32 outputs.

    Returns:
        (positions (C,V,3), normals (C,V,3) or None): normals go through the same blended
        matrix's 3x3 part and are renormalised.
    """
    sm = _contig(_f32(skin_matrices, "skin_matrices", "(C,B,4,4)"))     # the kernel reads flat rows
    single = sm.ndim == 3
    if single:
        sm = sm[None]
    if sm.ndim != 4 or sm.shape[2:] != (4, 4):
        raise _shape_error("skin_matrices", "(C,B,4,4) or (B,4,4)", sm.shape)
    c, b = sm.shape[0], sm.shape[1]
    pos, nrm, sw = _skin_inputs(positions, normals, bone_indices, bone_weights, b)
    v = pos.shape[0]
    shape = (v, 3) if single else (c, v, 3)
    o_p = _out(out_pos, shape, "out_pos")
    o_n = _out(out_nrm, shape, "out_nrm") if nrm is not None else None
    if single:
        o_p = o_p[None]
        o_n = o_n[None] if o_n is not None else None
    kern = _bk.skin_kernels(c * v)
    if kern is not None:
        has_n = nrm is not None
        # the kernel writes flat rows: strided outputs go through contiguous copies
        t_p = o_p if o_p.flags.c_contiguous else np.empty(o_p.shape, F32)
        t_n = o_n if o_n is None or o_n.flags.c_contiguous else np.empty(o_n.shape, F32)
        kern.skin_kernel(pos, nrm if has_n else _NO_POS, has_n, sw.order, sw.starts, sw.group_indices,
                         sw.group_weights, sm, t_p, t_n if t_n is not None else t_p,
                         _scratch_lines("skin", kern.skin_scratch_size(c, b)))
        if t_p is not o_p:
            o_p[...] = t_p
        if o_n is not None and t_n is not o_n:
            o_n[...] = t_n
    else:
        _skin_numpy(pos, nrm, sw.indices, sw.weights, sm, o_p, o_n)
    if single:
        return o_p[0], (o_n[0] if o_n is not None else None)
    return o_p, o_n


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
