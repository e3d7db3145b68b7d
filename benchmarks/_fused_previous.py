"""The fused sample_to_model kernel as it was before issue 16's lane transposes (a frozen
copy, used only by ``bench_runtime.py`` as the same-run baseline of ``sample_fk_fused_ms``):
keys gathered into the SIMD lanes and results scattered back with one scalar load and
store per float.  Call :func:`run` with the arguments of the job's plain-array path."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from meteor_anim.runtime._kernels import _JIT, FK_BLOCK, _bad_key, _slerp_weight, check_parents

FUSED_ROWS = 18   # this kernel's scratch rows per node (today's kernel has its own)

_NO = np.zeros((0, 0, 4), np.float32), np.zeros((0, 0, 3), np.float32), np.zeros((0, 0, 4, 4), np.float32)


_SCRATCH: dict = {}


def run(parents, rot, trans, ka, kb, alpha, wr, wp, wm=None):  # type: ignore[no-untyped-def]
    """World rotations/positions (and matrices into ``wm`` when given) the previous way."""
    n = rot.shape[1]
    c = ka.shape[0]
    S = _SCRATCH.get(n)
    if S is None:
        S = _SCRATCH[n] = np.empty((n, FUSED_ROWS * FK_BLOCK), np.float32)
    lanes = np.empty((2, FK_BLOCK), np.float32)
    mt = np.empty(9 * FK_BLOCK, np.float32)
    root = np.zeros((c, 4), np.float32), np.zeros((c, 3), np.float32)
    previous_fused_kernel(parents, rot, trans, ka, kb, alpha, root[0], root[1], False, wr, wp, _NO[0], _NO[1],
                          False, S, lanes, _NO[2] if wm is None else wm, wm is not None, mt)


@njit(**_JIT)
def previous_fused_kernel(parents, rot3, trans3, key_a, key_b, alpha, root_rot, root_trans, has_root,
                           wr, wp, lr, lt, want_local, S, lanes, wm, want_mat, mt):
    """:func:`sample_kernel` then :func:`local_to_model_blocked` in one pass per block.

    Returns 0, ``1 + c`` for the first bad character (key or alpha), or ``-(1 + i)`` for
    the first bad parent.  Blocks of FK_BLOCK characters go through ``S`` (N, 18 * FK_BLOCK),
    one lane per character, row j of node n at ``S[n, j * FK_BLOCK + lane]``: rows 0..3 key a's rotation (then the local
    rotation), 4..7 key b's, 8..10 the local translation (lerped while gathering), 11..14
    the world rotation, 15..17 the world position.  Per node the slerp runs in SIMD lanes
    and its result is at once composed with the parent's world transform (the parent
    comes earlier), so local poses never leave L1; they are written to ``lr``/``lt`` only
    when ``want_local``; 4x4 model matrices go to ``wm`` (C,N,4,4) when ``want_mat``, from
    the lanes still in scratch, in SIMD (``mt``: 9 * FK_BLOCK floats).  ``lanes`` (2, FK_BLOCK) holds each lane's half-arc parameter and
    half selector.  The arithmetic is that of the two separate kernels, operation for
    operation.

    Rows are flat offsets from the compile-time constant FK_BLOCK (not ``S[n, j, lane]``,
    whose runtime strides leave LLVM unable to prove that rows do not overlap): so the
    lane loops vectorise -- measured, the 2-D layout ran this kernel at half the speed."""
    bad = check_parents(parents)
    if bad:
        return -bad
    K = rot3.shape[0]
    N = rot3.shape[1]
    C = key_a.shape[0]
    rot = rot3.reshape((K, 4 * N))
    trans = trans3.reshape((K, 3 * N))
    CB = FK_BLOCK
    one = np.float32(1.0)
    two = np.float32(2.0)
    zero = np.float32(0.0)
    half = np.float32(0.5)
    tiny = np.float32(1e-30)
    bad = _bad_key(key_a, key_b, alpha, K)
    if bad:
        return bad
    l_t = lanes[0]
    l_sa = lanes[1]
    for c0 in range(0, C, CB):
        nb = min(CB, C - c0)
        for cc in range(CB):
            t = alpha[c0 + cc] if cc < nb else zero
            lo = t <= half
            l_t[cc] = two * t if lo else two * t - one
            l_sa[cc] = one if lo else zero
        for n in range(N):                      # lanes past the last character: identity
            Sn = S[n]
            for cc in range(nb, CB):
                Sn[0 * CB + cc] = one
                Sn[4 * CB + cc] = one
                for j in (1, 2, 3, 5, 6, 7, 8, 9, 10):
                    Sn[(j) * CB + cc] = zero
        for cc in range(nb):                    # gather both keys into lanes, lerp translations
            c = c0 + cc
            ra = rot[key_a[c]]
            rb = rot[key_b[c]]
            ta = trans[key_a[c]]
            tb = trans[key_b[c]]
            t = alpha[c]
            for n in range(N):
                Sn = S[n]
                i = 4 * n
                Sn[0 * CB + cc] = ra[i]; Sn[1 * CB + cc] = ra[i + 1]; Sn[2 * CB + cc] = ra[i + 2]; Sn[3 * CB + cc] = ra[i + 3]
                Sn[4 * CB + cc] = rb[i]; Sn[5 * CB + cc] = rb[i + 1]; Sn[6 * CB + cc] = rb[i + 2]; Sn[7 * CB + cc] = rb[i + 3]
                j = 3 * n
                va = ta[j]; vb = ta[j + 1]; vc = ta[j + 2]
                Sn[8 * CB + cc] = va + t * (tb[j] - va)
                Sn[9 * CB + cc] = vb + t * (tb[j + 1] - vb)
                Sn[10 * CB + cc] = vc + t * (tb[j + 2] - vc)
        for n in range(N):
            Sn = S[n]
            for cc in range(CB):                # slerp, as sample_kernel computes it
                aw = Sn[0 * CB + cc]; ax = Sn[1 * CB + cc]; ay = Sn[2 * CB + cc]; az = Sn[3 * CB + cc]
                bw = Sn[4 * CB + cc]; bx = Sn[5 * CB + cc]; by = Sn[6 * CB + cc]; bz = Sn[7 * CB + cc]
                d = aw * bw + ax * bx + ay * by + az * bz
                na = aw * aw + ax * ax + ay * ay + az * az
                nb2 = bw * bw + bx * bx + by * by + bz * bz
                tp = l_t[cc]
                sa = l_sa[cc]
                sm = one - sa
                sg = math.copysign(one, d + zero)
                d = d * sg
                inv = one / math.sqrt(max(na + nb2 + two * d, tiny))
                x = (one + d) * inv - one
                c1w = _slerp_weight(tp, x)
                c0w = _slerp_weight(one - tp, x)
                wa = sa * (c0w + c1w * inv) + sm * (c0w * inv)
                wb = sa * (c1w * inv) + sm * (c0w * inv + c1w)
                r = one / math.sqrt(max(wa * wa * na + wb * wb * nb2 + two * wa * wb * d, tiny))
                wa = wa * r
                wb = wb * r * sg
                Sn[0 * CB + cc] = wa * aw + wb * bw
                Sn[1 * CB + cc] = wa * ax + wb * bx
                Sn[2 * CB + cc] = wa * ay + wb * by
                Sn[3 * CB + cc] = wa * az + wb * bz
            p = parents[n]
            if p < 0:
                if has_root:
                    for cc in range(nb):     # rare: roots compose with the placement, lane by lane
                        c = c0 + cc
                        aw = root_rot[c, 0]; ax = root_rot[c, 1]; ay = root_rot[c, 2]; az = root_rot[c, 3]
                        bw = Sn[0 * CB + cc]; bx = Sn[1 * CB + cc]; by = Sn[2 * CB + cc]; bz = Sn[3 * CB + cc]
                        vx = Sn[8 * CB + cc]; vy = Sn[9 * CB + cc]; vz = Sn[10 * CB + cc]
                        Sn[11 * CB + cc] = aw * bw - ax * bx - ay * by - az * bz
                        Sn[12 * CB + cc] = aw * bx + ax * bw + ay * bz - az * by
                        Sn[13 * CB + cc] = aw * by - ax * bz + ay * bw + az * bx
                        Sn[14 * CB + cc] = aw * bz + ax * by - ay * bx + az * bw
                        tx = two * (ay * vz - az * vy)
                        ty = two * (az * vx - ax * vz)
                        tz = two * (ax * vy - ay * vx)
                        Sn[15 * CB + cc] = root_trans[c, 0] + vx + aw * tx + (ay * tz - az * ty)
                        Sn[16 * CB + cc] = root_trans[c, 1] + vy + aw * ty + (az * tx - ax * tz)
                        Sn[17 * CB + cc] = root_trans[c, 2] + vz + aw * tz + (ax * ty - ay * tx)
                    for cc in range(nb, CB):
                        for j in range(4):
                            Sn[(11 + j) * CB + cc] = Sn[(j) * CB + cc]
                        for j in range(3):
                            Sn[(15 + j) * CB + cc] = Sn[(8 + j) * CB + cc]
                else:
                    for cc in range(CB):
                        Sn[11 * CB + cc] = Sn[0 * CB + cc]; Sn[12 * CB + cc] = Sn[1 * CB + cc]; Sn[13 * CB + cc] = Sn[2 * CB + cc]
                        Sn[14 * CB + cc] = Sn[3 * CB + cc]; Sn[15 * CB + cc] = Sn[8 * CB + cc]; Sn[16 * CB + cc] = Sn[9 * CB + cc]
                        Sn[17 * CB + cc] = Sn[10 * CB + cc]
                continue
            Sp = S[p]
            for cc in range(CB):
                bw = Sn[0 * CB + cc]; bx = Sn[1 * CB + cc]; by = Sn[2 * CB + cc]; bz = Sn[3 * CB + cc]
                vx = Sn[8 * CB + cc]; vy = Sn[9 * CB + cc]; vz = Sn[10 * CB + cc]
                aw = Sp[11 * CB + cc]; ax = Sp[12 * CB + cc]; ay = Sp[13 * CB + cc]; az = Sp[14 * CB + cc]
                Sn[11 * CB + cc] = aw * bw - ax * bx - ay * by - az * bz
                Sn[12 * CB + cc] = aw * bx + ax * bw + ay * bz - az * by
                Sn[13 * CB + cc] = aw * by - ax * bz + ay * bw + az * bx
                Sn[14 * CB + cc] = aw * bz + ax * by - ay * bx + az * bw
                tx = two * (ay * vz - az * vy)
                ty = two * (az * vx - ax * vz)
                tz = two * (ax * vy - ay * vx)
                Sn[15 * CB + cc] = Sp[15 * CB + cc] + vx + aw * tx + (ay * tz - az * ty)
                Sn[16 * CB + cc] = Sp[16 * CB + cc] + vy + aw * ty + (az * tx - ax * tz)
                Sn[17 * CB + cc] = Sp[17 * CB + cc] + vz + aw * tz + (ax * ty - ay * tx)
        for cc in range(nb):
            R = wr[c0 + cc]
            P = wp[c0 + cc]
            for n in range(N):
                Sn = S[n]
                R[n, 0] = Sn[11 * CB + cc]; R[n, 1] = Sn[12 * CB + cc]; R[n, 2] = Sn[13 * CB + cc]; R[n, 3] = Sn[14 * CB + cc]
                P[n, 0] = Sn[15 * CB + cc]; P[n, 1] = Sn[16 * CB + cc]; P[n, 2] = Sn[17 * CB + cc]
            if want_local:
                LR = lr[c0 + cc]
                LT = lt[c0 + cc]
                for n in range(N):
                    Sn = S[n]
                    LR[n, 0] = Sn[0 * CB + cc]; LR[n, 1] = Sn[1 * CB + cc]; LR[n, 2] = Sn[2 * CB + cc]; LR[n, 3] = Sn[3 * CB + cc]
                    LT[n, 0] = Sn[8 * CB + cc]; LT[n, 1] = Sn[9 * CB + cc]; LT[n, 2] = Sn[10 * CB + cc]
        if want_mat:
            for n in range(N):
                _previous_lane_matrices(S[n], mt)
                for cc in range(nb):
                    m = wm[c0 + cc, n]
                    m[0, 0] = mt[cc]; m[0, 1] = mt[CB + cc]; m[0, 2] = mt[2 * CB + cc]
                    m[1, 0] = mt[3 * CB + cc]; m[1, 1] = mt[4 * CB + cc]; m[1, 2] = mt[5 * CB + cc]
                    m[2, 0] = mt[6 * CB + cc]; m[2, 1] = mt[7 * CB + cc]; m[2, 2] = mt[8 * CB + cc]
                    m[0, 3] = wp[c0 + cc, n, 0]; m[1, 3] = wp[c0 + cc, n, 1]; m[2, 3] = wp[c0 + cc, n, 2]
                    m[3, 0] = zero; m[3, 1] = zero; m[3, 2] = zero; m[3, 3] = one
    return 0


@njit(inline="always", **_JIT)
def _previous_lane_matrices(Sn, mt):  # pragma: no cover - compiled
    """The 3x3 rotation part of every lane's world matrix (rows 11..14 of a node of the
    fused scratch) into ``mt`` (9 rows of FK_BLOCK lanes): :func:`_fill_matrices`' formula,
    in SIMD lanes."""
    CB = FK_BLOCK
    two = np.float32(2.0)
    one = np.float32(1.0)
    zero = np.float32(0.0)
    for cc in range(CB):
        qw = Sn[11 * CB + cc]; qx = Sn[12 * CB + cc]; qy = Sn[13 * CB + cc]; qz = Sn[14 * CB + cc]
        s = qw * qw + qx * qx + qy * qy + qz * qz
        s = two / s if s > zero else zero
        xx = s * qx * qx; yy = s * qy * qy; zz = s * qz * qz
        xy = s * qx * qy; xz = s * qx * qz; yz = s * qy * qz
        wx = s * qw * qx; wy = s * qw * qy; wz = s * qw * qz
        mt[cc] = one - (yy + zz); mt[CB + cc] = xy - wz; mt[2 * CB + cc] = xz + wy
        mt[3 * CB + cc] = xy + wz; mt[4 * CB + cc] = one - (xx + zz); mt[5 * CB + cc] = yz - wx
        mt[6 * CB + cc] = xz - wy; mt[7 * CB + cc] = yz + wx; mt[8 * CB + cc] = one - (xx + yy)


