"""Numba skinning kernel: specialised per influence count, SIMD over poses.

The mesh's vertices are partitioned once by how many influences they really use
(:func:`meteor_anim.runtime.skin.prepare_weights`); each group's loop is straight-line
code for its k (unrolled, no branch, no zero-weight test).  The SIMD lanes are
:data:`SKIN_LANES` poses (characters): the skinning matrices are first transposed into
``(block, bone, 12, lane)`` -- the 3x4 rows, poses innermost -- so a vertex blends its
bones' rows with packed loads and FMAs and no gather (``skin_kernel.inspect_asm()``
shows ``vfmadd...ps`` on zmm/ymm registers).  Lanes over vertices would need a gather
per matrix element, and LLVM cannot bound a gather's addresses to check them against the
stores, so it leaves such a loop scalar (measured; numba has no ``noalias`` option).
Each vertex's results for the block's poses are then stored into the caller's (C,V,3)
arrays: one row per pose, in the mesh's own vertex order.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._kernels import _JIT

#: poses per SIMD block (one AVX-512 register of float32)
SKIN_LANES = 16
_E = 12 * SKIN_LANES          # floats per bone in the transposed matrices


def skin_scratch_size(num_poses: int, num_bones: int) -> int:
    """Floats of scratch :func:`skin_kernel` needs: the transposed matrices and one
    vertex's accumulators and results (18 rows of lanes)."""
    blocks = max(1, -(-num_poses // SKIN_LANES))
    return blocks * max(num_bones, 1) * _E + 18 * SKIN_LANES


@njit(inline="always", **_JIT)
def _accumulate(W, R, w, first):  # pragma: no cover - compiled
    """``W[rows 0..11] (+)= w * R``: one bone's transposed 3x4 rows into the lanes'
    accumulators (two arrays only, so LLVM needs one overlap check to vectorise)."""
    L = SKIN_LANES
    if first:
        for i in range(12 * L):
            W[i] = w * R[i]
    else:
        for i in range(12 * L):
            W[i] += w * R[i]


@njit(inline="always", **_JIT)
def _apply(W, x, y, z, qx, qy, qz, has_nrm):  # pragma: no cover - compiled
    """Rows 12..17 of ``W``: the blended matrices of rows 0..11 applied to the vertex (and
    its normal, renormalised), every lane; one array, so no overlap check at all."""
    L = SKIN_LANES
    zero = np.float32(0.0)
    one = np.float32(1.0)
    for l in range(L):
        m00 = W[l]; m01 = W[L + l]; m02 = W[2 * L + l]; m03 = W[3 * L + l]
        m10 = W[4 * L + l]; m11 = W[5 * L + l]; m12 = W[6 * L + l]; m13 = W[7 * L + l]
        m20 = W[8 * L + l]; m21 = W[9 * L + l]; m22 = W[10 * L + l]; m23 = W[11 * L + l]
        W[12 * L + l] = m00 * x + m01 * y + m02 * z + m03
        W[13 * L + l] = m10 * x + m11 * y + m12 * z + m13
        W[14 * L + l] = m20 * x + m21 * y + m22 * z + m23
        if has_nrm:
            ax = m00 * qx + m01 * qy + m02 * qz
            ay = m10 * qx + m11 * qy + m12 * qz
            az = m20 * qx + m21 * qy + m22 * qz
            s = ax * ax + ay * ay + az * az
            inv = one / math.sqrt(s) if s > zero else zero
            W[15 * L + l] = ax * inv; W[16 * L + l] = ay * inv; W[17 * L + l] = az * inv


@njit(**_JIT)
def skin_kernel(pos, nrm, has_nrm, order, starts, gidx, gw, mats, out_pos, out_nrm, S):
    """Linear blend skinning of C poses over a mesh partitioned by influence count.

    ``order`` (V,) lists the vertices group by group; group k (k influences) is
    ``order[starts[k-1]:starts[k]]``; ``gidx``/``gw`` (Kmax,V) hold, in that order, each
    vertex's used bone indices and normalised weights.  ``mats`` (C,B,4,4) (rows 0..2
    read, as 3x4); ``out_pos``/``out_nrm`` (C,V,3) C-contiguous; ``S`` flat float32
    scratch of :func:`skin_scratch_size`."""
    L = SKIN_LANES
    C = mats.shape[0]
    B = mats.shape[1]
    K = gidx.shape[0]
    zero = np.float32(0.0)
    V3 = 3 * out_pos.shape[1]
    op = out_pos.reshape(C * V3)          # C-contiguous outputs (the job sees to it): flat rows
    on = out_nrm.reshape(out_nrm.size)
    W = S[S.shape[0] - 18 * L:]
    T = S[:S.shape[0] - 18 * L]
    for c0 in range(0, C, L):
        nl = min(L, C - c0)
        t0 = (c0 // L) * B * _E
        for b in range(B):                      # transpose: (pose, bone, row, col) -> (bone, 12, lane)
            tb = t0 + b * _E
            for l in range(L):
                if l < nl:
                    for e in range(12):
                        T[tb + e * L + l] = mats[c0 + l, b, e // 4, e % 4]
                else:
                    for e in range(12):
                        T[tb + e * L + l] = zero
        Tb = T[t0:t0 + B * _E]
        for k in range(1, K + 1):
            for v in range(starts[k - 1], starts[k]):
                o = order[v]
                x = pos[o, 0]; y = pos[o, 1]; z = pos[o, 2]
                qx = zero; qy = zero; qz = zero
                if has_nrm:
                    qx = nrm[o, 0]; qy = nrm[o, 1]; qz = nrm[o, 2]
                for j in range(k):              # k is the group's: the same for its whole run
                    r0 = _E * gidx[j, v]
                    _accumulate(W, Tb[r0:r0 + _E], gw[j, v], j == 0)
                _apply(W, x, y, z, qx, qy, qz, has_nrm)
                i = c0 * V3 + 3 * o
                for l in range(nl):
                    op[i] = W[12 * L + l]; op[i + 1] = W[13 * L + l]; op[i + 2] = W[14 * L + l]
                    i += V3
                if has_nrm:
                    i = c0 * V3 + 3 * o
                    for l in range(nl):
                        on[i] = W[15 * L + l]; on[i + 1] = W[16 * L + l]; on[i + 2] = W[17 * L + l]
                        i += V3
