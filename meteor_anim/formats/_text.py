"""Shared line tokenizer for the three text formats (.bnc, .skc, .pos).

The game's text files are loosely formatted (tabs, odd indentation, mixed keyword
case).  This module turns bytes into numbered, whitespace-split lines and offers
checked number conversion, so each reader only has to know its grammar and every
error carries the file name and line number.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, List, Optional

from .errors import FormatError, PathArg

#: A line longer than this is not a game file (guards against a 1 GB single line).
MAX_LINE_BYTES = 1 << 16
#: Absolute values beyond this are not coordinates or weights of any real file.
MAX_ABS_FLOAT = 1e12
MAX_INT = 1 << 31


def detect_newline(data: bytes) -> str:
    """Return the file's line ending ("\\r\\n" or "\\n"), so writers can keep it."""
    i = data.find(b"\n")
    if i > 0 and data[i - 1:i] == b"\r":
        return "\r\n"
    return "\n"


@dataclass
class Line:
    """One non-blank line: its 1-based number, raw bytes (no EOL) and tokens."""

    number: int
    raw: bytes
    tokens: List[str]


class TextCursor:
    """Walk the non-blank lines of a text file with error helpers bound to the file."""

    def __init__(self, data: bytes, path: PathArg = None, *, comment: Optional[bytes] = None) -> None:
        self.path = path
        self.lines: List[Line] = []
        for no, raw in enumerate(data.split(b"\n"), start=1):
            if raw.endswith(b"\r"):
                raw = raw[:-1]
            if len(raw) > MAX_LINE_BYTES:
                raise FormatError(f"line is {len(raw)} bytes long (limit {MAX_LINE_BYTES})", path, line=no)
            body = raw
            if comment is not None:
                c = body.find(comment)
                if c >= 0:
                    body = body[:c]
            toks = body.decode("latin-1").split()
            if toks:
                self.lines.append(Line(no, raw, toks))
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
            raise self.error(f"expected {keyword!r}, found {ln.tokens[0]!r}", ln)
        if nargs is not None and len(ln.tokens) - 1 < nargs:
            raise self.error(f"{keyword!r} needs {nargs} values, found {len(ln.tokens) - 1}", ln)
        return ln

    def float_(self, tok: str, ln: Line, what: str = "number") -> float:
        try:
            v = float(tok)
        except ValueError:
            raise self.error(f"expected a {what}, found {tok!r}", ln) from None
        if not math.isfinite(v) or abs(v) > MAX_ABS_FLOAT:
            raise self.error(f"{what} {tok!r} is not a finite value within ±{MAX_ABS_FLOAT:g}", ln)
        return v

    def int_(self, tok: str, ln: Line, what: str = "integer", lo: int = -MAX_INT, hi: int = MAX_INT) -> int:
        try:
            v = int(tok)
        except ValueError:
            raise self.error(f"expected an {what}, found {tok!r}", ln) from None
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
