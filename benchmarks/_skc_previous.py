"""The ``.skc`` reader as it was before issue 16 (TextCursor's per-line regex index, a Python
loop over the ``v`` and ``f`` lines), kept here only so bench_formats.py can measure the new
reader against it in the same run and tests/formats/test_skc_fast.py can check that both give
the same objects and the same errors.  Not part of the package; do not edit (it is the
baseline, frozen from meteor_anim/formats/skc.py and _text.py at commit 55a78e5)."""
# flake8: noqa
from __future__ import annotations

import math
import re
from array import array
from typing import Dict, Iterable, Iterator, List, Optional, Tuple, cast

import numpy as np

from meteor_anim.errors import FormatError, PathArg, excerpt
from meteor_anim.formats._text import (ASCII_BLANKS, MAX_ABS_FLOAT, MAX_INT, MAX_TEXT_BYTES, WHITESPACE_BYTES,
                                       Line, _Lines, check_line_length, detect_newline)
from meteor_anim.formats.skc import (MAX_HEADER_LINES, MAX_INFLUENCES, Color3, Material, SkcFile, Skin,
                                     _SkinLayout, check_bones)

_INT32_MAX = (1 << 31) - 1
_LAYOUT_SAMPLE = 128
_KNOWN_KEYS = ("texture", "colorkey", "ambient", "diffuse", "specular", "emissive", "opacity",
               "option", "twoside")
_RESERVED = ("material", "materials:", "vertices:", "triangles:", "v", "f", "}", "{")
_COUNTS_RE = re.compile(r"static\s+skins\s*:\s*(\S+)\s+dynamic\s+skins\s*:\s*(\S+)", re.I)


# ---------------------------------------------------------------- _text.TextCursor (frozen)
_LINE_RE: dict = {}


def _nonblank_line_re(comment: Optional[bytes]) -> "re.Pattern[bytes]":
    """Regex matching, at a line start, a line with a token: leading whitespace, a byte that
    is neither whitespace nor the (one-byte) comment start, then the body up to the
    comment or the end of the line.  Blank and comment-only lines never match, so the
    regex engine skips them without a Python step."""
    rx = _LINE_RE.get(comment)
    if rx is None:
        cm = re.escape(comment) if comment else b""
        ws = re.escape(WHITESPACE_BYTES)
        ws_no_nl = re.escape(WHITESPACE_BYTES.replace(b"\n", b""))
        rx = re.compile(b"(?m)^[" + ws_no_nl + b"]*[^" + ws + cm + b"][^\n" + cm + b"]*")
        _LINE_RE[comment] = rx
    return rx


class TextCursor:
    """Walk the non-blank lines of a text file with error helpers bound to the file.

    Construction checks the size (:data:`MAX_TEXT_BYTES`) and every line's length
    (:data:`MAX_LINE_BYTES`, linear time, no copy) first, then indexes the non-blank
    lines; blank and comment-only runs are skipped inside the regex engine.  Memory:
    16 bytes per non-blank line (at most 8x the input) and one latin-1 copy of the
    text besides the input itself; tokens are made on demand.
    """

    def __init__(self, data: bytes, path: PathArg = None, *, comment: Optional[bytes] = None) -> None:
        self.path = path
        data = bytes(data)
        if len(data) > MAX_TEXT_BYTES:
            raise FormatError(f"file is {len(data)} bytes; a text file of the game is at most "
                              f"{MAX_TEXT_BYTES}", path)
        check_line_length(data, path)
        numbers, starts, body_ends, ends = array("i"), array("i"), array("i"), array("i")
        n = len(data)
        find, count = data.find, data.count
        no, counted = 1, 0          # line number of offset `counted`
        if comment is None or len(comment) == 1:
            cm = comment[0] if comment else -1
            for m in _nonblank_line_re(comment).finditer(data):
                a, b = m.span()
                no += count(b"\n", counted, a)
                counted = a
                if b < n and data[b] == cm:       # comment: the line goes on to its end
                    c = find(b"\n", b)
                    if c < 0:
                        c = n
                else:
                    c = b
                if c > a and data[c - 1] == 13:   # drop one \r of a \r\n ending
                    c -= 1
                numbers.append(no)
                starts.append(a)
                body_ends.append(b)
                ends.append(c)
        else:  # a longer comment marker: one Python step per line
            pos = 0
            while pos <= n:
                e = find(b"\n", pos)
                if e < 0:
                    e = n
                c = e - 1 if e > pos and data[e - 1] == 13 else e
                k = find(comment, pos, c)
                b = c if k < 0 else k
                if data[pos:b].translate(None, WHITESPACE_BYTES):
                    no += count(b"\n", counted, pos)
                    counted = pos
                    numbers.append(no)
                    starts.append(pos)
                    body_ends.append(b)
                    ends.append(c)
                pos = e + 1
        self.lines: _Lines = _Lines(data, numbers, starts, body_ends, ends)
        self.i = 0

    # navigation -------------------------------------------------------------
    def eof(self) -> bool:
        return self.i >= len(self.lines)

    def peek(self) -> Optional[Line]:
        return None if self.eof() else self.lines[self.i]

    def next(self, what: str = "more data") -> Line:
        if self.eof():
            last = self.lines[-1].number if self.lines else 1
            raise FormatError(f"unexpected end of file, expected {what}", self.path, line=last)
        ln = self.lines[self.i]
        self.i += 1
        return ln

    def __iter__(self) -> Iterator[Line]:
        while not self.eof():
            yield self.next()

    # checks -------------------------------------------------------------------
    def error(self, reason: str, line: Optional[Line] | int = None) -> FormatError:
        no = line.number if isinstance(line, Line) else line
        return FormatError(reason, self.path, line=no)

    def expect(self, keyword: str, *, nargs: Optional[int] = None) -> Line:
        """Next line must start with ``keyword`` (case-insensitive)."""
        ln = self.next(repr(keyword))
        if ln.tokens[0].lower() != keyword.lower():
            raise self.error(f"expected {keyword!r}, found {excerpt(ln.tokens[0])}", ln)
        if nargs is not None and len(ln.tokens) - 1 < nargs:
            raise self.error(f"{keyword!r} needs {nargs} values, found {len(ln.tokens) - 1}", ln)
        return ln

    def float_(self, tok: str, ln: Line, what: str = "number") -> float:
        try:
            if "_" in tok:  # Python reads "1_0" as 10; no exporter writes that
                raise ValueError
            v = float(tok)
        except ValueError:
            raise self.error(f"expected a {what}, found {excerpt(tok)}", ln) from None
        if not math.isfinite(v) or abs(v) > MAX_ABS_FLOAT:
            raise self.error(f"{what} {tok!r} is not a finite value within ±{MAX_ABS_FLOAT:g}", ln)
        return v

    def int_(self, tok: str, ln: Line, what: str = "integer", lo: int = -MAX_INT, hi: int = MAX_INT) -> int:
        try:
            if "_" in tok:
                raise ValueError
            v = int(tok)
        except ValueError:
            raise self.error(f"expected an {what}, found {excerpt(tok)}", ln) from None
        if not lo <= v <= hi:
            raise self.error(f"{what} {v} is out of range [{lo}, {hi}]", ln)
        return v


# ---------------------------------------------------------------- skc reading (frozen)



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
    while True:
        nxt = cur.peek()
        if nxt is None:
            break
        key = nxt.tokens[0].lower()
        if key in _RESERVED or key.startswith("vertices"):
            break
        ln = cur.next()
        tk = ln.tokens
        if key in seen or key in (k.lower() for k in extra):
            first = seen[key].number if key in seen else None
            raise cur.error(f"duplicate {tk[0]!r} in Material"
                            + (f" (first at line {first})" if first else ""), ln)
        if key not in _KNOWN_KEYS:
            extra[tk[0]] = _rest(ln, 1)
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


def _parse_vertices(cur: TextCursor, n: int, head: Line, layout: _SkinLayout) -> dict:
    """Fast path: one Python pass over the ``v`` lines into flat C arrays, checks
    vectorised afterwards.  No per-line object is kept (a Line or a token list costs
    ~3x its bytes), so the peak stays near 2x the block: the values as float64 plus
    the one latin-1 copy of the text the cursor holds."""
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
    line_no = np.array(lines.numbers(start, start + n), dtype=np.int32)
    layout.position_decimals = _decimals((x for t in sample for x in t[1:4]), 5)
    layout.uv_decimals = _decimals((x for t in sample for x in t[5:7]), 3)
    layout.weight_decimals = _decimals((x for t in sample for x in t[10::2]), 5)
    del sample

    verts = np.frombuffer(pos, dtype=np.float64).reshape(n, 3).copy() if n else np.zeros((0, 3))
    del pos
    uvs = np.frombuffer(uv, dtype=np.float64).reshape(n, 2).copy() if n else np.zeros((0, 2))
    del uv
    cnt = np.frombuffer(counts, dtype=np.int32).copy() if n else np.zeros(0, np.int32)
    for arr, what in ((verts, "vertex coordinate"), (uvs, "uv coordinate")):
        bad = ~(np.isfinite(arr) & (np.abs(arr) <= MAX_ABS_FLOAT)).all(axis=1)
        if bad.any():
            r = int(np.argmax(bad))
            val = next(float(x) for x in arr[r] if not (math.isfinite(x) and abs(x) <= MAX_ABS_FLOAT))
            raise cur.error(f"{what} {val!r} is not a finite value within ±{MAX_ABS_FLOAT:g}",
                            int(line_no[r]))

    bflat = np.frombuffer(bones, dtype=np.int64) if len(bones) else np.zeros(0, np.int64)
    owner = np.repeat(np.arange(n), cnt)
    if ((bflat < 0) | (bflat > _INT32_MAX)).any():
        for r in np.unique(owner[(bflat < 0) | (bflat > _INT32_MAX)]):
            ln = lines[start + int(r)]
            for tok in ln.tokens[9::2]:
                b = cur.int_(tok, ln, "integer bone index", lo=-_INT32_MAX, hi=_INT32_MAX)
                if b < 0:
                    raise cur.error(f"bone index {b} is negative", ln)
        raise AssertionError("unreachable: bone check found no bad line")  # pragma: no cover
    wflat = np.frombuffer(weights, dtype=np.float64) if len(weights) else np.zeros(0)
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


def _parse_triangles(cur: TextCursor, t: int, head: Line, n_verts: int, n_mats: int
                     ) -> Tuple[np.ndarray, np.ndarray]:
    start = cur.i
    lines = cur.lines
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
    bad = (arr < 0).any(axis=1) | (arr[:, 0] >= n_mats) | (arr[:, 1:] >= n_verts).any(axis=1)
    if bad.any():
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


