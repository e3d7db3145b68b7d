"""Numba kernels behind :mod:`meteor_anim.runtime.jobs` (optional: jobs fall back to numpy).

Importing this module raises ImportError when numba is missing or disabled
(``NUMBA_DISABLE_JIT=1``), which is how :mod:`jobs` decides to use its numpy path.

The kernels trust shapes and dtypes (the jobs check those) but check the *values*
whose checking would cost a pass over the data in numpy (key indices, alphas, parents,
weights): they return 0 when all is well, else ``1 + index`` of the first bad item,
and the job turns that into a :class:`~meteor_anim.runtime.jobs.JobError`.

Everything is single-threaded (no ``parallel=True``): the speed targets are for one
core, and a caller that wants more cores can split the character axis itself.
``error_model="numpy"`` drops the per-division zero checks so loops vectorise.
"""
from __future__ import annotations

import math
from typing import Literal, Set, TypedDict

import numba
import numpy as np
from numba import njit

from . import _numba_cache
from ._simd import gather_keys, scatter_lanes, scatter_matrices

_numba_cache.install()   # compiled kernels in the per-user cache, not in site-packages

# numba.config fills its settings in from the environment at run time: not in its stubs
if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # pure-Python kernels would be slower than numpy
    raise ImportError("numba JIT disabled (NUMBA_DISABLE_JIT=1)")


class _JitOptions(TypedDict):
    cache: bool
    fastmath: Set[str]
    error_model: Literal["python", "numpy"]
    nogil: bool


# "contract" lets LLVM fuse multiply-adds (FMA): same or better rounding, no reassociation.
_JIT: _JitOptions = dict(cache=True, fastmath={"contract"}, error_model="numpy", nogil=True)
# The lane kernels also run without numba's reference counting (``_nrt=False``): they
# allocate nothing, and views of their arguments (slices, reshapes) need no counts.  With
# it, every call of an inlined helper taking arrays costs a few ``NRT_incref``/``decref``
# calls (each behind a ``vzeroupper``) per node and block: measured, 0.2 -> 0.38 ms a tick.
# (a private numba option, not in its type stubs)
_lane_kernel = njit(**_JIT, _nrt=False)  # type: ignore[call-overload]


# --------------------------------------------------------------------------------------
# sample: shortest-arc slerp of rotations, lerp of translations
# --------------------------------------------------------------------------------------
_U1, _U2, _U3, _U4, _U5, _U6 = (np.float32(1.0 / (i * (2 * i + 1))) for i in range(1, 7))
_V1, _V2, _V3, _V4, _V5, _V6 = (np.float32(i / (2 * i + 1)) for i in range(1, 7))


@njit(inline="always", **_JIT)
def _slerp_weight(t, x):
    """``sin(t th) / sin(th)`` for ``x = cos(th) - 1``, as a series in x.

    The ratio is analytic in ``cos th`` (a Chebyshev-like function of the second kind);
    its Taylor coefficients at ``cos th = 1`` satisfy ``b_i = b_{i-1} (t^2 - i^2) / (i (2i+1))``
    with ``b_0 = t`` (D. Eberly, "A fast and accurate algorithm for computing SLERP").  On
    a half arc ``|x| <= 0.293``, where six terms are exact to float32 (< 5e-8 rad), so a
    short polynomial replaces acos and two sines -- and vectorises."""
    t2 = t * t
    one = np.float32(1.0)
    acc = one + (t2 * _U6 - _V6) * x
    acc = one + (t2 * _U5 - _V5) * x * acc
    acc = one + (t2 * _U4 - _V4) * x * acc
    acc = one + (t2 * _U3 - _V3) * x * acc
    acc = one + (t2 * _U2 - _V2) * x * acc
    acc = one + (t2 * _U1 - _V1) * x * acc
    return t * acc


# Full arc: the same series on the whole arc, eight terms with the last one's coefficients
# scaled by Eberly's mu (it absorbs the truncated tail), for pairs whose rotations differ by
# at most 90 degrees (the gate is in :mod:`._simd`): measured against float64 slerp, 1.2e-7
# at 90 degrees (the half arc: 1.5e-7).  The nested form ``t (1 + c1 x (1 + c2 x (...)))``
# with ``c_i = t^2 u_i - v_i`` depends on ``t`` only, which is per character: so each lane's
# polynomial ``sum_k beta_k x^k`` (``beta_k = t c_1 ... c_k``) is
# computed once per block (:func:`_block_lanes`) and a node pays 8 multiply-adds a weight.
_MU = 1.85298109240830
_FULL_U = np.array([1.0 / (i * (2 * i + 1)) for i in range(1, 8)] + [_MU / (8 * 17)])
_FULL_V = np.array([i / (2 * i + 1) for i in range(1, 8)] + [_MU * 8 / 17])
_U1f, _U2f, _U3f, _U4f, _U5f, _U6f, _U7f, _U8f = (np.float32(u) for u in _FULL_U)
_V1f, _V2f, _V3f, _V4f, _V5f, _V6f, _V7f, _V8f = (np.float32(v) for v in _FULL_V)
#: ``lanes`` rows: 0..2 half-arc parameter, half selector, alpha; 3..11 the full-arc
#: coefficients beta_0..8 of weight a (at 1 - alpha), 12..20 of weight b (at alpha)
LANE_ROWS = 21


@njit(inline="always", **_JIT)
def _full_arc_coefficients(Lf, row, side):
    """Every lane's ``beta_0..8`` of ``sin(t th) / sin(th)`` in powers of ``x = cos th - 1``
    into ``Lf[(row + k) * FK_BLOCK + lane]``, for ``t`` = alpha (``side`` 1) or 1 - alpha
    (0), alpha from row 2: all 16 lanes at once, so the eight products are eight vector
    multiplies (per lane, in float64, they were 10% of the tick).  In float32 ``beta_k``
    loses a few ulp, weighed by ``|x|^k <= 0.29^k`` in the sum."""
    CB = FK_BLOCK
    one = np.float32(1.0)
    sd = np.float32(side)
    for cc in range(CB):              # unrolled: a loop over the 8 terms measured 3-5% slower
        a = Lf[2 * CB + cc]
        t = sd * a + (one - sd) * (one - a)
        t2 = t * t
        Lf[row * CB + cc] = t
        b = t * (t2 * _U1f - _V1f)
        Lf[(row + 1) * CB + cc] = b
        b = b * (t2 * _U2f - _V2f)
        Lf[(row + 2) * CB + cc] = b
        b = b * (t2 * _U3f - _V3f)
        Lf[(row + 3) * CB + cc] = b
        b = b * (t2 * _U4f - _V4f)
        Lf[(row + 4) * CB + cc] = b
        b = b * (t2 * _U5f - _V5f)
        Lf[(row + 5) * CB + cc] = b
        b = b * (t2 * _U6f - _V6f)
        Lf[(row + 6) * CB + cc] = b
        b = b * (t2 * _U7f - _V7f)
        Lf[(row + 7) * CB + cc] = b
        b = b * (t2 * _U8f - _V8f)
        Lf[(row + 8) * CB + cc] = b


@njit(inline="always", **_JIT)
def _full_arc_weight(Lf, row, cc, x):
    """The weight of Horner's rule on a lane's coefficients (rows ``row .. row+8``)."""
    CB = FK_BLOCK
    acc = Lf[(row + 8) * CB + cc]
    acc = acc * x + Lf[(row + 7) * CB + cc]
    acc = acc * x + Lf[(row + 6) * CB + cc]
    acc = acc * x + Lf[(row + 5) * CB + cc]
    acc = acc * x + Lf[(row + 4) * CB + cc]
    acc = acc * x + Lf[(row + 3) * CB + cc]
    acc = acc * x + Lf[(row + 2) * CB + cc]
    acc = acc * x + Lf[(row + 1) * CB + cc]
    return acc * x + Lf[row * CB + cc]


@njit(inline="always", **_JIT)
def _slerp_weights_full(d, na, nb, Lf, cc):
    """The weights ``(wa, wb)`` of ``out = wa a + wb b`` on the full arc, normalised: with
    ``|wa a + wb b'|^2 = 1 + O(1e-7)``, ``1/sqrt(n)`` to first order, ``1.5 - n/2``, is
    exact to ~1e-14 and costs one multiply-add instead of a square root and a divide."""
    one = np.float32(1.0)
    two = np.float32(2.0)
    sg = math.copysign(one, d + np.float32(0.0))   # shortest arc: b' = sg * b (-0 counts as +0)
    d = d * sg
    x = d - one
    wa = _full_arc_weight(Lf, 3, cc, x)
    wb = _full_arc_weight(Lf, 12, cc, x)
    n2 = wa * wa * na + wb * wb * nb + two * wa * wb * d
    r = np.float32(1.5) - np.float32(0.5) * n2
    return wa * r, wb * r * sg


@njit(inline="always", **_JIT)
def _slerp_weights_half(d, na, nb, tp, sa):
    """The normalised weights ``(wa, wb)`` of ``out = wa a + wb b`` for keys with dot ``d``
    and squared norms ``na``/``nb`` on the half arc: ``tp`` along half ``sa`` (1: a -> m,
    0: m -> b', with ``m`` the normalised midpoint, the exact slerp at 0.5)."""
    one = np.float32(1.0)
    two = np.float32(2.0)
    zero = np.float32(0.0)
    tiny = np.float32(1e-30)
    sg = math.copysign(one, d + zero)          # shortest arc: b' = sg * b (-0 counts as +0)
    d = d * sg
    sm = one - sa
    inv = one / math.sqrt(max(na + nb + two * d, tiny))   # 1 / |a + b'|
    x = (one + d) * inv - one                  # cos(half arc) - 1, in [-0.293, 0]
    c1w = _slerp_weight(tp, x)
    c0w = _slerp_weight(one - tp, x)
    # first half: c0 a + c1 m; second half: c0 m + c1 b'; with m = (a + b') inv
    wa = sa * (c0w + c1w * inv) + sm * (c0w * inv)
    wb = sa * (c1w * inv) + sm * (c0w * inv + c1w)
    r = one / math.sqrt(max(wa * wa * na + wb * wb * nb + two * wa * wb * d, tiny))
    return wa * r, wb * r * sg


@njit(inline="always", **_JIT)
def _bad_key(key_a, key_b, alpha, K):  # pragma: no cover - compiled
    """1 + the first character whose keys are outside the bank or alpha outside [0, 1]; 0 if none."""
    for c in range(key_a.shape[0]):
        a = key_a[c]
        b = key_b[c]
        t = alpha[c]
        if a < 0 or a >= K or b < 0 or b >= K or not (t >= 0.0 and t <= 1.0):
            return c + 1
    return 0


# --------------------------------------------------------------------------------------
# local_to_model: forward kinematics
# --------------------------------------------------------------------------------------
@njit(**_JIT)
def check_parents(parents):
    """0 if ``-1 <= parents[i] < i`` for all i, else 1 + the first bad i."""
    for i in range(parents.shape[0]):
        p = parents[i]
        if p < -1 or p >= i:
            return i + 1
    return 0


@_lane_kernel
def local_to_model_kernel(parents, lr, lt, root_rot, root_trans, has_root, wr, wp, wm, want_mat):
    """World rotations/positions of every node; optional 4x4 matrices (column vectors).

    Per character the node loop only composes with the parent (roots, rare, take the
    branch); matrices, when wanted, are filled by a second loop over the rows just
    written, so the common path stays short."""
    bad = check_parents(parents)
    if bad:
        return bad
    C = lr.shape[0]
    N = lr.shape[1]
    two = np.float32(2.0)
    for c in range(C):
        L = lr[c]
        T = lt[c]
        R = wr[c]
        P = wp[c]
        for n in range(N):
            p = parents[n]
            bw = L[n, 0]; bx = L[n, 1]; by = L[n, 2]; bz = L[n, 3]
            vx = T[n, 0]; vy = T[n, 1]; vz = T[n, 2]
            if p >= 0:
                aw = R[p, 0]; ax = R[p, 1]; ay = R[p, 2]; az = R[p, 3]
                ox = P[p, 0]; oy = P[p, 1]; oz = P[p, 2]
            elif has_root:
                aw = root_rot[c, 0]; ax = root_rot[c, 1]; ay = root_rot[c, 2]; az = root_rot[c, 3]
                ox = root_trans[c, 0]; oy = root_trans[c, 1]; oz = root_trans[c, 2]
            else:
                R[n, 0] = bw; R[n, 1] = bx; R[n, 2] = by; R[n, 3] = bz
                P[n, 0] = vx; P[n, 1] = vy; P[n, 2] = vz
                continue
            R[n, 0] = aw * bw - ax * bx - ay * by - az * bz
            R[n, 1] = aw * bx + ax * bw + ay * bz - az * by
            R[n, 2] = aw * by - ax * bz + ay * bw + az * bx
            R[n, 3] = aw * bz + ax * by - ay * bx + az * bw
            # rotate v by the parent: v + w t + u x t with t = 2 u x v
            tx = two * (ay * vz - az * vy)
            ty = two * (az * vx - ax * vz)
            tz = two * (ax * vy - ay * vx)
            P[n, 0] = ox + vx + aw * tx + (ay * tz - az * ty)
            P[n, 1] = oy + vy + aw * ty + (az * tx - ax * tz)
            P[n, 2] = oz + vz + aw * tz + (ax * ty - ay * tx)
        if want_mat:
            _fill_matrices(R, P, wm[c])
    return 0


#: characters per block of the structure-of-arrays forward-kinematics kernel (one AVX-512 register)
FK_BLOCK = 16


@_lane_kernel
def local_to_model_blocked(parents, lr, lt, root_rot, root_trans, has_root, wr, wp, wm, want_mat, S):
    """:func:`local_to_model_kernel` for many characters, vectorised over characters.

    Blocks of FK_BLOCK characters are transposed into ``S`` (N, 14, FK_BLOCK): rows 0..6
    the local rotation/translation, 7..13 the world ones, characters innermost; the
    node loop then composes whole blocks with their parents in SIMD lanes, and the
    results are transposed back (with matrices computed on the way out)."""
    bad = check_parents(parents)
    if bad:
        return bad
    C = lr.shape[0]
    N = lr.shape[1]
    CB = FK_BLOCK
    two = np.float32(2.0)
    one = np.float32(1.0)
    zero = np.float32(0.0)
    for c0 in range(0, C, CB):
        nb = min(CB, C - c0)
        for n in range(N):                      # lanes past the last character: identity
            Sn = S[n]
            for cc in range(nb, CB):
                Sn[0, cc] = one
                for j in range(1, 7):
                    Sn[j, cc] = zero
        for cc in range(nb):
            L = lr[c0 + cc]
            T = lt[c0 + cc]
            for n in range(N):
                Sn = S[n]
                Sn[0, cc] = L[n, 0]; Sn[1, cc] = L[n, 1]; Sn[2, cc] = L[n, 2]; Sn[3, cc] = L[n, 3]
                Sn[4, cc] = T[n, 0]; Sn[5, cc] = T[n, 1]; Sn[6, cc] = T[n, 2]
        for n in range(N):
            p = parents[n]
            Sn = S[n]
            if p < 0:
                if has_root:
                    for cc in range(nb):     # rare: roots compose with the placement, lane by lane
                        c = c0 + cc
                        aw = root_rot[c, 0]; ax = root_rot[c, 1]; ay = root_rot[c, 2]; az = root_rot[c, 3]
                        bw = Sn[0, cc]; bx = Sn[1, cc]; by = Sn[2, cc]; bz = Sn[3, cc]
                        vx = Sn[4, cc]; vy = Sn[5, cc]; vz = Sn[6, cc]
                        Sn[7, cc] = aw * bw - ax * bx - ay * by - az * bz
                        Sn[8, cc] = aw * bx + ax * bw + ay * bz - az * by
                        Sn[9, cc] = aw * by - ax * bz + ay * bw + az * bx
                        Sn[10, cc] = aw * bz + ax * by - ay * bx + az * bw
                        tx = two * (ay * vz - az * vy)
                        ty = two * (az * vx - ax * vz)
                        tz = two * (ax * vy - ay * vx)
                        Sn[11, cc] = root_trans[c, 0] + vx + aw * tx + (ay * tz - az * ty)
                        Sn[12, cc] = root_trans[c, 1] + vy + aw * ty + (az * tx - ax * tz)
                        Sn[13, cc] = root_trans[c, 2] + vz + aw * tz + (ax * ty - ay * tx)
                    for cc in range(nb, CB):
                        for j in range(7):
                            Sn[7 + j, cc] = Sn[j, cc]
                else:
                    for cc in range(CB):
                        Sn[7, cc] = Sn[0, cc]; Sn[8, cc] = Sn[1, cc]; Sn[9, cc] = Sn[2, cc]
                        Sn[10, cc] = Sn[3, cc]; Sn[11, cc] = Sn[4, cc]; Sn[12, cc] = Sn[5, cc]
                        Sn[13, cc] = Sn[6, cc]
                continue
            Sp = S[p]
            for cc in range(CB):
                bw = Sn[0, cc]; bx = Sn[1, cc]; by = Sn[2, cc]; bz = Sn[3, cc]
                vx = Sn[4, cc]; vy = Sn[5, cc]; vz = Sn[6, cc]
                aw = Sp[7, cc]; ax = Sp[8, cc]; ay = Sp[9, cc]; az = Sp[10, cc]
                Sn[7, cc] = aw * bw - ax * bx - ay * by - az * bz
                Sn[8, cc] = aw * bx + ax * bw + ay * bz - az * by
                Sn[9, cc] = aw * by - ax * bz + ay * bw + az * bx
                Sn[10, cc] = aw * bz + ax * by - ay * bx + az * bw
                tx = two * (ay * vz - az * vy)
                ty = two * (az * vx - ax * vz)
                tz = two * (ax * vy - ay * vx)
                Sn[11, cc] = Sp[11, cc] + vx + aw * tx + (ay * tz - az * ty)
                Sn[12, cc] = Sp[12, cc] + vy + aw * ty + (az * tx - ax * tz)
                Sn[13, cc] = Sp[13, cc] + vz + aw * tz + (ax * ty - ay * tx)
        for cc in range(nb):
            R = wr[c0 + cc]
            P = wp[c0 + cc]
            for n in range(N):
                Sn = S[n]
                R[n, 0] = Sn[7, cc]; R[n, 1] = Sn[8, cc]; R[n, 2] = Sn[9, cc]; R[n, 3] = Sn[10, cc]
                P[n, 0] = Sn[11, cc]; P[n, 1] = Sn[12, cc]; P[n, 2] = Sn[13, cc]
            if want_mat:
                _fill_matrices(R, P, wm[c0 + cc])
    return 0


# --------------------------------------------------------------------------------------
# sample_to_model: sample and forward kinematics fused
# --------------------------------------------------------------------------------------
#: scratch rows per node of :func:`sample_to_model_kernel`
FUSED_ROWS = 19


@njit(inline="always", **_JIT)
def _block_lanes(key_a, key_b, alpha, c0, N, lanes, Lf, of):
    """Each lane's slerp parameters (``lanes`` rows 0..2: half-arc parameter, half selector,
    alpha) and key row offsets (``of``, flat (4, LANES): rotation rows of key a, key b,
    translation rows of a, b) for the block of characters from ``c0``; lanes past the
    last character repeat it."""
    CB = FK_BLOCK
    C = key_a.shape[0]
    one = np.float32(1.0)
    two = np.float32(2.0)
    zero = np.float32(0.0)
    half = np.float32(0.5)
    for cc in range(CB):
        c = min(c0 + cc, C - 1)
        t = alpha[c]
        lo = t <= half
        lanes[2, cc] = t
        lanes[0, cc] = two * t if lo else two * t - one
        lanes[1, cc] = one if lo else zero
        a = key_a[c]
        b = key_b[c]
        of[cc] = a * 4 * N; of[CB + cc] = b * 4 * N; of[2 * CB + cc] = a * 3 * N; of[3 * CB + cc] = b * 3 * N
    _full_arc_coefficients(Lf, 3, 0)
    _full_arc_coefficients(Lf, 12, 1)


@njit(inline="always", **_JIT)
def _slerp_lanes(Sn, lanes, Lf):
    """Slerp one node of a block in its lanes: keys a (rows 0..3) and b (4..7) of the
    scratch ``Sn`` into the local rotation (rows 0..3), on the full arc when the gather's
    gate (row 18, lane 0) says all 16 pairs may take it, else on the half arc."""
    CB = FK_BLOCK
    l_t = lanes[0]
    l_sa = lanes[1]
    if Sn[18 * CB] != np.float32(0.0):
        for cc in range(CB):
            aw = Sn[0 * CB + cc]; ax = Sn[1 * CB + cc]; ay = Sn[2 * CB + cc]; az = Sn[3 * CB + cc]
            bw = Sn[4 * CB + cc]; bx = Sn[5 * CB + cc]; by = Sn[6 * CB + cc]; bz = Sn[7 * CB + cc]
            wa, wb = _slerp_weights_full(aw * bw + ax * bx + ay * by + az * bz, aw * aw + ax * ax + ay * ay + az * az,
                                         bw * bw + bx * bx + by * by + bz * bz, Lf, cc)
            Sn[0 * CB + cc] = wa * aw + wb * bw
            Sn[1 * CB + cc] = wa * ax + wb * bx
            Sn[2 * CB + cc] = wa * ay + wb * by
            Sn[3 * CB + cc] = wa * az + wb * bz
    else:
        for cc in range(CB):
            aw = Sn[0 * CB + cc]; ax = Sn[1 * CB + cc]; ay = Sn[2 * CB + cc]; az = Sn[3 * CB + cc]
            bw = Sn[4 * CB + cc]; bx = Sn[5 * CB + cc]; by = Sn[6 * CB + cc]; bz = Sn[7 * CB + cc]
            wa, wb = _slerp_weights_half(aw * bw + ax * bx + ay * by + az * bz, aw * aw + ax * ax + ay * ay + az * az,
                                         bw * bw + bx * bx + by * by + bz * bz, l_t[cc], l_sa[cc])
            Sn[0 * CB + cc] = wa * aw + wb * bw
            Sn[1 * CB + cc] = wa * ax + wb * bx
            Sn[2 * CB + cc] = wa * ay + wb * by
            Sn[3 * CB + cc] = wa * az + wb * bz


@_lane_kernel
def sample_kernel(rot3, trans3, key_a, key_b, alpha, out_rot3, out_trans3, S, lanes, offs):
    """Local poses from keys ``key_a``/``key_b`` of the bank at ``alpha``: the fused
    kernel's lanes without its forward kinematics, one node at a time (the same code, so
    the two jobs give the same bits).

    ``rot3`` (K,N,4), ``trans3`` (K,N,3), ``out_rot3`` (C,N,4), ``out_trans3`` (C,N,3)
    C-contiguous; ``S`` (FUSED_ROWS * FK_BLOCK,), ``lanes`` (LANE_ROWS, FK_BLOCK), ``offs``
    (4, FK_BLOCK) int64 scratch.  Returns 0, or ``1 + c`` for the first bad key or alpha."""
    K = rot3.shape[0]
    N = rot3.shape[1]
    C = key_a.shape[0]
    bad = _bad_key(key_a, key_b, alpha, K)
    if bad:
        return bad
    rot = rot3.reshape(rot3.size)
    trans = trans3.reshape(trans3.size)
    lr = out_rot3.reshape(out_rot3.size)
    lt = out_trans3.reshape(out_trans3.size)
    CB = FK_BLOCK
    of = offs.reshape(4 * CB)
    l_al = lanes[2]
    Lf = lanes.reshape(lanes.size)
    for c0 in range(0, C, CB):
        nb = min(CB, C - c0)
        _block_lanes(key_a, key_b, alpha, c0, N, lanes, Lf, of)
        for n in range(N):
            S[18 * CB] = gather_keys(rot, trans, of, l_al, n, S, n == N - 1)
            _slerp_lanes(S, lanes, Lf)
            scatter_lanes(S, 4, lr, c0 * 4 * N, 4 * N, n, 4, nb, n == N - 1)
            scatter_lanes(S[8 * CB:], 3, lt, c0 * 3 * N, 3 * N, n, 3, nb, n == N - 1)
    return 0


@_lane_kernel
def sample_to_model_kernel(parents, rot3, trans3, key_a, key_b, alpha, root_rot, root_trans, has_root,
                           wr3, wp3, lr3, lt3, want_local, S, lanes, offs, wm4, want_mat):
    """:func:`sample_kernel` then :func:`local_to_model_blocked` in one pass per block.

    Returns 0, ``1 + c`` for the first bad character (key or alpha), or ``-(1 + i)`` for
    the first bad parent.  Blocks of FK_BLOCK characters go through ``S`` (N, FUSED_ROWS * FK_BLOCK),
    one lane per character, row j of node n at ``S[n, j * FK_BLOCK + lane]``: rows 0..3 key
    a's rotation (then the local rotation), 4..7 key b's, 8..10 the local translation
    (lerped while gathering), 11..14 the world rotation, 15..17 the world position, row 18
    lane 0 the gather's full-arc gate.

    Keys come into the lanes through :mod:`._simd` (one vector load per lane, key and
    array, and a shuffle tree, not a scalar load and store per float).  A block's lanes past the last
    character repeat the last one (their results are not written).  Per node the slerp
    runs in SIMD lanes and its result is at once composed with the parent's world
    transform (the parent comes earlier), so local poses never leave L1; results go back
    to the (C-contiguous) outputs through :func:`._simd.scatter_lanes`: world rotations
    and positions, the local pose when ``want_local``, and (C,N,4,4) model matrices when
    ``want_mat`` (:func:`._simd.scatter_matrices`, from the world rows).  ``lanes``
    (LANE_ROWS, FK_BLOCK): each lane's slerp parameters (see LANE_ROWS), ``offs``
    (4, FK_BLOCK) int64 its key rows' offsets.  The slerp is :func:`sample_kernel`'s (the
    same inlined code) and the forward kinematics :func:`local_to_model_blocked`'s,
    operation for operation.

    Rows are flat offsets from the compile-time constant FK_BLOCK (not ``S[n, j, lane]``,
    whose runtime strides leave LLVM unable to prove that rows do not overlap): so the
    lane loops vectorise -- measured, the 2-D layout ran this kernel at half the speed."""
    bad = check_parents(parents)
    if bad:
        return -bad
    K = rot3.shape[0]
    N = rot3.shape[1]
    C = key_a.shape[0]
    rot = rot3.reshape(rot3.size)
    trans = trans3.reshape(trans3.size)
    wr = wr3.reshape(wr3.size)
    wp = wp3.reshape(wp3.size)
    lr = lr3.reshape(lr3.size)
    lt = lt3.reshape(lt3.size)
    wm = wm4.reshape(wm4.size)
    CB = FK_BLOCK
    two = np.float32(2.0)
    bad = _bad_key(key_a, key_b, alpha, K)
    if bad:
        return bad
    l_al = lanes[2]
    Lf = lanes.reshape(lanes.size)
    of = offs.reshape(4 * CB)      # each lane's rows: rotation of key a, of key b, translation of a, of b
    for c0 in range(0, C, CB):
        nb = min(CB, C - c0)
        _block_lanes(key_a, key_b, alpha, c0, N, lanes, Lf, of)
        for n in range(N):                      # both keys into lanes, translations lerped
            S[n, 18 * CB] = gather_keys(rot, trans, of, l_al, n, S[n], n == N - 1)
        for n in range(N):
            Sn = S[n]
            _slerp_lanes(Sn, lanes, Lf)
            p = parents[n]
            if p < 0:
                if has_root:
                    for cc in range(CB):     # rare: roots compose with the placement, lane by lane
                        c = min(c0 + cc, C - 1)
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
        # in node order (see scatter_lanes' width 3); one loop per output, so the rare
        # ones do not weigh on the common loop's code (measured: a branch to the inlined
        # matrix code inside it doubled its time)
        for n in range(N):
            Sn = S[n]
            scatter_lanes(Sn[11 * CB:], 4, wr, c0 * 4 * N, 4 * N, n, 4, nb, n == N - 1)
            scatter_lanes(Sn[15 * CB:], 3, wp, c0 * 3 * N, 3 * N, n, 3, nb, n == N - 1)
        if want_local:
            for n in range(N):
                Sn = S[n]
                scatter_lanes(Sn, 4, lr, c0 * 4 * N, 4 * N, n, 4, nb, n == N - 1)
                scatter_lanes(Sn[8 * CB:], 3, lt, c0 * 3 * N, 3 * N, n, 3, nb, n == N - 1)
        if want_mat:
            for n in range(N):                  # each lane's matrix, two rows a store
                scatter_matrices(S[n], wm, (c0 * N + n) * 16, 16 * N, nb)
    return 0


@njit(inline="always", **_JIT)
def _fill_matrices(R, P, Mc):
    """(N,4,4) column-vector matrices from world rotations R (N,4) and positions P (N,3)."""
    two = np.float32(2.0)
    one = np.float32(1.0)
    zero = np.float32(0.0)
    for n in range(R.shape[0]):
        qw = R[n, 0]; qx = R[n, 1]; qy = R[n, 2]; qz = R[n, 3]
        s = qw * qw + qx * qx + qy * qy + qz * qz
        s = two / s if s > zero else zero
        xx = s * qx * qx; yy = s * qy * qy; zz = s * qz * qz
        xy = s * qx * qy; xz = s * qx * qz; yz = s * qy * qz
        wx = s * qw * qx; wy = s * qw * qy; wz = s * qw * qz
        m = Mc[n]
        m[0, 0] = one - (yy + zz); m[0, 1] = xy - wz; m[0, 2] = xz + wy; m[0, 3] = P[n, 0]
        m[1, 0] = xy + wz; m[1, 1] = one - (xx + zz); m[1, 2] = yz - wx; m[1, 3] = P[n, 1]
        m[2, 0] = xz - wy; m[2, 1] = yz + wx; m[2, 2] = one - (xx + yy); m[2, 3] = P[n, 2]
        m[3, 0] = zero; m[3, 1] = zero; m[3, 2] = zero; m[3, 3] = one


# --------------------------------------------------------------------------------------
# blend
# --------------------------------------------------------------------------------------
@_lane_kernel
def blend_kernel(rot, trans, weights, out_rot, out_trans):
    """Weighted blend of L layers, hemisphere-corrected against layer 0; weights (L,C,N)."""
    L = rot.shape[0]
    C = rot.shape[1]
    N = rot.shape[2]
    zero = np.float32(0.0)
    for c in range(C):
        for n in range(N):
            total = 0.0
            for l in range(L):
                w = weights[l, c, n]
                if not (w >= zero and w < np.inf):
                    return c + 1
                total += w
            rw = rot[0, c, n, 0]; rx = rot[0, c, n, 1]; ry = rot[0, c, n, 2]; rz = rot[0, c, n, 3]
            if total <= 0.0:
                out_rot[c, n, 0] = rw; out_rot[c, n, 1] = rx; out_rot[c, n, 2] = ry; out_rot[c, n, 3] = rz
                for j in range(3):
                    out_trans[c, n, j] = trans[0, c, n, j]
                continue
            sw = 0.0; sx = 0.0; sy = 0.0; sz = 0.0
            tx = 0.0; ty = 0.0; tz = 0.0
            for l in range(L):
                w = weights[l, c, n] / total
                qw = rot[l, c, n, 0]; qx = rot[l, c, n, 1]; qy = rot[l, c, n, 2]; qz = rot[l, c, n, 3]
                if qw * rw + qx * rx + qy * ry + qz * rz < 0:
                    w = -w
                sw += w * qw; sx += w * qx; sy += w * qy; sz += w * qz
                w = abs(w)
                tx += w * trans[l, c, n, 0]; ty += w * trans[l, c, n, 1]; tz += w * trans[l, c, n, 2]
            s = sw * sw + sx * sx + sy * sy + sz * sz
            if s > 1e-24:
                inv = 1.0 / math.sqrt(s)
                out_rot[c, n, 0] = sw * inv; out_rot[c, n, 1] = sx * inv
                out_rot[c, n, 2] = sy * inv; out_rot[c, n, 3] = sz * inv
            else:  # layers cancelled out (possible only with weight 0 on layer 0)
                out_rot[c, n, 0] = rw; out_rot[c, n, 1] = rx; out_rot[c, n, 2] = ry; out_rot[c, n, 3] = rz
            out_trans[c, n, 0] = tx; out_trans[c, n, 1] = ty; out_trans[c, n, 2] = tz
    return 0
