"""Lane transposes for the fused kernel, written as LLVM vector IR (numba intrinsics).

The fused ``sample_to_model`` kernel runs :data:`LANES` characters in SIMD lanes, so each
node's keys must go from the bank's rows (one character's node: 4 rotation or 3 translation floats)
into lane rows (one component of 16 characters), and the results back.  Written as
numba loops that is one scalar load and one scalar store per float -- measured, 60% of
the tick -- because LLVM neither vectorises a gather from 16 unrelated rows nor turns
the loops into shuffles.  Here each lane's row is one vector load and the transpose is a
tree of ``shufflevector``: LLVM lowers it to ``vpermt2ps``/``vinsertf`` on AVX-512 (or
the equivalent on AVX2/SSE/NEON), the same source everywhere.  The arithmetic is
unchanged: loads and stores move bits, and the one computation here (the translation
lerp ``a + t (b - a)``) uses ``llvm.fma`` exactly as LLVM contracts the scalar code.

Every offset is an element index the caller has checked (keys inside the bank), so the
vector loads and stores stay inside their arrays.
"""
from __future__ import annotations

from typing import Any, List, Sequence, Tuple

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: characters per SIMD block (the fused kernel's FK_BLOCK)
LANES = 16

_I32 = ir.IntType(32)
_I64 = ir.IntType(64)
_F32 = ir.FloatType()


def _mask(values: Sequence[int]) -> ir.Constant:
    return ir.Constant(ir.VectorType(_I32, len(values)), list(values))


def _concat(builder: ir.IRBuilder, vecs: List[Any]) -> Tuple[Any, Any]:
    """Equal-width vectors joined pairwise until two halves remain (element order kept)."""
    while len(vecs) > 2:
        w = vecs[0].type.count
        vecs = [builder.shuffle_vector(a, b, _mask(range(2 * w))) for a, b in zip(vecs[0::2], vecs[1::2])]
    return vecs[0], vecs[1]


def _lanes_to_rows(builder: ir.IRBuilder, vecs: List[Any], width: int, rows: Sequence[int]) -> List[Any]:
    """16 lane vectors of ``width`` -> the component rows ``rows`` (16 floats each)."""
    a, b = _concat(builder, vecs)
    return [builder.shuffle_vector(a, b, _mask([width * cc + j for cc in range(LANES)])) for j in rows]


def _vptr(builder: ir.IRBuilder, data: Any, offset: Any, vt: ir.VectorType) -> Any:
    return builder.bitcast(builder.gep(data, [offset]), vt.as_pointer())


def _load_i64(builder: ir.IRBuilder, data: Any, i: int) -> Any:
    return builder.load(builder.gep(data, [ir.Constant(_I64, i)]))


#: function attributes that let LLVM use 512-bit registers where the CPU's tuning would
#: split every vector in two (Sapphire Rapids and other AVX-512 parts); elsewhere LLVM
#: lowers the same code to what the CPU has
_WIDE = ('"min-legal-vector-width"="512"', '"prefer-vector-width"="512"')


def _wide(builder: ir.IRBuilder) -> None:
    """Mark the function an intrinsic is inlined into (the kernel) with :data:`_WIDE`:
    its own lane loops then vectorise 16 wide too.  llvmlite's attribute set knows only
    enum attributes, so the string attributes are added to the set directly."""
    for a in _WIDE:
        set.add(builder.function.attributes, a)


def _i64(context: Any, builder: ir.IRBuilder, val: Any, ty: Any) -> Any:
    return context.cast(builder, val, ty, types.int64)


def _data(context: Any, builder: ir.IRBuilder, ty: Any, val: Any) -> Any:
    return context.make_array(ty)(context, builder, val).data


@intrinsic
def gather_keys(typingctx: Any, rot: Any, trans: Any, off: Any, alpha: Any, n: Any, dst: Any, last: Any) -> Any:
    """Node ``n`` of 16 characters from the (K,N,4)/(K,N,3) bank (flattened) into lane rows.

    ``off`` (4*16,) int64: each lane's rotation row start for key a, then for key b
    (key * N * 4), then its translation row starts (key * N * 3); ``alpha`` (16,) float32.
    Writes ``dst[j*16 + lane]`` for rows 0..3 key a's rotation, 4..7 key b's, 8..10 the
    translation lerped at alpha: one 16-byte load per lane, key and array.  A translation's
    16-byte load takes the next node's first float too (dropped); for the last node
    (``last`` true), where that float may lie past the bank, the loads are 12 bytes.
    Returns 1 when every lane's pair may take the full-arc slerp (:func:`_full_arc_gate`)."""
    sig = types.int32(rot, trans, off, alpha, n, dst, last)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        _wide(builder)
        rt, tr, of, al, nv, ds = (_data(context, builder, t, v) if i != 4 else v
                                  for i, (t, v) in enumerate(zip(signature.args[:6], args[:6])))
        v4 = ir.VectorType(_F32, 4)
        v3 = ir.VectorType(_F32, 3)
        v16 = ir.VectorType(_F32, LANES)
        n4 = builder.mul(nv, ir.Constant(_I64, 4))
        n3 = builder.mul(nv, ir.Constant(_I64, 3))
        qa, qb = [], []
        for cc in range(LANES):
            qa.append(builder.load(_vptr(builder, rt, builder.add(_load_i64(builder, of, cc), n4), v4), align=4))
            qb.append(builder.load(_vptr(builder, rt, builder.add(_load_i64(builder, of, LANES + cc), n4), v4),
                                   align=4))
        rows = _lanes_to_rows(builder, qa, 4, range(4)) + _lanes_to_rows(builder, qb, 4, range(4))
        for j, row in enumerate(rows):
            builder.store(row, _vptr(builder, ds, ir.Constant(_I64, j * LANES), v16), align=4)

        def lerped(vt: ir.VectorType) -> None:
            w = vt.count
            fma = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vt, [vt, vt, vt]),
                                                 f"llvm.fma.v{w}f32")
            out = []
            for cc in range(LANES):
                x = builder.load(_vptr(builder, tr, builder.add(_load_i64(builder, of, 2 * LANES + cc), n3), vt),
                                 align=4)
                y = builder.load(_vptr(builder, tr, builder.add(_load_i64(builder, of, 3 * LANES + cc), n3), vt),
                                 align=4)
                t = builder.load(builder.gep(al, [ir.Constant(_I64, cc)]))
                tv = builder.shuffle_vector(builder.insert_element(ir.Constant(vt, None), t, ir.Constant(_I32, 0)),
                                            ir.Constant(vt, None), _mask([0] * w))
                out.append(builder.call(fma, [tv, builder.fsub(y, x), x]))
            for j, row in enumerate(_lanes_to_rows(builder, out, w, range(3))):
                builder.store(row, _vptr(builder, ds, ir.Constant(_I64, (8 + j) * LANES), v16), align=4)

        is_last = builder.icmp_unsigned("!=", args[6], ir.Constant(args[6].type, 0))
        with builder.if_else(is_last, likely=False) as (tail, body):
            with tail:
                lerped(v3)
            with body:
                lerped(v4)
        return _full_arc_gate(builder, rows[0:4], rows[4:8])
    return sig, codegen


#: a pair takes the full-arc slerp when its quaternion dot is at least cos 45 degrees
#: (rotations at most 90 degrees apart) and both keys are unit to float32 (``| |q|^2 - 1 |
#: <= FULL_ARC_NORM``: the full arc's renormalisation is first order, exact there)
FULL_ARC_DOT = 0.7071067690849304     # float32(cos(pi / 4))
FULL_ARC_NORM = 4e-6


def _full_arc_gate(builder: ir.IRBuilder, a: List[Any], b: List[Any]) -> Any:
    """1 (int32) when every lane's key pair may take the full-arc series, else 0 (NaN: 0)."""
    v16 = a[0].type
    fabs = cgutils.get_or_insert_function(builder.module, ir.FunctionType(v16, [v16]), "llvm.fabs.v16f32")

    def dot(x: List[Any], y: List[Any]) -> Any:
        acc = builder.fmul(x[0], y[0])
        for i in range(1, 4):
            acc = builder.fadd(acc, builder.fmul(x[i], y[i]))
        return acc

    def splat(v: float) -> ir.Constant:
        return ir.Constant(v16, [v] * LANES)

    ok = builder.fcmp_ordered(">=", builder.call(fabs, [dot(a, b)]), splat(FULL_ARC_DOT))
    for q in (a, b):
        dev = builder.call(fabs, [builder.fsub(dot(q, q), splat(1.0))])
        ok = builder.and_(ok, builder.fcmp_ordered("<=", dev, splat(FULL_ARC_NORM)))
    b16 = ir.VectorType(ir.IntType(1), LANES)
    red = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(1), [b16]),
                                         "llvm.vector.reduce.and.v16i1")
    return builder.zext(builder.call(red, [ok]), _I32)


def _butterfly(builder: ir.IRBuilder, rows: List[Any], b: int, size: int) -> List[Any]:
    """One transpose stage: in every ``size``-element group of each pair of rows (i, i | b),
    swap the off-diagonal b-wide blocks -- one two-source shuffle per output row."""
    n = rows[0].type.count
    hi = [n + j if (j % size) & b else j + b for j in range(n)]
    lo = [n + j - b if (j % size) & b else j for j in range(n)]
    out = list(rows)
    for i in range(len(rows)):
        if i & b == 0:
            out[i] = builder.shuffle_vector(rows[i], rows[i | b], _mask(lo))
            out[i | b] = builder.shuffle_vector(rows[i], rows[i | b], _mask(hi))
    return out


def _transpose_groups(builder: ir.IRBuilder, rows: List[Any], size: int) -> List[Any]:
    """Transpose every ``size``x``size`` block of ``size`` rows (log2(size) stages)."""
    b = size // 2
    while b >= 1:
        rows = _butterfly(builder, rows, b, size)
        b //= 2
    return rows


@intrinsic
def scatter_lanes(typingctx: Any, src: Any, width: Any, out: Any, base: Any, stride: Any, n: Any, step: Any,
                  count: Any, last: Any) -> Any:
    """Lane rows back into per-character rows:
    ``out[base + lane*stride + n*step + j] = src[j*16 + lane]`` for ``j < width`` (a literal,
    3 or 4) and the first ``count`` lanes (a block's characters are consecutive rows).

    The rows are read in 32-byte halves, the width the compiled lane loops store them in:
    a 64-byte load of two 32-byte stores cannot be forwarded from the store buffer and
    waits for both to reach the cache (measured: it doubled the matrices' time).  Each
    half's rows get a 4x4 transpose inside every 128-bit group, then each lane's row is
    one 16-byte store.  Width 3 adds a fourth, unused row; its 16-byte store runs one float
    into what follows (the character's next node, written after this one: ``step`` must
    be 3), except for the last node (``last`` true), which stores 12 bytes.  A full block
    (``count`` 16) stores without a test per lane."""
    if not isinstance(width, types.IntegerLiteral):
        return None
    w = int(width.literal_value)
    if w not in (3, 4):
        return None
    sig = types.void(src, width, out, base, stride, n, step, count, last)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> None:
        sv, _, ov, bv, stv, nv, sp, cv, lv = args
        s = _data(context, builder, signature.args[0], sv)
        o = _data(context, builder, signature.args[2], ov)
        v8 = ir.VectorType(_F32, 8)
        v4 = ir.VectorType(_F32, 4)
        v3 = ir.VectorType(_F32, 3)
        lanes = []
        for h in range(2):
            rows = [builder.load(_vptr(builder, s, ir.Constant(_I64, j * LANES + 8 * h), v8), align=4)
                    for j in range(w)]
            if w == 3:
                rows.append(ir.Constant(v8, None))
            t = _transpose_groups(builder, rows, 4)        # t[k], group m: lane 8h + 4m + k
            lanes += [(8 * h + 4 * m + k, builder.shuffle_vector(t[k], ir.Constant(v8, None),
                                                                 _mask(range(4 * m, 4 * m + 4))))
                      for m in range(2) for k in range(4)]
        start = builder.add(bv, builder.mul(nv, sp))
        tail = builder.icmp_unsigned("!=", lv, ir.Constant(lv.type, 0)) if w == 3 else None

        def store(cc: int, vec: Any) -> None:
            at = _vptr(builder, o, builder.add(start, builder.mul(stv, ir.Constant(_I64, cc))), v4)
            if tail is None:
                builder.store(vec, at, align=4)
                return
            with builder.if_else(tail) as (short, full):
                with short:
                    part = builder.shuffle_vector(vec, ir.Constant(v4, None), _mask(range(3)))
                    builder.store(part, builder.bitcast(at, v3.as_pointer()), align=4)
                with full:
                    builder.store(vec, at, align=4)

        full_block = builder.icmp_signed(">=", cv, ir.Constant(cv.type, LANES))
        with builder.if_else(full_block, likely=True) as (whole, part):
            with whole:
                for cc, vec in lanes:
                    store(cc, vec)
            with part:
                for cc, vec in lanes:
                    with builder.if_then(builder.icmp_signed("<", ir.Constant(cv.type, cc), cv)):
                        store(cc, vec)
    return sig, codegen


@intrinsic
def scatter_matrices(typingctx: Any, src: Any, out: Any, base: Any, stride: Any, count: Any) -> Any:
    """Each lane's 4x4 model matrix from a node's world rotation (rows 11..14 of ``src``,
    ``src[j*16 + lane]``) and position (rows 15..17) into ``out[base + lane*stride + e]``
    (16 floats, row-major) for the first ``count`` lanes -- in 8-lane halves, so every
    vector op is 256 bits wide.

    The elements are :func:`._kernels._fill_matrices`' formula, each ``fmul``/``fadd``
    marked ``contract`` as numba marks its own, so LLVM fuses the same multiply-adds and the
    bits are those of ``local_to_model``'s matrices.  Per half, rows 0 and 1 and rows 2 and
    3 (3: the constant 0 0 0 1) are 4x4-transposed inside 128-bit groups (in-lane shuffles)
    and each lane's two rows go out as one 32-byte store: no staging rows and half the
    stores of writing a matrix row at a time."""
    sig = types.void(src, out, base, stride, count)

    def codegen(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        sv = _data(context, builder, signature.args[0], args[0])
        ov = _data(context, builder, signature.args[1], args[1])
        bv = _i64(context, builder, args[2], signature.args[2])
        stv = _i64(context, builder, args[3], signature.args[3])
        cv = _i64(context, builder, args[4], signature.args[4])
        v8 = ir.VectorType(_F32, 8)

        def c(v: float) -> ir.Constant:
            return ir.Constant(v8, [v] * 8)

        def op(kind: str, a: Any, b: Any) -> Any:
            ins = getattr(builder, kind)(a, b)
            ins.flags.append("contract")
            return ins

        lanes: List[Tuple[int, Any, Any]] = []
        for h in range(2):
            qw, qx, qy, qz, px, py, pz = (builder.load(_vptr(builder, sv, ir.Constant(_I64, j * LANES + 8 * h), v8),
                                                       align=4) for j in range(11, 18))
            n2 = op("fadd", op("fadd", op("fadd", op("fmul", qw, qw), op("fmul", qx, qx)), op("fmul", qy, qy)),
                    op("fmul", qz, qz))
            sc = builder.select(builder.fcmp_ordered(">", n2, c(0.0)), op("fdiv", c(2.0), n2), c(0.0))
            xx = op("fmul", op("fmul", sc, qx), qx)
            yy = op("fmul", op("fmul", sc, qy), qy)
            zz = op("fmul", op("fmul", sc, qz), qz)
            xy = op("fmul", op("fmul", sc, qx), qy)
            xz = op("fmul", op("fmul", sc, qx), qz)
            yz = op("fmul", op("fmul", sc, qy), qz)
            wx = op("fmul", op("fmul", sc, qw), qx)
            wy = op("fmul", op("fmul", sc, qw), qy)
            wz = op("fmul", op("fmul", sc, qw), qz)
            m = [[op("fsub", c(1.0), op("fadd", yy, zz)), op("fsub", xy, wz), op("fadd", xz, wy), px],
                 [op("fadd", xy, wz), op("fsub", c(1.0), op("fadd", xx, zz)), op("fsub", yz, wx), py],
                 [op("fsub", xz, wy), op("fadd", yz, wx), op("fsub", c(1.0), op("fadd", xx, yy)), pz],
                 [c(0.0), c(0.0), c(0.0), c(1.0)]]
            t = [_transpose_groups(builder, m[r], 4) for r in range(4)]   # t[r][k], group g: lane 8h+4g+k, row r
            for g in range(2):
                for k in range(4):
                    sel = list(range(4 * g, 4 * g + 4)) + list(range(8 + 4 * g, 8 + 4 * g + 4))
                    lanes.append((8 * h + 4 * g + k, builder.shuffle_vector(t[0][k], t[1][k], _mask(sel)),
                                  builder.shuffle_vector(t[2][k], t[3][k], _mask(sel))))   # rows 0-1, 2-3

        def store(lane: int, lo: Any, hi: Any) -> None:
            at = builder.add(bv, builder.mul(stv, ir.Constant(_I64, lane)))
            builder.store(lo, _vptr(builder, ov, at, v8), align=4)
            builder.store(hi, _vptr(builder, ov, builder.add(at, ir.Constant(_I64, 8)), v8), align=4)

        with builder.if_else(builder.icmp_signed(">=", cv, ir.Constant(_I64, LANES)), likely=True) as (whole, part):
            with whole:
                for lane, lo, hi in lanes:
                    store(lane, lo, hi)
            with part:
                for lane, lo, hi in lanes:
                    with builder.if_then(builder.icmp_signed("<", ir.Constant(_I64, lane), cv)):
                        store(lane, lo, hi)
        return context.get_dummy_value()
    return sig, codegen
