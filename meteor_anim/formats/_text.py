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

from ..errors import FormatError, PathArg, excerpt

#: A line longer than this is not a game file (guards against a 1 GB single line).
MAX_LINE_BYTES = 1 << 16
#: Absolute values beyond this are not coordinates or weights of any real file.
MAX_ABS_FLOAT = 1e12
MAX_INT = 1 << 31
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


def format_float(x: float, decimals: int) -> str:
    """Fixed-point text as the game's exporters write it, falling back to the shortest
    exact repr when fixed-point would lose the value (so read -> write -> read is exact)."""
    s = f"{x:.{decimals}f}"
    if float(s) != x:
        s = repr(float(x))
    return s
