"""Line-kept text for the GModel text formats (``.gmc``, ``.des``): exact round trips of
loosely laid-out files without storing them twice as typed values.

The GModel exporter's text varies from file to file (indentation, ``t`` or ``vt``, column
padding, trailing blanks, ``0.000000`` or ``0``).  Readers record each line's bytes under
its place in the grammar (a key such as ``("v", object, vertex)``) together with the
comment and blank lines before it; writers produce the canonical line for each key and
:meth:`KeptLines.emit` puts back the line as read whenever it says the same thing (the
same words, numbers equal bit for bit).  Edit a value and that one line is written
canonically; everything else stays as it was.
"""
from __future__ import annotations

import math
import struct
from typing import Dict, Hashable, List, Optional, Tuple

from ..errors import FormatError, PathArg, excerpt
from ._limits import MAX_ABS_FLOAT, MAX_INT, MAX_LINE_BYTES

__all__ = ["KeptLines", "LineReader", "same_words", "num", "integer"]

_BLANKS = b" \t\r\x0b\x0c"
#: the rest of what ``bytes.decode("latin-1").split()`` treats as blanks
_OTHER_BLANKS = bytes(c for c in range(256) if chr(c).isspace() and bytes([c]) not in b" \t\r\n\x0b\x0c")


def _key_of(word: str) -> Optional[bytes]:
    try:
        x = float(word)
    except ValueError:
        return None
    return struct.pack("<d", x)


def same_words(a: bytes, b: bytes) -> bool:
    """Whether two lines say the same: equal words, numbers compared as values (bitwise)."""
    wa, wb = a.split(), b.split()
    if len(wa) != len(wb):
        return False
    for x, y in zip(wa, wb):
        if x == y:
            continue
        kx = _key_of(x.decode("latin-1"))
        if kx is None or kx != _key_of(y.decode("latin-1")):
            return False
    return True


class KeptLines:
    """The lines of a file as read, keyed by their place in the grammar."""

    def __init__(self, newline: str = "\n") -> None:
        self.newline = newline
        self.lines: Dict[Hashable, bytes] = {}
        self.before: Dict[Hashable, List[bytes]] = {}
        self.tail: List[bytes] = []
        self.final_newline = True

    def emit(self, out: List[bytes], key: Hashable, canonical: str) -> None:
        """Append the line for ``key``: the line as read if it says ``canonical``, else ``canonical``."""
        out.extend(self.before.get(key, ()))
        raw = self.lines.get(key)
        line = canonical.encode("latin-1")
        if raw is not None and same_words(raw, line):
            out.append(raw)
        else:
            out.append(line + (b"\r" if self.newline == "\r\n" else b""))

    def join(self, out: List[bytes]) -> bytes:
        out = out + self.tail
        text = b"\n".join(out)
        return text + b"\n" if self.final_newline and out else text


def num(word: str, path: PathArg, line: int, what: str) -> float:
    """A finite number within the format limits, or a FormatError naming the line."""
    try:
        x = float(word)
    except ValueError:
        raise FormatError(f"{what}: {excerpt(word)} is not a number", path, line=line) from None
    if not math.isfinite(x) or abs(x) > MAX_ABS_FLOAT:
        raise FormatError(f"{what}: {excerpt(word)} is not a finite number within ±{MAX_ABS_FLOAT:g}",
                          path, line=line)
    return x


def integer(word: str, path: PathArg, line: int, what: str, lo: int = -MAX_INT, hi: int = MAX_INT - 1) -> int:
    """An integer in lo..hi, or a FormatError naming the line."""
    try:
        v = int(word)
    except ValueError:
        raise FormatError(f"{what}: {excerpt(word)} is not an integer", path, line=line) from None
    if not lo <= v <= hi:
        raise FormatError(f"{what} {v} is outside {lo}..{hi}", path, line=line)
    return v


class LineReader:
    """Numbered lines of a text file; :meth:`take` returns the next line that is neither
    blank nor a ``#`` comment and records it (and those skipped) in :attr:`kept`."""

    def __init__(self, data: bytes, path: PathArg) -> None:
        self.path = path
        i = data.find(b"\n")
        self.kept = KeptLines("\r\n" if i > 0 and data[i - 1:i] == b"\r" else "\n")
        raw = data.split(b"\n")
        self.kept.final_newline = raw[-1] == b""
        if self.kept.final_newline:
            raw.pop()
        for n, ln in enumerate(raw, 1):
            if len(ln.rstrip(b"\r")) > MAX_LINE_BYTES:
                raise FormatError(f"line is {len(ln)} bytes long (limit {MAX_LINE_BYTES})", path, line=n)
        self.raw = raw
        self.i = 0
        self.last = 0

    def remaining(self) -> int:
        """Lines not yet taken (an upper bound on the records still to come)."""
        return len(self.raw) - self.i

    def _skippable(self, ln: bytes) -> bool:
        s = ln.strip(_BLANKS)
        if not s or s.startswith(b"#"):
            return True
        # a line of other blanks (\x1c-\x1f, \x85, \xa0: what str.split() splits on) has no words either
        return not s.translate(None, _OTHER_BLANKS)

    def at_end(self) -> bool:
        j = self.i
        while j < len(self.raw) and self._skippable(self.raw[j]):
            j += 1
        return j >= len(self.raw)

    def peek_words(self) -> List[str]:
        j = self.i
        while j < len(self.raw) and self._skippable(self.raw[j]):
            j += 1
        return self.raw[j].decode("latin-1").split() if j < len(self.raw) else []

    def take(self, key: Hashable, what: str) -> Tuple[int, List[str], str]:
        """(line number, words, text without its EOL) of the next content line."""
        skipped: List[bytes] = []
        while self.i < len(self.raw) and self._skippable(self.raw[self.i]):
            skipped.append(self.raw[self.i])
            self.i += 1
        if self.i >= len(self.raw):
            raise FormatError(f"file ends where {what} was expected", self.path, line=len(self.raw) + 1)
        ln = self.raw[self.i]
        self.i += 1
        self.last = self.i
        if skipped:
            self.kept.before[key] = skipped
        self.kept.lines[key] = ln
        text = ln.decode("latin-1").rstrip("\r")
        return self.i, text.split(), text

    def block(self, n: int) -> Optional[List[bytes]]:
        """The next ``n`` lines if none of them is blank or a comment (the bulk path), else None."""
        seg = self.raw[self.i:self.i + n]
        if len(seg) != n or any(self._skippable(ln) for ln in seg):
            return None
        return seg

    def commit(self, lines: List[bytes], keys: List[Hashable]) -> None:
        """Record a block taken by :meth:`block` under ``keys`` and move past it."""
        self.kept.lines.update(zip(keys, lines))
        self.i += len(lines)
        self.last = self.i

    def finish(self) -> None:
        """Keep the comment/blank lines after the last content line; anything else is an error."""
        while self.i < len(self.raw):
            ln = self.raw[self.i]
            if not self._skippable(ln):
                raise FormatError(f"unexpected {excerpt(ln.decode('latin-1').strip())} after the last block",
                                  self.path, line=self.i + 1)
            self.kept.tail.append(ln)
            self.i += 1

    def expect(self, key: Hashable, word: str, what: str) -> int:
        n, w, _ = self.take(key, what)
        if len(w) != 1 or w[0] != word:
            raise FormatError(f"expected {word!r} ({what}), found {excerpt(' '.join(w))}", self.path, line=n)
        return n
