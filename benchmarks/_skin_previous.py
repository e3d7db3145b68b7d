"""The skinning kernel as it was before issue 16 (scalar, character-major, a zero-weight
test per influence), kept here only so bench_runtime.py can measure the new kernel against
it in the same run.  Not part of the package."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, fastmath={"contract"}, error_model="numpy", nogil=True)


@njit(**_JIT)
def skin_kernel(pos, nrm, has_nrm, idx, wt, mats, out_pos, out_nrm):
    """Linear blend skinning, one character after the other.

    ``wt`` is already normalised (zero weights are skipped); ``mats`` (C,B,4,4) are
    skinning matrices (rows 0..2 used).  Character-major order writes each (V,3) output
    row sequentially while that character's B matrices sit in L1.  (A variant vectorised
    over characters computed faster but lost it all transposing its results back into
    the (C,V,3) layout; measured, this scalar loop was as fast and far simpler.)"""
    C = mats.shape[0]
    V = pos.shape[0]
    K = idx.shape[1]
    zero = np.float32(0.0)
    one = np.float32(1.0)
    for c in range(C):
        M = mats[c]
        for v in range(V):
            m00 = zero; m01 = zero; m02 = zero; m03 = zero
            m10 = zero; m11 = zero; m12 = zero; m13 = zero
            m20 = zero; m21 = zero; m22 = zero; m23 = zero
            for k in range(K):
                w = wt[v, k]
                if w != zero:
                    b = idx[v, k]
                    m00 += w * M[b, 0, 0]; m01 += w * M[b, 0, 1]; m02 += w * M[b, 0, 2]; m03 += w * M[b, 0, 3]
                    m10 += w * M[b, 1, 0]; m11 += w * M[b, 1, 1]; m12 += w * M[b, 1, 2]; m13 += w * M[b, 1, 3]
                    m20 += w * M[b, 2, 0]; m21 += w * M[b, 2, 1]; m22 += w * M[b, 2, 2]; m23 += w * M[b, 2, 3]
            x = pos[v, 0]; y = pos[v, 1]; z = pos[v, 2]
            out_pos[c, v, 0] = m00 * x + m01 * y + m02 * z + m03
            out_pos[c, v, 1] = m10 * x + m11 * y + m12 * z + m13
            out_pos[c, v, 2] = m20 * x + m21 * y + m22 * z + m23
            if has_nrm:
                x = nrm[v, 0]; y = nrm[v, 1]; z = nrm[v, 2]
                nx = m00 * x + m01 * y + m02 * z
                ny = m10 * x + m11 * y + m12 * z
                nz = m20 * x + m21 * y + m22 * z
                s = nx * nx + ny * ny + nz * nz
                inv = one / math.sqrt(s) if s > zero else zero
                out_nrm[c, v, 0] = nx * inv; out_nrm[c, v, 1] = ny * inv; out_nrm[c, v, 2] = nz * inv


