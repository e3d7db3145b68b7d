"""Reader and writer for ``.skc``, the game's skinned-mesh text format.

A ``.skc`` file holds one or more skins; each skin is a material table, a vertex
list (position, uv and up to K bone influences per vertex) and a triangle list
whose corners index the vertex list.  The reader keeps every value as written
(no axis swap, no V flip) so that writing back reproduces the game's bytes, and
checks every count and index so later stages (skinning, glTF export) can trust
the arrays without re-checking them.  See ``docs/formats.md`` §5.
"""
from __future__ import annotations

import math
import re
from array import array
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional, Sequence, Tuple, cast

import numpy as np

from ._text import (ASCII_BLANKS, MAX_ABS_FLOAT, Line, TextCursor, _Lines, decimal_tokens, detect_newline,
                    format_float, padded_words, tokens, words_at)
from ..errors import FormatError, PathArg, excerpt

__all__ = ["Material", "Skin", "SkcFile", "FILE_TYPE", "parse", "serialize", "check_bones",
           "influence_histogram", "MAX_INFLUENCES", "MAX_HEADER_LINES"]

#: Most influences one vertex may list.  The game uses at most 5; the cap keeps the
#: padded (n, K) influence arrays within a small multiple of the file's size.
MAX_INFLUENCES = 32

#: Header lines (comments, blanks) are kept verbatim; bound them like the .bnc reader does.
MAX_HEADER_LINES = 10000
_INT32_MAX = (1 << 31) - 1
#: Vertex lines inspected to learn the exporter's decimals (bounded to keep parsing fast;
#: every line of a real mesh has the same layout).
_LAYOUT_SAMPLE = 128
_KNOWN_KEYS = ("texture", "colorkey", "ambient", "diffuse", "specular", "emissive", "opacity",
               "option", "twoside")
#: Keywords that end a Material block; an unknown key may not be spelled like them.
_RESERVED = ("material", "materials:", "vertices:", "triangles:", "v", "f", "}", "{")
_COUNTS_RE = re.compile(r"static\s+skins\s*:\s*(\S+)\s+dynamic\s+skins\s*:\s*(\S+)", re.I)

Color3 = Tuple[float, float, float]


# --------------------------------------------------------------------------- data


@dataclass(eq=False)
class Material:
    """One entry of a skin's material table (3ds Max material as the exporter saw it).

    Defaults are the values every material of the shipped characters uses, so a new
    material only needs a texture name.
    """

    texture: str                                    # as written; "NULL" means no texture
    color_key: Tuple[int, int, int, int] = (0, 0, 0, 0)
    ambient: Color3 = (1.0, 1.0, 1.0)
    diffuse: Color3 = (1.0, 1.0, 1.0)
    specular: Color3 = (1.0, 1.0, 1.0)
    emissive: Color3 = (0.0, 0.0, 0.0)
    opacity: float = 1.0
    option: str = "NONE"                            # "ALPHA", "NONE", ... as written
    two_side: bool = False
    extra: Dict[str, str] = field(default_factory=dict)   # unknown keys, kept in file order

    @property
    def has_texture(self) -> bool:
        """False for the game's ``NULL`` placeholder (any letter case)."""
        return self.texture.upper() != "NULL"


@dataclass
class _SkinLayout:
    """How a skin was written, so the writer can reproduce it (not part of equality)."""

    position_decimals: int = 5
    uv_decimals: int = 3
    weight_decimals: int = 5
    brace_inline: bool = False      # "Static Skin NAME {" instead of "{" on its own line


def _as(a: object, dtype: type, what: str, cols: Optional[int] = -1) -> np.ndarray:
    """Array of the documented dtype and rank (``cols`` None: 1-D; -1: any width).

    An empty input of any shape becomes the empty array of the right rank, so empty skins
    need no special care; any other wrong shape is refused instead of silently reshaped.
    """
    arr: np.ndarray = np.asarray(a, dtype=dtype)
    if arr.size == 0:
        return arr.reshape(0) if cols is None else arr.reshape(0, max(cols, 0))
    ok = arr.ndim == 1 if cols is None else (arr.ndim == 2 and cols in (-1, arr.shape[1]))
    if not ok:
        want = "(n,)" if cols is None else f"(n, {'K' if cols == -1 else cols})"
        raise ValueError(f"{what} must have shape {want}, not {arr.shape}")
    return arr


@dataclass(eq=False)
class Skin:
    """One skin: materials, vertices with their bone influences, triangles.

    Influences are stored padded: row ``i`` uses the first ``influence_counts[i]``
    columns of ``influence_bones``/``influence_weights``; the rest are 0.
    """

    name: str
    materials: List[Material]
    vertices: np.ndarray            # (n, 3) float64, file space (Z up)
    uvs: np.ndarray                 # (n, 2) float64, as written (no V flip)
    influence_counts: np.ndarray    # (n,) int32, 1..K
    influence_bones: np.ndarray     # (n, K) int32, .bnc bone order, padded with 0
    influence_weights: np.ndarray   # (n, K) float64, padded with 0.0
    triangles: np.ndarray           # (t, 3) int32 vertex indices
    triangle_materials: np.ndarray  # (t,) int32 material indices
    vertex_lines: Optional[np.ndarray] = None   # (n,) int32 1-based source line, 0 = unknown
    _layout: _SkinLayout = field(default_factory=_SkinLayout, repr=False)

    def __post_init__(self) -> None:
        """Coerce to the documented dtypes (no copy when already right, as from parse)."""
        self.vertices = _as(self.vertices, np.float64, "vertices", 3)
        self.uvs = _as(self.uvs, np.float64, "uvs", 2)
        self.influence_counts = _as(self.influence_counts, np.int32, "influence_counts", None)
        self.influence_bones = _as(self.influence_bones, np.int32, "influence_bones")
        self.influence_weights = _as(self.influence_weights, np.float64, "influence_weights")
        self.triangles = _as(self.triangles, np.int32, "triangles", 3)
        self.triangle_materials = _as(self.triangle_materials, np.int32, "triangle_materials", None)
        if self.vertex_lines is None:
            self.vertex_lines = np.zeros(len(self.vertices), dtype=np.int32)
        else:
            self.vertex_lines = _as(self.vertex_lines, np.int32, "vertex_lines", None)

    @property
    def num_vertices(self) -> int:
        return int(len(self.vertices))

    @property
    def num_triangles(self) -> int:
        return int(len(self.triangles))

    @property
    def max_influences(self) -> int:
        """Largest influence count of any vertex (0 for an empty skin)."""
        return int(self.influence_counts.max()) if len(self.influence_counts) else 0


@dataclass(eq=False)
class SkcFile:
    """A whole ``.skc`` file: ``static_count`` static skins, then ``dynamic_count`` dynamic ones.

    ``header`` holds the lines before ``Static Skins:`` exactly as written (comments
    and blank lines, without line endings); ``newline`` is the file's line ending.
    ``static_count``/``dynamic_count`` default to "all skins are static".
    """

    skins: List[Skin]
    header: List[str] = field(default_factory=list)
    newline: str = "\n"
    static_count: Optional[int] = None
    dynamic_count: Optional[int] = None
    _final_newline: bool = field(default=True, repr=False)

    def __post_init__(self) -> None:
        if self.static_count is None:
            self.static_count = len(self.skins) - (self.dynamic_count or 0)
        if self.dynamic_count is None:
            self.dynamic_count = len(self.skins) - self.static_count

    @property
    def static_skins(self) -> List[Skin]:
        return self.skins[: self.static_count]

    @property
    def dynamic_skins(self) -> List[Skin]:
        return self.skins[self.static_count:]

    def is_dynamic(self, index: int) -> bool:
        """Whether ``skins[index]`` is written as a ``Dynamic Skin``."""
        if self.static_count is None:
            raise ValueError("static_count is None; set it to the number of static skins")
        return index >= self.static_count

    def __eq__(self, other: object) -> bool:
        """Same content (layout details such as decimals and source lines are ignored)."""
        if not isinstance(other, SkcFile):
            return NotImplemented
        return (self.header == other.header and self.newline == other.newline
                and self.static_count == other.static_count
                and self.dynamic_count == other.dynamic_count
                and len(self.skins) == len(other.skins)
                and all(_skin_equal(a, b) for a, b in zip(self.skins, other.skins)))

    __hash__ = None  # type: ignore[assignment]  # mutable


FILE_TYPE = SkcFile


def _material_equal(a: Material, b: Material) -> bool:
    return (a.texture == b.texture and tuple(a.color_key) == tuple(b.color_key)
            and tuple(a.ambient) == tuple(b.ambient) and tuple(a.diffuse) == tuple(b.diffuse)
            and tuple(a.specular) == tuple(b.specular) and tuple(a.emissive) == tuple(b.emissive)
            and a.opacity == b.opacity and a.option == b.option
            and bool(a.two_side) == bool(b.two_side) and dict(a.extra) == dict(b.extra))


def _used_influences(s: Skin) -> Tuple[np.ndarray, np.ndarray]:
    """(bones, weights) with the padding beyond each vertex's count zeroed and K trimmed."""
    k = s.max_influences
    mask = np.arange(k)[None, :] < s.influence_counts[:, None]
    return (np.where(mask, s.influence_bones[:, :k], 0),
            np.where(mask, s.influence_weights[:, :k], 0.0))


def _skin_equal(a: Skin, b: Skin) -> bool:
    if (a.name != b.name or len(a.materials) != len(b.materials)
            or not all(_material_equal(x, y) for x, y in zip(a.materials, b.materials))):
        return False
    for x, y in ((a.vertices, b.vertices), (a.uvs, b.uvs),
                 (a.influence_counts, b.influence_counts), (a.triangles, b.triangles),
                 (a.triangle_materials, b.triangle_materials)):
        if not np.array_equal(x, y):
            return False
    ab, aw = _used_influences(a)
    bb, bw = _used_influences(b)
    return np.array_equal(ab, bb) and np.array_equal(aw, bw)


# --------------------------------------------------------------------------- reading


def _rest(ln: Line, skip: int) -> str:
    """The raw text after the first ``skip`` words (comment cut, ASCII whitespace only),
    so names keep their own bytes (Big5 names contain 0xA0, which str.split would eat)."""
    body = ln.raw.split(b"#", 1)[0]
    parts = body.split(None, skip)
    return parts[skip].strip().decode("latin-1") if len(parts) > skip else ""


def _decimals(tokens: Iterable[str], default: int) -> int:
    """The exporter's fixed-point decimals: the fewest digits after the point of any plain
    number.  Values written exactly (``format_float``'s fallback) always carry more digits
    or an exponent, so the minimum is the layout's own count and re-detection is stable."""
    best = min((len(x) - x.find(".") - 1 for x in tokens
                if "." in x and "e" not in x and "E" not in x), default=-1)
    return default if best < 0 else min(best, 17)


def _count(cur: TextCursor, keyword: str) -> Tuple[int, Line]:
    """Read a ``Keyword: N`` line (spacing around the colon is free)."""
    ln = cur.next(f"'{keyword}: N'")
    m = re.fullmatch(rf"{keyword}\s*:\s*(\S+)", " ".join(ln.tokens), re.I)
    if m is None:
        raise cur.error(f"expected '{keyword}: N', found {excerpt(' '.join(ln.tokens))}", ln)
    n = cur.int_(m.group(1), ln, f"integer {keyword} count", lo=0, hi=_INT32_MAX)
    left = len(cur.lines) - cur.i
    if n > left:
        raise cur.error(f"{keyword}: {n} but only {left} lines follow in the file", ln)
    return n, ln


def _floats(cur: TextCursor, ln: Line, tk: List[str], count: int, what: str) -> Tuple[float, ...]:
    vals = tk[1:]
    if len(vals) != count:
        raise cur.error(f"{tk[0]} needs {count} {what} values, found {len(vals)}", ln)
    return tuple(cur.float_(t, ln, f"{tk[0]} value") for t in vals)


def _parse_material(cur: TextCursor, start: Line) -> Material:
    """Key lines after a ``Material`` line, up to the next ``Material``/``Vertices:``."""
    seen: Dict[str, Line] = {}
    vals: Dict[str, object] = {}
    extra: Dict[str, str] = {}
    extra_keys = set()                          # extra's keys in lower case
    lines = cur.lines
    nlines = len(lines)
    while cur.i < nlines:
        ln = lines[cur.i]
        tk = ln.tokens
        key = tk[0].lower()
        if key in _RESERVED or key.startswith("vertices"):
            break
        cur.i += 1
        if key in seen or key in extra_keys:
            first = seen[key].number if key in seen else None
            raise cur.error(f"duplicate {tk[0]!r} in Material"
                            + (f" (first at line {first})" if first else ""), ln)
        if key not in _KNOWN_KEYS:
            extra[tk[0]] = _rest(ln, 1)
            extra_keys.add(key)
            continue
        seen[key] = ln
        if key in ("texture", "option"):
            v = _rest(ln, 1)
            if not v:
                raise cur.error(f"{tk[0]} needs a value", ln)
            vals[key] = v
        elif key == "colorkey":
            if len(tk) != 5:
                raise cur.error(f"ColorKey needs 4 integers, found {len(tk) - 1}", ln)
            vals[key] = tuple(cur.int_(t, ln, "integer ColorKey value") for t in tk[1:])
        elif key == "opacity":
            vals[key] = _floats(cur, ln, tk, 1, "number")[0]
        elif key == "twoside":
            if len(tk) != 2 or tk[1].upper() not in ("TRUE", "FALSE"):
                raise cur.error(f"TwoSide must be TRUE or FALSE, found {excerpt(_rest(ln, 1))}", ln)
            vals[key] = tk[1].upper() == "TRUE"
        else:
            vals[key] = _floats(cur, ln, tk, 3, "colour")
    missing = [k for k in _KNOWN_KEYS if k not in vals]
    if missing:
        raise cur.error(f"Material lacks {', '.join(missing)}", start)
    # the value types are the ones the branches above store (lengths checked there)
    return Material(texture=cast(str, vals["texture"]),
                    color_key=cast(Tuple[int, int, int, int], vals["colorkey"]),
                    ambient=cast(Color3, vals["ambient"]), diffuse=cast(Color3, vals["diffuse"]),
                    specular=cast(Color3, vals["specular"]), emissive=cast(Color3, vals["emissive"]),
                    opacity=cast(float, vals["opacity"]), option=cast(str, vals["option"]),
                    two_side=cast(bool, vals["twoside"]), extra=extra)


def _vertex_line_error(cur: TextCursor, ln: Line) -> FormatError:
    """Slow, precise diagnosis of a ``v`` line the fast path rejected."""
    t = ln.tokens
    if t[0].lower() != "v":
        return cur.error(f"expected a 'v' line, found {excerpt(t[0])}", ln)
    if len(t) < 9 or t[4].lower() != "vt" or t[7].lower() != "bones":
        return cur.error("expected 'v x y z vt u v Bones k i1 w1 ...'", ln)
    for tok in t[1:4]:
        cur.float_(tok, ln, "vertex coordinate")
    for tok in t[5:7]:
        cur.float_(tok, ln, "uv coordinate")
    k = cur.int_(t[8], ln, "integer influence count", lo=-_INT32_MAX, hi=_INT32_MAX)
    if k <= 0:
        return cur.error(f"influence count {k} must be at least 1", ln)
    if k > MAX_INFLUENCES:
        return cur.error(f"influence count {k} exceeds the limit of {MAX_INFLUENCES}", ln)
    have = len(t) - 9
    if have < 2 * k:
        return cur.error(f"Bones {k} needs {2 * k} values (bone, weight pairs), found {have}", ln)
    if have > 2 * k:
        return cur.error(f"Bones {k} is followed by {have - 2 * k} extra values", ln)
    for b, w in zip(t[9::2], t[10::2]):
        bi = cur.int_(b, ln, "integer bone index", lo=-_INT32_MAX, hi=_INT32_MAX)
        if bi < 0:
            return cur.error(f"bone index {bi} is negative", ln)
        wv = cur.float_(w, ln, "weight")
        if wv < 0:
            return cur.error(f"weight {w} is negative", ln)
    return cur.error("malformed vertex line", ln)


def _vertex_block_np(cur: TextCursor, n: int, layout: _SkinLayout) -> Optional[tuple]:
    """The ``v`` lines read with numpy (issue 16: 3x the per-line loop), ``_NP_LINES`` at a
    time so the temporaries stay small, or None when the block holds anything but the
    exporter's plain layout (lower-case ``v``/``vt``, ``Bones``, ``[+-]digits[.digits]``
    numbers of at most 15 digits, ASCII blanks, no comment): the exact per-line loop then
    reads it and makes the errors."""
    if n == 0:
        return None
    parts = []
    for c0 in range(0, n, _NP_LINES):
        got = _vertex_chunk_np(cur.lines, cur.i + c0, min(n - c0, _NP_LINES), layout if c0 == 0 else None)
        if got is None:
            return None
        parts.append(got)
    cur.i += n
    if len(parts) == 1:
        return parts[0]
    return tuple(np.concatenate(x) for x in zip(*parts))


#: Lines one numpy pass of a ``v`` or ``f`` block reads (bounds its temporaries near 1 MB).
_NP_LINES = 2048


def _chunk_tokens(lines: _Lines, i: int, n: int, allowed: bytes) -> Optional[tuple]:
    """Lines ``i..i+n-1`` of a block as (bytes as uint8, token starts, token ends, index of
    each line's first token), or None when they hold a byte outside ``allowed`` (the
    per-line loop reads those)."""
    a0, b1 = lines._a[i], lines._b[i + n - 1]
    blk = lines._src[a0:b1]
    if blk.translate(None, allowed):
        return None
    a = np.frombuffer(blk, dtype=np.uint8)
    st, en = tokens(a)
    return a, st, en, np.searchsorted(st, np.frombuffer(lines._a[i:i + n], dtype=np.int32) - a0)


def _vertex_chunk_np(lines: _Lines, i: int, n: int, layout: Optional[_SkinLayout]) -> Optional[tuple]:
    """Lines ``i..i+n-1`` of a ``v`` block as (verts, uvs, counts, bones, weights), or None;
    with ``layout`` also learn the decimals from its first lines."""
    chunk = _chunk_tokens(lines, i, n, _V_BYTES)
    if chunk is None:
        return None
    a, st, en, first = chunk
    ntok = np.diff(np.append(first, len(st)))
    if int(ntok.min()) < 9:
        return None
    ln = en - st
    kw = np.zeros(len(st), dtype=bool)          # the keyword tokens v, vt, Bones
    kw[first] = kw[first + 4] = kw[first + 7] = True
    padw = padded_words(a)
    for col, word in ((0, b"v"), (4, b"vt"), (7, b"Bones")):
        t = first + col
        if not ((ln[t] == len(word)).all()
                and (words_at(padw, st[t]) & np.uint64((1 << 8 * len(word)) - 1)
                     == np.uint64(int.from_bytes(word, "little"))).all()):
            return None                         # V, VT, bones, ...: the loop reads those
    num = ~kw                                   # letters in a number: decimal_tokens refuses it
    val, ok, frac = decimal_tokens(a, st[num], en[num])
    if not ok.all():
        return None
    vals = np.zeros(len(st))
    vals[num] = val
    fr = np.full(len(st), -1, dtype=np.int64)
    fr[num] = frac
    kcol = first + 8
    kval = vals[kcol]
    if (fr[kcol] >= 0).any() or not ((kval >= 1) & (kval <= MAX_INFLUENCES)).all():
        return None
    cnt = kval.astype(np.int32)
    if not (ntok == 9 + 2 * cnt).all():
        return None
    rows = first[:, None]
    verts = vals[rows + np.arange(1, 4)]
    uvs = vals[rows + np.arange(5, 7)]
    starts = np.cumsum(cnt) - cnt
    bcol = np.repeat(first + 9 - 2 * starts, cnt) + 2 * np.arange(int(cnt.sum()))
    if (fr[bcol] >= 0).any():
        return None                             # a bone index with a point
    bflat = vals[bcol].astype(np.int64)
    wflat = vals[bcol + 1]
    if layout is not None:
        s = min(n, _LAYOUT_SAMPLE)
        layout.position_decimals = _min_decimals(fr[rows[:s] + np.arange(1, 4)], 5)
        layout.uv_decimals = _min_decimals(fr[rows[:s] + np.arange(5, 7)], 3)
        layout.weight_decimals = _min_decimals(fr[bcol[:int(cnt[:s].sum())] + 1], 5)
    return verts, uvs, cnt, bflat, wflat


#: The bytes of a plain ``v`` block (anything else: the per-line loop).
_V_BYTES = b"0123456789.+-vtBones \t\r\n"
#: The bytes of a plain ``f`` block.
_F_BYTES = b"0123456789+-f \t\r\n"


def _min_decimals(frac: np.ndarray, default: int) -> int:
    """:func:`_decimals` over digit counts after the point (-1: no point)."""
    f = frac[frac >= 0]
    return default if not len(f) else min(int(f.min()), 17)


def _vertex_block_loop(cur: TextCursor, n: int, head: Line, layout: _SkinLayout) -> tuple:
    """One Python pass over the ``v`` lines into flat C arrays: the exact reader of any
    layout, and the one that names the line of a bad value."""
    start = cur.i
    lines = cur.lines
    pos, uv, weights = array("d"), array("d"), array("d")
    counts, bones = array("i"), array("q")
    sample: List[List[str]] = []
    for j, body in enumerate(lines.bodies(start, start + n)):
        t = body.split()
        if j < _LAYOUT_SAMPLE:
            sample.append(t)
        try:
            if "_" in body:   # float("1_0") == 10.0 in Python
                raise ValueError
            if t[0] != "v" or t[4] != "vt" or t[7] != "Bones":   # rare: other case
                if t[0].lower() != "v":
                    raise cur.error(f"Vertices: {n} (line {head.number}) but only {j} 'v' lines "
                                    f"follow; found {excerpt(t[0])}", lines[start + j])
                if t[4].lower() != "vt" or t[7].lower() != "bones":
                    raise ValueError
            k = int(t[8])
            if not 0 < k <= MAX_INFLUENCES or len(t) != 9 + 2 * k:
                raise ValueError
            pos.append(float(t[1]))
            pos.append(float(t[2]))
            pos.append(float(t[3]))
            uv.append(float(t[5]))
            uv.append(float(t[6]))
            counts.append(k)
            if k == 1:
                bones.append(int(t[9]))
                weights.append(float(t[10]))
            else:
                bones.extend(map(int, t[9::2]))
                weights.extend(map(float, t[10::2]))
        except FormatError:
            raise
        except (ValueError, IndexError, OverflowError):
            raise _vertex_line_error(cur, lines[start + j]) from None
    cur.i += n
    layout.position_decimals = _decimals((x for t in sample for x in t[1:4]), 5)
    layout.uv_decimals = _decimals((x for t in sample for x in t[5:7]), 3)
    layout.weight_decimals = _decimals((x for t in sample for x in t[10::2]), 5)
    del sample

    verts = np.frombuffer(pos, dtype=np.float64).reshape(n, 3).copy() if n else np.zeros((0, 3))
    del pos
    uvs = np.frombuffer(uv, dtype=np.float64).reshape(n, 2).copy() if n else np.zeros((0, 2))
    del uv
    cnt = np.frombuffer(counts, dtype=np.int32).copy() if n else np.zeros(0, np.int32)
    bflat = np.frombuffer(bones, dtype=np.int64) if len(bones) else np.zeros(0, np.int64)
    wflat = np.frombuffer(weights, dtype=np.float64) if len(weights) else np.zeros(0)
    return verts, uvs, cnt, bflat, wflat


def _parse_vertices(cur: TextCursor, n: int, head: Line, layout: _SkinLayout) -> dict:
    """The ``v`` block as arrays, value checks vectorised.  No per-line object is kept (a
    Line or a token list costs ~3x its bytes), so the peak stays near 2x the block: the
    values as float64 plus the one latin-1 copy of the text the cursor holds."""
    start = cur.i
    lines = cur.lines
    got = _vertex_block_np(cur, n, layout)
    verts, uvs, cnt, bflat, wflat = got if got is not None else _vertex_block_loop(cur, n, head, layout)
    line_no = np.array(lines.numbers(start, start + n), dtype=np.int32)
    for arr, what in ((verts, "vertex coordinate"), (uvs, "uv coordinate")):
        bad = ~(np.isfinite(arr) & (np.abs(arr) <= MAX_ABS_FLOAT)).all(axis=1)
        if bad.any():
            r = int(np.argmax(bad))
            val = next(float(x) for x in arr[r] if not (math.isfinite(x) and abs(x) <= MAX_ABS_FLOAT))
            raise cur.error(f"{what} {val!r} is not a finite value within ±{MAX_ABS_FLOAT:g}",
                            int(line_no[r]))

    owner = np.repeat(np.arange(n), cnt)
    if ((bflat < 0) | (bflat > _INT32_MAX)).any():
        for r in np.unique(owner[(bflat < 0) | (bflat > _INT32_MAX)]):
            ln = lines[start + int(r)]
            for tok in ln.tokens[9::2]:
                b = cur.int_(tok, ln, "integer bone index", lo=-_INT32_MAX, hi=_INT32_MAX)
                if b < 0:
                    raise cur.error(f"bone index {b} is negative", ln)
        raise AssertionError("unreachable: bone check found no bad line")  # pragma: no cover
    badw = ~(np.isfinite(wflat) & (wflat >= 0) & (wflat <= MAX_ABS_FLOAT))
    if badw.any():
        r = int(owner[int(np.argmax(badw))])
        w = float(wflat[int(np.argmax(badw))])
        reason = "is negative" if w < 0 else f"is not a finite value within ±{MAX_ABS_FLOAT:g}"
        raise cur.error(f"weight {w!r} {reason}", int(line_no[r]))

    kmax = int(cnt.max()) if n else 0
    ib = np.zeros((n, kmax), dtype=np.int32)
    iw = np.zeros((n, kmax), dtype=np.float64)
    if n:
        starts = np.cumsum(cnt) - cnt
        col = np.arange(len(bflat)) - np.repeat(starts, cnt)
        ib[owner, col] = bflat
        iw[owner, col] = wflat
    return dict(vertices=verts, uvs=uvs, influence_counts=cnt, influence_bones=ib,
                influence_weights=iw, vertex_lines=line_no)


def _triangle_block_np(cur: TextCursor, t: int) -> Optional[np.ndarray]:
    """The ``f`` lines as a (t, 4) int64 array read with numpy, ``_NP_LINES`` at a time, or
    None unless every line is ``f 3 m a b c`` with plain integers (the per-line loop reads
    the rest)."""
    if t == 0:
        return None
    parts = []
    for c0 in range(0, t, _NP_LINES):
        got = _triangle_chunk_np(cur.lines, cur.i + c0, min(t - c0, _NP_LINES))
        if got is None:
            return None
        parts.append(got)
    cur.i += t
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _triangle_chunk_np(lines: _Lines, i: int, t: int) -> Optional[np.ndarray]:
    chunk = _chunk_tokens(lines, i, t, _F_BYTES)
    if chunk is None or len(chunk[1]) != 6 * t:
        return None
    a, st, en, first = chunk
    st6, en6 = st.reshape(t, 6), en.reshape(t, 6)
    if not ((en6[:, :2] - st6[:, :2] == 1).all() and (a[st6[:, 0]] == 102).all()
            and (a[st6[:, 1]] == 51).all()):
        return None
    if not (first == np.arange(0, 6 * t, 6)).all():
        return None                              # not six tokens on every line
    val, ok, _ = decimal_tokens(a, st6[:, 2:].ravel(), en6[:, 2:].ravel())
    if not ok.all():
        return None
    return val.astype(np.int64).reshape(t, 4)


def _parse_triangles(cur: TextCursor, t: int, head: Line, n_verts: int, n_mats: int
                     ) -> Tuple[np.ndarray, np.ndarray]:
    start = cur.i
    lines = cur.lines
    got = _triangle_block_np(cur, t)
    if got is not None:
        return _check_triangles(cur, got, start, n_verts, n_mats)
    flat = array("q")
    for j, body in enumerate(lines.bodies(start, start + t)):
        tk = body.split()
        if tk[0] != "f" and tk[0].lower() != "f":
            raise cur.error(f"Triangles: {t} (line {head.number}) but only {j} 'f' lines follow; "
                            f"found {excerpt(tk[0])}", lines[start + j])
        if len(tk) != 6:
            raise cur.error(f"expected 'f 3 MATERIAL a b c' (6 fields), found {len(tk)}", lines[start + j])
        if tk[1] != "3":
            raise cur.error(f"only triangles are supported ('f 3 ...'), found 'f {tk[1]}'", lines[start + j])
        try:
            if "_" in body:   # int("1_0") == 10
                raise ValueError
            flat.extend((int(tk[2]), int(tk[3]), int(tk[4]), int(tk[5])))
        except (ValueError, OverflowError):
            ln = lines[start + j]
            for tok in tk[2:]:
                cur.int_(tok, ln, "integer index")
            raise AssertionError("unreachable") from None  # pragma: no cover
    cur.i += t
    arr = np.frombuffer(flat, dtype=np.int64).reshape(t, 4) if t else np.zeros((0, 4), np.int64)
    return _check_triangles(cur, arr, start, n_verts, n_mats)


def _check_triangles(cur: TextCursor, arr: np.ndarray, start: int, n_verts: int, n_mats: int
                     ) -> Tuple[np.ndarray, np.ndarray]:
    """Indices in range, else the error naming the first bad line; (corners, materials)."""
    lines = cur.lines
    if len(arr) and (arr.min() < 0 or arr[:, 0].max() >= n_mats or arr[:, 1:].max() >= n_verts):
        bad = (arr < 0).any(axis=1) | (arr[:, 0] >= n_mats) | (arr[:, 1:] >= n_verts).any(axis=1)
        r = int(np.argmax(bad))
        ln = lines[start + r]
        m, a, b, c = (int(x) for x in arr[r])
        if not 0 <= m < n_mats:
            raise cur.error(f"material index {m} out of range (skin has {n_mats} materials)", ln)
        for v in (a, b, c):
            if not 0 <= v < n_verts:
                raise cur.error(f"vertex index {v} out of range (skin has {n_verts} vertices)", ln)
        raise AssertionError("unreachable")  # pragma: no cover
    return arr[:, 1:].astype(np.int32), arr[:, 0].astype(np.int32)


def _parse_skin(cur: TextCursor, kind: str) -> Skin:
    ln = cur.next(f"'{kind} Skin NAME'")
    t = ln.tokens
    if len(t) < 2 or t[0].lower() != kind.lower() or t[1].lower() != "skin":
        raise cur.error(f"expected '{kind} Skin NAME', found {excerpt(' '.join(t))}", ln)
    layout = _SkinLayout()
    name = _rest(ln, 2)
    if name.endswith("{"):
        layout.brace_inline = True
        name = name[:-1].rstrip(ASCII_BLANKS)
    if not name:
        raise cur.error(f"{kind} Skin has no name", ln)
    if not layout.brace_inline:
        b = cur.next("'{'")
        if b.tokens != ["{"]:
            raise cur.error(f"expected '{{', found {excerpt(' '.join(b.tokens))}", b)

    k, kln = _count(cur, "Materials")
    materials: List[Material] = []
    for j in range(k):
        m = cur.next("'Material'")
        if m.tokens[0].lower() != "material" or len(m.tokens) != 1:
            raise cur.error(f"Materials: {k} (line {kln.number}) but found {j} Material blocks; "
                            f"expected 'Material', found {excerpt(' '.join(m.tokens))}", m)
        materials.append(_parse_material(cur, m))
    nxt = cur.peek()
    if nxt is not None and nxt.tokens[0].lower() == "material":
        raise cur.error(f"more Material blocks than 'Materials: {k}' (line {kln.number})", nxt)

    n, vln = _count(cur, "Vertices")
    v = _parse_vertices(cur, n, vln, layout)
    nxt = cur.peek()
    if nxt is not None and nxt.tokens[0].lower() == "v":
        raise cur.error(f"more 'v' lines than 'Vertices: {n}' (line {vln.number})", nxt)

    tcount, tln = _count(cur, "Triangles")
    tris, tmats = _parse_triangles(cur, tcount, tln, n, k)
    end = cur.next("'}'")
    if end.tokens != ["}"]:
        if end.tokens[0].lower() == "f":
            raise cur.error(f"more 'f' lines than 'Triangles: {tcount}' (line {tln.number})", end)
        raise cur.error(f"expected '}}' closing skin {name!r}, found {excerpt(' '.join(end.tokens))}", end)
    return Skin(name=name, materials=materials, triangles=tris, triangle_materials=tmats,
                _layout=layout, **v)


def parse(data: bytes, path: PathArg = None, *, num_bones: Optional[int] = None) -> SkcFile:
    """Parse a ``.skc`` file.  With ``num_bones`` also run :func:`check_bones`."""
    cur = TextCursor(data, path, comment=b"#")
    first = cur.peek()
    if first is None:
        raise FormatError("empty file: expected 'Static Skins: N Dynamic Skins: M'", path, line=1)
    if first.number - 1 > MAX_HEADER_LINES:
        raise cur.error(f"{first.number - 1} lines before the counts line "
                        f"(limit {MAX_HEADER_LINES})", first)
    header = [r[:-1] if r.endswith(b"\r") else r
              for r in data.split(b"\n", first.number - 1)[: first.number - 1]]
    ln = cur.next()
    m = _COUNTS_RE.fullmatch(" ".join(ln.tokens))
    if m is None:
        raise cur.error(f"expected 'Static Skins: N Dynamic Skins: M', found "
                        f"{' '.join(ln.tokens)[:60]!r}", ln)
    ns = cur.int_(m.group(1), ln, "integer static skin count", lo=0)
    nd = cur.int_(m.group(2), ln, "integer dynamic skin count", lo=0)
    left = len(cur.lines) - cur.i
    if ns + nd > left:
        raise cur.error(f"{ns + nd} skins declared but only {left} lines follow", ln)
    skins = [_parse_skin(cur, "Static") for _ in range(ns)]
    skins += [_parse_skin(cur, "Dynamic") for _ in range(nd)]
    extra = cur.peek()
    if extra is not None:
        raise cur.error(f"unexpected {' '.join(extra.tokens)[:60]!r} after the last of "
                        f"{ns + nd} skins", extra)
    out = SkcFile(skins=skins, header=[h.decode("latin-1") for h in header],
                  newline=detect_newline(data), static_count=ns, dynamic_count=nd,
                  _final_newline=data.endswith(b"\n"))
    if num_bones is not None:
        check_bones(out, num_bones, path)
    return out


def check_bones(skc: SkcFile, num_bones: int, path: PathArg = None) -> None:
    """Raise :class:`FormatError` at the first vertex that names a bone the skeleton lacks.

    Separate from :func:`parse` because the bone count lives in the ``.bnc`` file.
    """
    for s in skc.skins:
        k = s.influence_bones.shape[1] if s.influence_bones.ndim == 2 else 0
        mask = np.arange(k)[None, :] < s.influence_counts[:, None]
        bad = ((s.influence_bones >= num_bones) & mask).any(axis=1)
        if bad.any():
            r = int(np.argmax(bad))
            used = s.influence_bones[r, : s.influence_counts[r]]
            b = int(used[used >= num_bones][0])
            line = int(s.vertex_lines[r]) if s.vertex_lines is not None and len(s.vertex_lines) > r else 0
            raise FormatError(f"vertex {r} of skin {s.name!r} uses bone {b}, but the skeleton "
                              f"has {num_bones} bones (0..{num_bones - 1})", path,
                              line=line or None)


# --------------------------------------------------------------------------- writing


def _check_text(value: str, what: str, *, single_token: bool = False) -> None:
    """A name the reader would read back differently (or not at all) is a caller bug."""
    if not value or value != value.strip(ASCII_BLANKS) or any(c in value for c in "\r\n#"):
        raise ValueError(f"{what} {value!r} must be non-empty, without surrounding blanks, "
                         "line breaks or '#'")
    if single_token and len(value.split()) != 1:
        raise ValueError(f"{what} {value!r} must be a single word")
    try:
        value.encode("latin-1")
    except UnicodeEncodeError:
        raise ValueError(f"{what} {value!r}: names are byte strings read as latin-1; "
                         "encode them (e.g. Big5) and decode as latin-1") from None


def _check_skin(s: Skin) -> None:
    n = len(s.vertices)
    cnt = s.influence_counts
    if s.vertices.shape != (n, 3) or s.uvs.shape != (n, 2) or cnt.shape != (n,):
        raise ValueError(f"skin {s.name!r}: vertices, uvs and influence_counts disagree in length")
    if n and (cnt.min() < 1 or cnt.max() > MAX_INFLUENCES):
        raise ValueError(f"skin {s.name!r}: influence counts must be 1..{MAX_INFLUENCES}")
    k = s.max_influences
    if (s.influence_bones.shape[0] != n or s.influence_weights.shape[0] != n
            or s.influence_bones.shape[1] < k or s.influence_weights.shape[1] < k):
        raise ValueError(f"skin {s.name!r}: influence arrays must be (n, K) with K >= {k}")
    bones, weights = _used_influences(s)
    if (bones < 0).any() or (weights < 0).any():
        raise ValueError(f"skin {s.name!r}: negative bone index or weight")
    for arr, what in ((s.vertices, "vertices"), (s.uvs, "uvs"), (weights, "weights")):
        if not (np.isfinite(arr) & (np.abs(arr) <= MAX_ABS_FLOAT)).all():
            raise ValueError(f"skin {s.name!r}: {what} must be finite and within ±{MAX_ABS_FLOAT:g}")
    t = len(s.triangles)
    if s.triangles.shape != (t, 3) or s.triangle_materials.shape != (t,):
        raise ValueError(f"skin {s.name!r}: triangles and triangle_materials disagree in length")
    if t and (s.triangles.min() < 0 or s.triangles.max() >= n):
        raise ValueError(f"skin {s.name!r}: triangle vertex index out of range 0..{n - 1}")
    if t and (s.triangle_materials.min() < 0 or s.triangle_materials.max() >= len(s.materials)):
        raise ValueError(f"skin {s.name!r}: triangle material index out of range")


def _material_lines(m: Material) -> List[str]:
    _check_text(m.texture, "texture name")
    _check_text(m.option, "Option")
    f3 = lambda c: " ".join(format_float(float(x), 3) for x in c)  # noqa: E731
    for c in (m.ambient, m.diffuse, m.specular, m.emissive, (m.opacity,)):
        if not all(math.isfinite(float(x)) and abs(float(x)) <= MAX_ABS_FLOAT for x in c):
            raise ValueError(f"material {m.texture!r}: colours and opacity must be finite "
                             f"and within ±{MAX_ABS_FLOAT:g}")
    if len(m.color_key) != 4 or any(len(c) != 3 for c in (m.ambient, m.diffuse, m.specular, m.emissive)):
        raise ValueError(f"material {m.texture!r}: ColorKey needs 4 values, colours 3")
    rows = [("Texture", m.texture), ("ColorKey", " ".join(str(int(x)) for x in m.color_key)),
            ("Ambient", f3(m.ambient)), ("Diffuse", f3(m.diffuse)), ("Specular", f3(m.specular)),
            ("Emissive", f3(m.emissive)), ("Opacity", format_float(float(m.opacity), 3)),
            ("Option", m.option), ("TwoSide", "TRUE" if m.two_side else "FALSE")]
    if len({k.lower() for k in m.extra}) != len(m.extra):
        raise ValueError(f"material {m.texture!r}: extra keys differ only in letter case "
                         "(keys are case-insensitive)")
    for key, value in m.extra.items():
        _check_text(key, "Material key", single_token=True)
        if key.lower() in _KNOWN_KEYS or key.lower() in _RESERVED or key.lower().startswith("vertices"):
            raise ValueError(f"extra Material key {key!r} clashes with a keyword")
        if value:
            _check_text(value, f"value of {key}")
        rows.append((key, value))
    out = ["  Material"]
    out += [f"    {key.ljust(9)} {value}".rstrip(ASCII_BLANKS) for key, value in rows]
    return out


def _skin_lines(s: Skin, kind: str) -> List[str]:
    _check_text(s.name, "skin name")
    if s.name.endswith("{"):
        raise ValueError(f"skin name {s.name!r} may not end with '{{'")
    _check_skin(s)
    lay = s._layout
    out = [f"{kind} Skin {s.name} {{"] if lay.brace_inline else [f"{kind} Skin {s.name}", "{"]
    out.append(f"  Materials: {len(s.materials)}")
    for m in s.materials:
        out += _material_lines(m)

    pd, ud, wd = lay.position_decimals, lay.uv_decimals, lay.weight_decimals
    pw = pd + 4  # the exporter's %{d+5}.{d}f, minus the space we always keep

    def p(x: float) -> str:
        return " " + format_float(x, pd).rjust(pw)

    out.append(f"  Vertices: {len(s.vertices)}")
    verts = s.vertices.tolist()
    uvs = s.uvs.tolist()
    counts = s.influence_counts.tolist()
    bones = s.influence_bones.tolist()
    weights = s.influence_weights.tolist()
    for (x, y, z), (u, v), k, b, w in zip(verts, uvs, counts, bones, weights):
        infl = "".join(f" {b[i]:2d} {format_float(w[i], wd)}" for i in range(k))
        out.append(f"    v{p(x)}{p(y)}{p(z)} vt {format_float(u, ud)} {format_float(v, ud)} "
                   f"Bones {k}{infl}")
    out.append(f"  Triangles: {len(s.triangles)}")
    for (a, b2, c), m in zip(s.triangles.tolist(), s.triangle_materials.tolist()):
        out.append(f"    f 3 {m:2d} {a:3d} {b2:3d} {c:3d}")
    out.append("}")
    return out


def serialize(obj: SkcFile) -> bytes:
    """Write in the game exporter's layout (spacing, decimals) with ``obj``'s header and
    line ending; values that the layout's decimals cannot hold are written exactly."""
    ns, nd = obj.static_count, obj.dynamic_count
    if ns is None or nd is None or ns < 0 or nd < 0 or ns + nd != len(obj.skins):
        raise ValueError(f"static_count {ns} + dynamic_count {nd} must equal the "
                         f"{len(obj.skins)} skins")
    if obj.newline not in ("\n", "\r\n"):
        raise ValueError(f"newline must be '\\n' or '\\r\\n', not {obj.newline!r}")
    lines: List[str] = []
    for h in obj.header:
        if "\n" in h or "\r" in h or (h.strip() and not h.lstrip().startswith("#")):
            raise ValueError(f"header line {h!r} must be a single '#' comment or blank line")
        lines.append(h)
    lines.append(f"Static Skins: {ns} Dynamic Skins: {nd}")
    for i, s in enumerate(obj.skins):
        lines += _skin_lines(s, "Dynamic" if i >= ns else "Static")
    text = obj.newline.join(lines) + (obj.newline if obj._final_newline else "")
    try:
        return text.encode("latin-1")
    except UnicodeEncodeError as e:  # header text from the caller
        raise ValueError(f"text not representable as latin-1 bytes: {e}") from None


def influence_histogram(skins: Sequence[Skin]) -> Dict[int, int]:
    """{influence count: number of vertices} over ``skins`` (used by the example/CLI)."""
    hist: Dict[int, int] = {}
    for s in skins:
        vals, num = np.unique(s.influence_counts, return_counts=True)
        for v, c in zip(vals.tolist(), num.tolist()):
            hist[v] = hist.get(v, 0) + c
    return dict(sorted(hist.items()))
