"""Shared line tokenizer for the three text formats (.bnc, .skc, .pos).

The game's text files are loosely formatted (tabs, odd indentation, mixed keyword
case).  This module turns bytes into numbered, whitespace-split lines and offers
checked number conversion, so each reader only has to know its grammar and every
error carries the file name and line number.
"""
from __future__ import annotations

import math
import re
from array import array
from collections.abc import Sequence
from typing import Iterator, List, Optional, Tuple

import numpy as np

from ..errors import FormatError, PathArg, excerpt
from ._limits import MAX_ABS_FLOAT, MAX_INT, MAX_LINE_BYTES  # re-exported: their home is _limits

#: A text file bigger than this is refused outright (the game's largest is 274 KB; line
#: offsets are kept as int32).
MAX_TEXT_BYTES = 256 << 20


def detect_newline(data: bytes) -> str:
    """Return the file's line ending ("\\r\\n" or "\\n"), so writers can keep it."""
    i = data.find(b"\n")
    if i > 0 and data[i - 1:i] == b"\r":
        return "\r\n"
    return "\n"


#: Bytes that ``str.split()`` treats as whitespace once decoded as latin-1 (ASCII space,
#: \t \n \v \f \r, the separators \x1c-\x1f, NEL \x85 and NBSP \xa0): tokens are
#: ``raw.decode("latin-1").split()``, so blank-line detection must use the same set.
WHITESPACE_BYTES = bytes(c for c in range(256) if chr(c).isspace())
#: The blanks around a *name or value* (the rest of a line after its keyword): ASCII
#: whitespace only, what ``bytes.split()``/``bytes.strip()`` use, because Big5/GBK names
#: contain 0xA0/0x85 bytes that ``str.strip()`` would eat.  Readers cut values with these
#: and writers check values against these, so a value read is a value that can be written.
ASCII_BLANKS = " \t\n\r\x0b\x0c"
_LONG_LINE_RE: dict = {}


def find_long_line(data: bytes, limit: int = MAX_LINE_BYTES) -> Optional[Tuple[int, int]]:
    """(1-based line number, length) of the first line longer than ``limit`` bytes (a final
    ``\r`` not counted), or None.  Linear time: the search only starts at line starts, so
    a file of many lines just under the limit costs no more than one pass."""
    rx = _LONG_LINE_RE.get(limit)
    if rx is None:
        rx = _LONG_LINE_RE.setdefault(limit, re.compile(rb"(?m)^[^\n]{%d}" % (limit + 1)))
    pos = 0
    while True:
        m = rx.search(data, pos)
        if m is None:
            return None
        a = m.start()
        e = data.find(b"\n", a)
        e = len(data) if e < 0 else e
        length = e - a - (1 if data[e - 1:e] == b"\r" else 0)
        if length > limit:
            return data.count(b"\n", 0, a) + 1, length
        pos = e + 1  # exactly limit+1 bytes ending in \r: allowed


def check_line_length(data: bytes, path: PathArg = None, limit: int = MAX_LINE_BYTES) -> None:
    """Raise :class:`FormatError` naming the first line longer than ``limit`` bytes."""
    hit = find_long_line(data, limit)
    if hit is not None:
        raise FormatError(f"line is {hit[1]} bytes long (limit {limit})", path, line=hit[0])


class Line:
    """One non-blank line: its 1-based number, raw bytes (no EOL) and tokens.

    A line the cursor hands out is a view: ``raw`` and ``tokens`` are cut from the file's
    bytes each time they are read and never stored, so holding many lines (a reader's
    block of 10 000 vertex lines) costs a few machine words each, not a token list each
    (tokens would take ~15x the file's size).  Read ``tokens`` once per line and keep it
    in a local when it is used several times.
    """

    __slots__ = ("number", "_raw", "_tokens", "_src", "_text", "_a", "_b", "_c")

    def __init__(self, number: int, raw: bytes = b"", tokens: Optional[List[str]] = None) -> None:
        self.number = number
        self._raw: Optional[bytes] = raw
        self._tokens: Optional[List[str]] = [] if tokens is None else tokens
        self._src: Optional[bytes] = None
        self._text: Optional[str] = None
        self._a = self._b = self._c = 0

    @classmethod
    def _view(cls, number: int, src: bytes, text: str, a: int, b: int, c: int) -> "Line":
        """Line ``number`` = ``src[a:c]``; its tokens come from ``text[a:b]`` (b: comment
        start; ``text`` is ``src`` decoded as latin-1, so offsets agree)."""
        ln = cls.__new__(cls)
        ln.number = number
        ln._raw = ln._tokens = None
        ln._src, ln._text, ln._a, ln._b, ln._c = src, text, a, b, c
        return ln

    @property
    def raw(self) -> bytes:
        r = self._raw
        return self._src[self._a:self._c] if r is None else r  # type: ignore[index]

    @raw.setter
    def raw(self, value: bytes) -> None:
        self._raw = value

    @property
    def tokens(self) -> List[str]:
        t = self._tokens
        if t is None:
            return self._text[self._a:self._b].split()  # type: ignore[index]
        return t

    @tokens.setter
    def tokens(self, value: List[str]) -> None:
        self._tokens = value

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Line):
            return NotImplemented
        return (self.number, self.raw, self.tokens) == (other.number, other.raw, other.tokens)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Line(number={self.number!r}, raw={self.raw!r}, tokens={self.tokens!r})"


class _Lines(Sequence):
    """The non-blank lines of a file as a read-only sequence of :class:`Line` views, stored
    as four int32 arrays (16 bytes a line) instead of a list of objects.  The file is kept
    once more decoded as latin-1 (1 byte a character), which makes tokens ~30% cheaper."""

    def __init__(self, src: bytes, numbers: "array[int]", starts: "array[int]",
                 body_ends: "array[int]", ends: "array[int]") -> None:
        self._src, self._no, self._a, self._b, self._c = src, numbers, starts, body_ends, ends
        self._text = src.decode("latin-1")

    def __len__(self) -> int:
        return len(self._no)

    def __getitem__(self, i):
        if isinstance(i, slice):
            src, text, no, a, b, c = self._src, self._text, self._no, self._a, self._b, self._c
            view = Line._view
            return [view(no[j], src, text, a[j], b[j], c[j]) for j in range(*i.indices(len(no)))]
        n = len(self._no)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("line index out of range")
        return Line._view(self._no[i], self._src, self._text, self._a[i], self._b[i], self._c[i])

    def __iter__(self) -> Iterator[Line]:
        src, text, view = self._src, self._text, Line._view
        for no, a, b, c in zip(self._no, self._a, self._b, self._c):
            yield view(no, src, text, a, b, c)

    def bodies(self, start: int, stop: int) -> Iterator[str]:
        """The text before the comment of lines ``start..stop-1`` (latin-1), without making
        Line objects: readers of long numeric blocks split these themselves."""
        text, a, b = self._text, self._a, self._b
        for j in range(start, min(stop, len(self._no))):
            yield text[a[j]:b[j]]

    def numbers(self, start: int, stop: int) -> "array[int]":
        """1-based line numbers of lines ``start..stop-1`` (an int32 array)."""
        return self._no[start:stop]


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


#: ``_WS_LUT[b]``: byte ``b`` is whitespace for the line index (WHITESPACE_BYTES).
_WS_LUT = np.zeros(256, dtype=bool)
_WS_LUT[list(WHITESPACE_BYTES)] = True


#: Bytes indexed per numpy pass: bounds the temporaries (8-byte offsets, about 4 bytes per
#: byte of lines averaging 16 bytes or more; shorter ones take the loop) near 1 MB whatever
#: the file's size, so the index costs about the 16 bytes a line of the loop it replaced.
_INDEX_CHUNK = 1 << 18
#: Indentation stepped over byte by byte before searching the solid runs instead.
_INDENT_STEPS = 12


def _index_chunk_loop(data: bytes, p: int, q: int, cm: int, path: PathArg, limit: int,
                      out: Tuple["array[int]", ...], first_no: int) -> None:
    """:func:`_index_lines` for the whole lines in ``data[p:q]``, one regex match per line
    (what every line cost before issue 16); used where lines average under 16 bytes, so
    the index of a hostile file of empty lines stays within its 16 bytes a line."""
    numbers, starts, body_ends, ends = out
    find, count = data.find, data.count
    no, counted = first_no, p
    pos = p
    while pos < q:                                       # the line lengths first
        e = find(b"\n", pos, q)
        e = q if e < 0 else e
        length = e - pos - (1 if e > pos and data[e - 1] == 13 else 0)
        if length > limit:
            raise FormatError(f"line is {length} bytes long (limit {limit})", path,
                              line=first_no + count(b"\n", p, pos))
        pos = e + 1
    for m in _nonblank_line_re(bytes((cm,)) if cm >= 0 else None).finditer(data, p, q):
        a, b = m.span()
        no += count(b"\n", counted, a)
        counted = a
        if b < q and data[b] == cm:       # comment: the line goes on to its end
            c = find(b"\n", b, q)
            if c < 0:
                c = q
        else:
            c = b
        if c > a and data[c - 1] == 13:   # drop one \r of a \r\n ending
            c -= 1
        numbers.append(no)
        starts.append(a)
        body_ends.append(b)
        ends.append(c)


def _index_lines(data: bytes, cm: int, path: PathArg = None, limit: int = MAX_LINE_BYTES
                 ) -> Tuple["array[int]", "array[int]", "array[int]", "array[int]"]:
    """The non-blank lines of ``data`` as four int32 arrays (1-based number, start, end of the
    text before the comment byte ``cm`` (-1: none), end without one ``\\r``): a line is kept
    when its first non-whitespace byte is not ``cm``.  Raises the error of
    :func:`check_line_length` for the first line longer than ``limit`` (checked before any
    array is made for it, so a 100 MB line costs no copy).

    Computed with numpy, a chunk of whole lines at a time; the per-line regex loop it replaced
    (a third of a ``.skc`` parse, issue 16) did the same one line at a time, and
    tests/formats/test_text_index.py checks that they agree."""
    out = (array("i"), array("i"), array("i"), array("i"))
    n = len(data)
    whole = np.frombuffer(data, dtype=np.uint8)
    p, first_no = 0, 1
    while p < n:
        q = data.rfind(b"\n", p, p + _INDEX_CHUNK) + 1
        if q <= p:                                        # one line longer than the chunk
            q = data.find(b"\n", p) + 1 or n
            e = q - 1 if data[q - 1:q] == b"\n" else q
            length = e - p - (1 if data[e - 1:e] == b"\r" else 0)
            if length > limit:
                raise FormatError(f"line is {length} bytes long (limit {limit})", path, line=first_no)
        nlines = data.count(b"\n", p, q)
        if nlines > (q - p) >> 4:                         # short lines: 8-byte temporaries
            _index_chunk_loop(data, p, q, cm, path, limit, out, first_no)   # would outweigh them
            first_no += nlines
            p = q
            continue
        a = whole[p:q]
        m = len(a)
        nl = np.flatnonzero(a == 10)
        ls = np.zeros(len(nl) + (q == n and data[-1:] != b"\n"), dtype=np.int64)
        ls[1:] = nl[:len(ls) - 1] + 1                     # line starts (chunk offsets)
        le = np.full(len(ls), m, dtype=np.int64)
        le[:len(nl)] = nl[:len(ls)]                       # line ends (at the \n or the end)
        pad = np.append(a, np.uint8(0))
        ends = le - ((pad[np.maximum(le - 1, 0)] == 13) & (le > ls))
        if len(ls) and int((ends - ls).max()) > limit:
            j = int(np.argmax(ends - ls > limit))
            raise FormatError(f"line is {int(ends[j] - ls[j])} bytes long (limit {limit})", path,
                              line=first_no + j)
        first = ls.copy()                                 # first solid byte of each line:
        for _ in range(_INDENT_STEPS):                    # step over the indentation ...
            alive = np.take(_WS_LUT, pad[first])          # (a \n is whitespace, the pad 0 not)
            alive &= first < le
            if not alive.any():
                break
            first += alive
        else:                                             # ... or find it among the runs
            solid = ~np.take(_WS_LUT, a)
            runs = np.flatnonzero(solid[1:] > solid[:-1]) + 1   # where solid runs start
            if m and solid[0]:
                runs = np.append(0, runs)
            first = np.append(runs, m)[np.searchsorted(runs, ls)]
        keep = first < le
        if cm >= 0:
            keep &= pad[first] != cm
        idx = np.flatnonzero(keep)
        ls, ends, first = ls[idx], ends[idx], first[idx]
        if cm >= 0:
            hs = np.flatnonzero(a == cm)
            body = np.minimum(np.append(hs, m)[np.searchsorted(hs, first)], le[idx])
        else:
            body = le[idx]
        for arr, vals in zip(out, (idx + first_no, ls + p, body + p, ends + p)):
            arr.frombytes(vals.astype(np.int32).tobytes())
        first_no += len(nl)
        p = q
    return out


#: Powers of ten as doubles (all exact up to 1e22).
_P10 = 10.0 ** np.arange(23)
#: Longest mantissa :func:`decimal_tokens` reads: below 2**53, so it is an exact double.
MAX_FAST_DIGITS = 15


def tokens(a: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(starts, ends) of the runs of bytes above 32 in ``a``: the tokens of a buffer whose
    only whitespace is ASCII (callers check that first), found without a Python loop."""
    solid = np.zeros(len(a) + 2, dtype=bool)
    np.greater(a, 32, out=solid[1:-1])
    edge = np.flatnonzero(solid[1:] != solid[:-1])
    return edge[0::2], edge[1::2]


def decimal_tokens(a: np.ndarray, st: np.ndarray, en: np.ndarray, padw: Optional[np.ndarray] = None,
                   points: Optional[bool] = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read the tokens ``a[st:en]`` as ``[+-]digits[.digits]`` numbers (``5.`` and ``.5``
    too) all at once: (float64 values, ok mask, digits after the point or -1).  A token is
    ok when it has that form and at most :data:`MAX_FAST_DIGITS` digits; its value is then
    exactly ``float(token)`` (the integer mantissa and ``10**k`` are exact doubles, and one
    division rounds correctly), and ``int(token)`` when it has no point.  Callers hand the
    other tokens to the exact per-token code.

    Tokens of at most 8 bytes after the sign (all of a game file's) are read 8 bytes at a
    time as one 64-bit word (SWAR: the point squeezed out, then the classic three multiply
    steps); longer ones one byte column at a time.  ``padw``: ``padded_words(a, 8, 16)``
    when the caller has it (saves the copy); ``points``: whether ``a`` holds a ``.``."""
    val, ok, frac, short = _swar_decimals(a, st, en, padw, points)
    if not short.all():
        rest = np.flatnonzero(~short)
        with np.errstate(over="ignore", invalid="ignore"):     # 400-digit tokens: inf, refused
            val[rest], ok[rest], frac[rest] = _column_decimals(a, st[rest], en[rest])
    return val, ok, frac


_U = np.uint64


def padded_words(a: np.ndarray, front: int = 0, extra: int = 16) -> np.ndarray:
    """``a`` copied into zero-padded, 8-byte-aligned memory (``front`` zero bytes before it,
    at least ``extra`` after), as little-endian 64-bit words for :func:`words_at`."""
    pad = np.zeros((front + len(a) + extra + 15) // 8 * 8, dtype=np.uint8)
    pad[front:front + len(a)] = a
    return pad.view("<u8")


def words_at(words: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The 8 bytes starting at each byte offset ``pos`` as one little-endian word, from two
    aligned loads (numpy gathers from an unaligned view at half the speed)."""
    U = _U
    q = pos >> 3
    r = (pos & 7).astype(np.uint64) << U(3)
    lo = np.take(words, q)
    lo >>= r
    hi = np.take(words, q + 1)
    hi <<= U(1)
    hi <<= U(63) - r                  # two steps: a shift by 64 is undefined
    lo |= hi
    return lo


def _swar_decimals(a: np.ndarray, st: np.ndarray, en: np.ndarray, padw: Optional[np.ndarray] = None,
                   points: Optional[bool] = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`decimal_tokens` for tokens of at most 8 bytes after the sign, plus the mask
    of those tokens (the others come back not ok).  In-place steps on a few word arrays:
    numpy temporaries, not arithmetic, are what such a pass costs."""
    U = _U
    n = len(st)
    if padw is None:
        padw = padded_words(a, 8, 16)
    pad = padw.view(np.uint8)
    first = pad[st + 8]
    neg = first == 45
    signed = neg | (first == 43)
    k = np.subtract(en, st, dtype=np.int64)
    k -= signed
    short = k <= 8
    np.minimum(k, 8, out=k)
    kk = k.view(np.uint64)                              # 1..8: same bits
    w = words_at(padw, en)                              # the 8 bytes ending at the token's end
    m1 = np.empty(n, dtype=np.uint64)
    m2 = np.empty(n, dtype=np.uint64)
    np.subtract(U(8), kk, out=m1)                       # bytes before the token: made '0'
    m1 <<= U(3)
    np.left_shift(U(1), m1, out=m1)
    m1 -= U(1)
    np.bitwise_and(m1, U(0x3030303030303030), out=m2)
    np.invert(m1, out=m1)
    w &= m1
    w |= m2
    if points is None:
        points = bool((a == 46).any())
    if not points:                                      # integers only: no point to find
        hasdot = np.zeros(n, dtype=bool)
        p = np.zeros(n, dtype=np.int64)
    else:
        hasdot, p = _swar_squeeze_point(w, m1, m2)
    np.add(w, U(0x4646464646464646), out=m1)           # all eight bytes digits?
    np.subtract(w, U(0x3030303030303030), out=m2)
    m1 |= m2
    m1 &= U(0x8080808080808080)
    ok = m1 == 0
    v = m2                                              # 8 digits -> their value
    np.right_shift(v, U(8), out=m1)
    v *= U(10)
    v += m1
    v &= U(0x00FF00FF00FF00FF)
    np.right_shift(v, U(16), out=m1)
    v *= U(100)
    v += m1
    v &= U(0x0000FFFF0000FFFF)
    np.right_shift(v, U(32), out=m1)
    v *= U(10000)
    v += m1
    v &= U(0xFFFFFFFF)
    k -= hasdot
    ok &= short
    ok &= k >= 1
    val = v.astype(np.float64)
    if points:
        frac = np.subtract(7, p)
        frac[~hasdot] = -1
        val /= _P10[np.maximum(frac, 0)]
    else:
        frac = np.full(n, -1, dtype=np.int64)
    if neg.any():
        np.negative(val, out=val, where=neg)
    return val, ok, frac, short


def _swar_squeeze_point(w: np.ndarray, m1: np.ndarray, m2: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Remove the first ``.`` of each word in place (the bytes before it move up one, a
    '0' comes in front); (has a point, its byte index).  ``m1``, ``m2``: scratch words."""
    U = _U
    np.bitwise_xor(w, U(0x2E2E2E2E2E2E2E2E), out=m1)   # a zero byte where w has '.'
    np.subtract(m1, U(0x0101010101010101), out=m2)
    np.invert(m1, out=m1)
    m2 &= m1
    m2 &= U(0x8080808080808080)
    np.negative(m2, out=m1)                             # lowest set bit: the first point's
    m2 &= m1
    hasdot = m2 != 0
    f64 = m2.astype(np.float64)                         # a power of two: exact
    p = np.frexp(f64)[1].astype(np.int64)
    p -= 8
    p >>= 3                                             # the point's byte index, 0..7
    p[~hasdot] = 0
    pu = p.view(np.uint64)
    np.left_shift(pu, U(3), out=m1)
    np.left_shift(U(1), m1, out=m1)
    m1 -= U(1)                                          # bytes before the point
    np.bitwise_and(w, m1, out=m2)
    m2 <<= U(8)                                         # ... moved up over it
    np.invert(m1, out=m1)
    m1 <<= U(8)                                         # bytes after the point
    m1 &= w
    m1 |= m2
    m1 |= U(0x30)
    np.copyto(w, m1, where=hasdot)
    return hasdot, p


def _column_decimals(a: np.ndarray, st: np.ndarray, en: np.ndarray
                     ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`decimal_tokens` one byte column at a time (any length)."""
    n = len(st)
    ln = en - st
    w = int(ln.max()) if n else 0
    pad = np.zeros(len(a) + w, dtype=np.uint8)
    pad[:len(a)] = a
    m = np.zeros(n)
    tmp = np.empty(n)
    isd = np.empty(n, dtype=bool)
    isdot = np.empty(n, dtype=bool)
    frac = np.zeros(n, dtype=np.int64)
    ndot = np.zeros(n, dtype=np.int64)
    first = pad[st]
    neg = first == 45
    ok = (first - np.uint8(48) < 10) | (first == 46) | neg | (first == 43)
    for j in range(w):
        c = pad[st + j]
        inside = ln > j
        np.equal(c, 46, out=isdot)
        isdot &= inside
        c -= np.uint8(48)
        np.less(c, 10, out=isd)
        isd &= inside
        np.multiply(m, 10.0, out=tmp)
        np.add(tmp, c, out=tmp)
        np.copyto(m, tmp, where=isd)
        if j:
            ok &= isd | isdot | ~inside
            frac += isd & (ndot > 0)
        ndot += isdot
    signed = (first == 45) | (first == 43)
    ok &= (ndot <= 1) & (ln - signed - ndot >= 1) & (ln - signed - ndot <= MAX_FAST_DIGITS)
    val = m / _P10[np.minimum(frac, 22)]
    np.negative(val, out=val, where=neg)
    return val, ok, np.where(ndot > 0, frac, -1)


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
        if comment is None or len(comment) == 1:
            numbers, starts, body_ends, ends = _index_lines(data, comment[0] if comment else -1, path)
        else:  # a longer comment marker: one Python step per line
            check_line_length(data, path)
            numbers, starts, body_ends, ends = array("i"), array("i"), array("i"), array("i")
            n = len(data)
            find, count = data.find, data.count
            no, counted = 1, 0          # line number of offset `counted`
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


def format_float(x: float, decimals: int) -> str:
    """Fixed-point text as the game's exporters write it, falling back to the shortest
    exact repr when fixed-point would lose the value (so read -> write -> read is exact)."""
    s = f"{x:.{decimals}f}"
    if float(s) != x:
        s = repr(float(x))
    return s
