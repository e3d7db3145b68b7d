"""Numba skinning kernel: SIMD over 16 poses, results written as output tiles.

Layout (measured on the P0 mesh; see docs/runtime.md, "Skinning"):

- The SIMD lanes are :data:`SKIN_LANES` poses.  Per block of poses the skinning matrices
  are transposed once into ``(bone, 12, lane)`` (the 3x4 rows, poses innermost), so a
  vertex blends its k bones' rows with 12k packed loads and FMAs and no gather.
- The vertices are processed in *output tiles* of :data:`SKIN_TILE`
  consecutive vertices (in the mesh's own order).  Inside a tile they run grouped by how
  many influences they use (:func:`~meteor_anim.runtime.skin.prepare_weights` sorts them
  once, when the mesh is built), each group with straight-line code for its k.  A vertex's
  6 results (position, normal) for the 16 poses go to 6 rows of a small scratch tile; a
  full tile is then transposed in registers (16x16 shuffles) and each pose's 48
  consecutive output floats are written with three vector stores, while the output
  lines of the next tile are prefetched for writing.  Before, each vertex stored its
  results as 6 scalar stores per pose into rows V*3 floats apart: that was 60% of the time.

numba's loop vectoriser does not manage this body (the 16-lane loop needs more run-time
overlap checks than it allows, and the output transpose is shuffles it never emits), so
the hot pieces are written as numba *intrinsics* emitting LLVM IR on explicit
``<16 x float>`` vectors: :func:`_vertex_lanes`, :func:`_store_tile`, :func:`_prefetch_row`
and :func:`_load_block` (the matrices' transpose).  They live in this file because numba's
on-disk cache checks only the source file of the kernel: an edit to the butterfly they
borrow from :mod:`._simd` (``_transpose_groups``) needs this file touched (or the cache
cleared) to take effect here.
Their arithmetic is the previous kernel's, operation for operation (``w0*R0``, then
``fma(w, R, acc)``; ``fma(m02, z, fma(m00, x, m01*y)) + m03``; ``n * (1/sqrt(|n|^2))``),
so the results are bit-identical to it.  The kernel functions get the
``"min-legal-vector-width"="512"`` attribute, which lets LLVM use 512-bit registers on
CPUs (like Sapphire Rapids) whose tuning would otherwise split every vector in two;
elsewhere LLVM lowers the same vectors to what the CPU has.

Vertices with more than 4 influences (none in the game's meshes) take a plain numba
path through a small accumulator, with the same sums in the same order.
"""
from __future__ import annotations

import math
from typing import Any, List, Sequence, Tuple

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from ._kernels import _JIT
from ._checks import SKIN_TILE
from ._simd import _transpose_groups, _wide

#: poses per SIMD block (one AVX-512 register of float32)
SKIN_LANES = 16
L = SKIN_LANES
TV = SKIN_TILE                 # vertices per output tile
assert TV == L, "the output transpose is 16x16: a tile's 48 floats are three 16-lane rows"
_E = 12 * L                    # floats per bone in the transposed matrices
_ROWS = 6 * TV                 # scratch tile: 3*TV position rows, then 3*TV normal rows
_W = 18 * L                    # accumulator of the > 4 influences path
_U = np.uint64


def skin_scratch_size(num_poses: int, num_bones: int) -> int:
    """Floats of scratch :func:`skin_kernel` needs: one block of transposed matrices,
    the output tile and the accumulator of the > 4 influences path (``num_poses`` is
    kept for the callers: the size no longer depends on it)."""
    return max(num_bones, 1) * _E + _ROWS * L + _W


# --------------------------------------------------------------------------------------
# LLVM IR on <16 x float> vectors
# --------------------------------------------------------------------------------------
_F = ir.FloatType()
_V = ir.VectorType(_F, L)
_I32 = ir.IntType(32)
_I64 = ir.IntType(64)


def _c(v: int) -> Any:
    return ir.Constant(_I64, v)


def _vfn(builder: Any, name: str, nargs: int) -> Any:
    return cgutils.get_or_insert_function(builder.module, ir.FunctionType(_V, [_V] * nargs), name)


def _splat(builder: Any, s: Any) -> Any:
    v = builder.insert_element(ir.Constant(_V, ir.Undefined), s, ir.Constant(_I32, 0))
    return builder.shuffle_vector(v, ir.Constant(_V, ir.Undefined), ir.Constant(ir.VectorType(_I32, L), [0] * L))


def _vptr(builder: Any, base: Any, off: Any) -> Any:
    """``<16 x float>*`` at ``base + off`` floats (unaligned access)."""
    return builder.bitcast(builder.gep(base, [off], inbounds=True), _V.as_pointer())


def _dot3(builder: Any, fma: Any, r: Sequence[Any], x: Any, y: Any, z: Any) -> Any:
    """``r0*x + r1*y + r2*z`` fused as the previous kernel's LLVM fused it:
    ``fma(r2, z, fma(r0, x, r1*y))``."""
    return builder.call(fma, [r[2], z, builder.call(fma, [r[0], x, builder.fmul(r[1], y)])])


def _i64(context: Any, builder: Any, val: Any, ty: Any) -> Any:
    return context.cast(builder, val, ty, types.int64)


def _unpack(context: Any, builder: Any, signature: Any, args: Any, arrays: Tuple[int, ...], ints: Tuple[int, ...]
            ) -> Tuple[List[Any], List[Any]]:
    """The start of a tile intrinsic's code: the kernel marked to vectorise 16 wide (:func:`_wide`), the data
    pointers of the array arguments at positions ``arrays`` and the integer arguments at
    ``ints`` as int64."""
    _wide(builder)
    ptrs = [context.make_array(signature.args[i])(context, builder, args[i]).data for i in arrays]
    vals = [_i64(context, builder, args[i], signature.args[i]) for i in ints]
    return ptrs, vals


@intrinsic
def _vertex_lanes(typingctx, T, bones, weights, S, j, x, y, z, qx, qy, qz, has_nrm):
    """One vertex for every pose lane: blend its k bones' transposed rows (``T`` floats
    ``b*192 + e*16 + lane``), apply to the position (rows ``3j..3j+2`` of the scratch
    tile ``S``) and, with ``has_nrm``, to the normal, renormalised (rows ``48+3j..``).
    ``bones``/``weights`` are k-tuples: k is part of the type, so the code is unrolled."""
    k = len(bones)
    sig = types.void(T, bones, weights, S, j, x, y, z, qx, qy, qz, has_nrm)

    def codegen(context, builder, signature, args):
        aT, abones, aw, aS, aj, ax, ay, az, aqx, aqy, aqz, ahas = args
        _wide(builder)
        t_data = context.make_array(signature.args[0])(context, builder, aT).data
        s_data = context.make_array(signature.args[3])(context, builder, aS).data
        fma = _vfn(builder, "llvm.fmuladd.v16f32", 3)
        sqrt = _vfn(builder, "llvm.sqrt.v16f32", 1)
        bl = cgutils.unpack_tuple(builder, abones, k)
        wl = cgutils.unpack_tuple(builder, aw, k)
        base = [builder.mul(_i64(context, builder, bl[i], signature.args[1].dtype), _c(_E)) for i in range(k)]
        ws = [_splat(builder, wl[i]) for i in range(k)]
        m: List[Any] = []
        for e in range(12):                      # the blended 3x4 rows, in registers
            acc = None
            for i in range(k):
                r = builder.load(_vptr(builder, t_data, builder.add(base[i], _c(e * L))), align=4)
                acc = builder.fmul(ws[i], r) if acc is None else builder.call(fma, [ws[i], r, acc])
            m.append(acc)
        row = builder.mul(_i64(context, builder, aj, signature.args[4]), _c(3 * L))
        X, Y, Z = (_splat(builder, a) for a in (ax, ay, az))
        for c in range(3):                       # fma(m02, z, fma(m00, x, m01*y)) + m03
            t = builder.fadd(_dot3(builder, fma, m[4 * c:4 * c + 3], X, Y, Z), m[4 * c + 3])
            builder.store(t, _vptr(builder, s_data, builder.add(row, _c(c * L))), align=4)
        with builder.if_then(context.cast(builder, ahas, signature.args[11], types.boolean)):
            QX, QY, QZ = (_splat(builder, a) for a in (aqx, aqy, aqz))
            n = [_dot3(builder, fma, m[4 * c:4 * c + 3], QX, QY, QZ) for c in range(3)]
            s = _dot3(builder, fma, n, n[0], n[1], n[2])
            zero = ir.Constant(_V, [0.0] * L)
            inv = builder.fdiv(ir.Constant(_V, [1.0] * L), builder.call(sqrt, [s]))
            inv = builder.select(builder.fcmp_ordered(">", s, zero), inv, zero)
            row_n = builder.add(row, _c(3 * TV * L))
            for c in range(3):
                builder.store(builder.fmul(n[c], inv), _vptr(builder, s_data, builder.add(row_n, _c(c * L))), align=4)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _store_tile(typingctx, S, row0, out, base, stride, nl):
    """Rows ``row0..row0+47`` of the scratch tile (a full tile's 48 output floats, one
    row per float, 16 pose lanes each), transposed: lane l's 48 floats are stored
    contiguously at ``out[base + l*stride:][:48]`` for every lane ``l < nl``."""
    sig = types.void(S, row0, out, base, stride, nl)

    def codegen(context, builder, signature, args):
        (s_data, o_data), (r0, bs, st, nlv) = _unpack(context, builder, signature, args, (0, 2), (1, 3, 4, 5))
        for q in range(3):                       # three 16x16 blocks
            rows = [builder.load(_vptr(builder, s_data, builder.mul(builder.add(r0, _c(16 * q + i)), _c(L))), align=4)
                    for i in range(L)]
            cols = _transpose_groups(builder, rows, L)     # 64 two-source shuffles
            for lane in range(L):
                with builder.if_then(builder.icmp_signed("<", _c(lane), nlv), likely=True):
                    off = builder.add(builder.add(bs, builder.mul(_c(lane), st)), _c(16 * q))
                    builder.store(cols[lane], _vptr(builder, o_data, off), align=4)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _load_block(typingctx, mats, base, stride, nl, T, toff):
    """One bone of a block of poses into the transposed layout: the 16 floats of each
    pose's 4x4 matrix (``mats`` flat from ``base``, ``stride`` floats apart, the first
    ``nl`` poses; zeros for the rest) transposed in registers, rows 0..11 (the 3x4 part)
    stored at ``T[toff + e*16 + lane]``.  ``mats`` must be C-contiguous."""
    if not (isinstance(mats, types.Array) and mats.layout == "C"):
        return None
    sig = types.void(mats, base, stride, nl, T, toff)

    def codegen(context, builder, signature, args):
        (m_data, t_data), (bs, st, nlv, to) = _unpack(context, builder, signature, args, (0, 4), (1, 2, 3, 5))
        zero = ir.Constant(_V, [0.0] * L)
        rows = []
        for lane in range(L):                  # lanes past nl read pose 0 and are zeroed
            inside = builder.icmp_signed("<", _c(lane), nlv)
            at = builder.add(bs, builder.mul(builder.select(inside, _c(lane), _c(0)), st))
            rows.append(builder.select(inside, builder.load(_vptr(builder, m_data, at), align=4), zero))
        cols = _transpose_groups(builder, rows, L)
        for e in range(12):
            builder.store(cols[e], _vptr(builder, t_data, builder.add(to, _c(e * L))), align=4)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _prefetch_row(typingctx, out, off):
    """Prefetch for writing the cache lines of ``out[off:off + 48]`` (a hint: no fault,
    no effect on results)."""
    sig = types.void(out, off)

    def codegen(context, builder, signature, args):
        aout, aoff = args
        o_data = context.make_array(signature.args[0])(context, builder, aout).data
        o = _i64(context, builder, aoff, signature.args[1])
        i8p = ir.IntType(8).as_pointer()
        pf = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, _I32, _I32, _I32]),
                                            "llvm.prefetch.p0")
        for f in (0, 16, 32, 47):                # 48 floats touch at most 4 lines
            p = builder.bitcast(builder.gep(o_data, [builder.add(o, _c(f))], inbounds=True), i8p)
            builder.call(pf, [p, ir.Constant(_I32, 1), ir.Constant(_I32, 3), ir.Constant(_I32, 1)])
        return context.get_dummy_value()

    return sig, codegen


# --------------------------------------------------------------------------------------
# the > 4 influences path (plain numba, through an accumulator)
# --------------------------------------------------------------------------------------
@njit(inline="always", **_JIT)
def _accumulate(W, R, w, first):  # pragma: no cover - compiled
    """``W[rows 0..11] (+)= w * R``: one bone's transposed 3x4 rows into the lanes' accumulators."""
    if first:
        for i in range(12 * L):
            W[i] = w * R[i]
    else:
        for i in range(12 * L):
            W[i] += w * R[i]


@njit(inline="always", **_JIT)
def _apply_rows(W, S, j, x, y, z, qx, qy, qz, has_nrm):  # pragma: no cover - compiled
    """The accumulated matrices applied to the vertex (and normal, renormalised), into the
    scratch tile's rows for tile vertex ``j``: the sums of :func:`_vertex_lanes`."""
    zero = np.float32(0.0)
    one = np.float32(1.0)
    rp = 3 * j * L
    rn = (3 * TV + 3 * j) * L
    for lane in range(L):
        m00 = W[lane]; m01 = W[L + lane]; m02 = W[2 * L + lane]; m03 = W[3 * L + lane]
        m10 = W[4 * L + lane]; m11 = W[5 * L + lane]; m12 = W[6 * L + lane]; m13 = W[7 * L + lane]
        m20 = W[8 * L + lane]; m21 = W[9 * L + lane]; m22 = W[10 * L + lane]; m23 = W[11 * L + lane]
        S[rp + lane] = m00 * x + m01 * y + m02 * z + m03
        S[rp + L + lane] = m10 * x + m11 * y + m12 * z + m13
        S[rp + 2 * L + lane] = m20 * x + m21 * y + m22 * z + m23
        if has_nrm:
            ax = m00 * qx + m01 * qy + m02 * qz
            ay = m10 * qx + m11 * qy + m12 * qz
            az = m20 * qx + m21 * qy + m22 * qz
            s = ax * ax + ay * ay + az * az
            inv = one / math.sqrt(s) if s > zero else zero
            S[rn + lane] = ax * inv; S[rn + L + lane] = ay * inv; S[rn + 2 * L + lane] = az * inv


# --------------------------------------------------------------------------------------
# the kernel
# --------------------------------------------------------------------------------------
@njit(**_JIT)
def skin_kernel(pos, nrm, has_nrm, order, starts, gidx, gw, mats, out_pos, out_nrm, scratch):  # pragma: no cover
    """Linear blend skinning of C poses, written tile by tile in the mesh's vertex order.

    ``order`` (V,) lists the vertices tile by tile (tile t = vertices ``16t..16t+15``),
    inside a tile grouped by influence count; group k of tile t is
    ``order[starts[t*K + k-1]:starts[t*K + k]]`` (K = ``gidx.shape[0]``); ``gidx``/``gw``
    (K,V) hold, in that order, each vertex's used bone indices and normalised weights.
    ``mats`` (C,B,4,4) C-contiguous (rows 0..2 used, as 3x4); ``out_pos``/``out_nrm`` (C,V,3)
    C-contiguous; ``scratch`` flat float32 of :func:`skin_scratch_size`."""
    C = mats.shape[0]
    B = mats.shape[1]
    K = gidx.shape[0]
    V = pos.shape[0]
    zero = np.float32(0.0)
    V3 = 3 * V
    op = out_pos.reshape(C * V3)          # C-contiguous outputs (the job sees to it): flat rows
    on = out_nrm.reshape(out_nrm.size)
    T = scratch[:B * _E]
    S = scratch[B * _E:B * _E + _ROWS * L]
    W = scratch[B * _E + _ROWS * L:B * _E + _ROWS * L + _W]
    nt = (V + TV - 1) // TV
    for c0 in range(0, C, L):
        nl = min(L, C - c0)
        for b in range(B):                      # transpose: (pose, bone, row, col) -> (bone, 12, lane)
            _load_block(mats, (c0 * B + b) * 16, B * 16, nl, T, b * _E)
        for t in range(nt):
            v0 = t * TV
            # the next tile's output lines, one pose per vertex of this tile (when it is full)
            pf = c0 * V3 + 3 * (v0 + TV) if v0 + 2 * TV <= V else -1
            cnt = 0
            for k in range(1, K + 1):
                for v in range(starts[t * K + k - 1], starts[t * K + k]):
                    o = order[v]
                    j = o - v0
                    if pf >= 0 and cnt < nl:
                        _prefetch_row(op, pf + cnt * V3)
                        if has_nrm:
                            _prefetch_row(on, pf + cnt * V3)
                    cnt += 1
                    x = pos[o, 0]; y = pos[o, 1]; z = pos[o, 2]
                    qx = zero; qy = zero; qz = zero
                    if has_nrm:
                        qx = nrm[o, 0]; qy = nrm[o, 1]; qz = nrm[o, 2]
                    if k == 1:
                        _vertex_lanes(T, (gidx[0, v],), (gw[0, v],), S, j, x, y, z, qx, qy, qz, has_nrm)
                    elif k == 2:
                        _vertex_lanes(T, (gidx[0, v], gidx[1, v]), (gw[0, v], gw[1, v]), S, j,
                                      x, y, z, qx, qy, qz, has_nrm)
                    elif k == 3:
                        _vertex_lanes(T, (gidx[0, v], gidx[1, v], gidx[2, v]), (gw[0, v], gw[1, v], gw[2, v]),
                                      S, j, x, y, z, qx, qy, qz, has_nrm)
                    elif k == 4:
                        _vertex_lanes(T, (gidx[0, v], gidx[1, v], gidx[2, v], gidx[3, v]),
                                      (gw[0, v], gw[1, v], gw[2, v], gw[3, v]), S, j, x, y, z, qx, qy, qz, has_nrm)
                    else:
                        for i in range(k):
                            r0 = _E * gidx[i, v]
                            _accumulate(W, T[r0:r0 + _E], gw[i, v], i == 0)
                        _apply_rows(W, S, j, x, y, z, qx, qy, qz, has_nrm)
            nv = min(TV, V - v0)
            if nv == TV:                        # a full tile: transposed in registers, vector stores
                _store_tile(S, 0, op, c0 * V3 + 3 * v0, V3, nl)
                if has_nrm:
                    _store_tile(S, 3 * TV, on, c0 * V3 + 3 * v0, V3, nl)
            else:                               # the last, partial tile: element by element
                n3 = _U(3 * nv)
                for lane in range(nl):
                    base = _U((c0 + lane) * V3 + 3 * v0)
                    ul = _U(lane)
                    for r in range(n3):
                        op[base + r] = S[r * _U(L) + ul]
                    if has_nrm:
                        for r in range(n3):
                            on[base + r] = S[(_U(3 * TV) + r) * _U(L) + ul]
