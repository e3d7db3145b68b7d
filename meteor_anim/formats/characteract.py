"""``characteract``: the game's table of which move may follow which (the combo table).

A text file without an extension, found beside the ``.pos`` tables (the game ships one per
version: 1.07 beside the 1.07 tables, 9.07 beside the 9.07 ones; the remake loads it as
``Resources/<version>/characteract``).  Its records, as the remake's reader takes them
(``Assets/Meteor/ResLoader/ActionInterrupt.cs``, ``Init``, about lines 514-615):

* ``group(A)`` or ``group(A-B)``: a group of poses A..B.  Groups are numbered from 1 in
  file order: that number is the *row* the key map (``Input.json`` ``Lines``/``LinesAir``)
  names.  Only the first pose of a group can be started from idle, running or jumping;
* ``N(a,b,c)``: from pose N the moves a, b, c may follow.  A record may run over several
  lines: a line ending in ``,`` continues on the next;
* ``#`` starts a comment (to the end of the line); blank lines are ignored.  Comments are
  in Big5 or GBK (both occur in one file) and are kept byte for byte.

Letter case and blanks inside a record do not matter (the remake lower-cases and trims).
:func:`parse` keeps every physical line, so :func:`serialize` gives back the same bytes
for an unchanged table; a record whose values were changed is written in the canonical
form ``group(A-B)`` / ``N(a,b,c)``, keeping its comment.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple, Union

from ..errors import FormatError, PathArg, excerpt
from ._limits import MAX_LINE_BYTES

__all__ = ["Group", "Link", "Comment", "CharacterAct", "parse", "serialize", "FILE_TYPE", "FILE_NAMES",
           "MAX_POSE_ID", "MAX_GROUP_SPAN", "MAX_RECORD_LINES", "MAX_RECORDS", "MAX_TARGETS", "MAX_FILE_BYTES"]

#: The names the table goes by (matched case-insensitively): the remake's resource name, and
#: ``character.act`` as the remake's comments call it (ActionInterrupt.cs ``CommonAction.Attack``).
FILE_NAMES = ("characteract", "character.act")
#: Largest pose id a record may name (the game's are below 600; .pos ids are far below this).
MAX_POSE_ID = 99_999
#: Most poses one ``group(A-B)`` may span (the game's widest is 6).
MAX_GROUP_SPAN = 1000
#: Most physical lines one record may run over (the game's longest is 13).
MAX_RECORD_LINES = 10_000
#: Most records (groups, links, runs of comment lines) a table may hold (the game's: ~420),
#: and most link targets in all (the game's: ~1500).  Each costs ~250 bytes of Python
#: objects: these keep a hostile file's memory bounded (a 4-byte record ``1()`` is 60x).
MAX_RECORDS = 10_000
MAX_TARGETS = 100_000
#: Largest file read (the game's are 7-10 KB).
MAX_FILE_BYTES = 4 << 20

_GROUP_RE = re.compile(rb"group[ \t]*\([ \t]*(\d+)[ \t]*(?:-[ \t]*(\d+)[ \t]*)?\)", re.IGNORECASE)
_LINK_RE = re.compile(rb"(\d+)[ \t]*\(([\d \t,]*)\)")
_BLANKS = b" \t\r\x0b\x0c"


@dataclass(slots=True)
class Group:
    """``group(first-last)``: poses ``first..last`` share key-map row ``row`` (1-based)."""

    first: int
    last: int
    row: int = 0
    line: int = 0                                  # first physical line (1-based; 0 = made in code)
    raw: bytes = field(default=b"", repr=False, compare=False)

    @property
    def poses(self) -> range:
        return range(self.first, self.last + 1)

    def _text(self) -> bytes:
        return (f"group({self.first})" if self.first == self.last else f"group({self.first}-{self.last})").encode()

    def _key(self) -> Tuple[int, ...]:
        return (self.first, self.last)


@dataclass(slots=True)
class Link:
    """``source(targets...)``: from pose ``source`` the moves ``targets`` may follow (in
    file order, repeats kept as written; the game ignores a repeat)."""

    source: int
    targets: List[int]
    line: int = 0
    raw: bytes = field(default=b"", repr=False, compare=False)

    def _text(self) -> bytes:
        return f"{self.source}({','.join(str(t) for t in self.targets)})".encode()

    def _key(self) -> Tuple[int, ...]:
        return (self.source, *self.targets)


@dataclass(slots=True)
class Comment:
    """A run of blank and comment-only lines, kept as their bytes (joined by ``\\n``, no
    final line end)."""

    raw: bytes
    line: int = 0

    @property
    def texts(self) -> List[str]:
        """The comments decoded, one per non-blank line (Big5 or GBK, whichever reads as
        text: the .pos names' rule, :func:`meteor_anim.formats.pos.names.decode_name`)."""
        from .pos.names import decode_name
        out = []
        for ln in self.raw.split(b"\n"):
            body = ln.strip(_BLANKS)
            if body:
                out.append(decode_name(body[1:] if body.startswith(b"#") else body)[0])
        return out


Record = Union[Group, Link, Comment]


@dataclass
class CharacterAct:
    """The combo table: its records in file order (groups, links, comment lines)."""

    records: List[Record] = field(default_factory=list)
    newline: str = "\n"
    final_newline: bool = True

    @property
    def groups(self) -> List[Group]:
        return [r for r in self.records if isinstance(r, Group)]

    @property
    def links(self) -> List[Link]:
        return [r for r in self.records if isinstance(r, Link)]

    def renumber(self) -> None:
        """Set every group's ``row`` from its place in the file (after adding or removing groups)."""
        row = 0
        for r in self.records:
            if isinstance(r, Group):
                row += 1
                r.row = row

    def counts(self) -> Dict[str, int]:
        groups, links = self.groups, self.links
        return {"groups": len(groups), "grouped_poses": sum(len(g.poses) for g in groups),
                "links": len(links), "link_targets": sum(len(k.targets) for k in links),
                "comment_lines": sum(len(r.texts) for r in self.records if isinstance(r, Comment))}


FILE_TYPE = CharacterAct


def _number(tok: bytes, what: str, path: PathArg, line: int) -> int:
    if len(tok) > 6 or int(tok) > MAX_POSE_ID:
        raise FormatError(f"{what} {excerpt(tok)} is beyond the largest pose id {MAX_POSE_ID}", path, line=line)
    return int(tok)


def _content(raw: bytes) -> bytes:
    """A physical line without its comment and blanks."""
    i = raw.find(b"#")
    return (raw if i < 0 else raw[:i]).strip(_BLANKS)


def _record(text: bytes, path: PathArg, line: int) -> Tuple[str, int, List[int]]:
    """One record's content (comments and line breaks removed): ("group", first, [last]) or
    ("link", source, targets)."""
    m = _GROUP_RE.fullmatch(text)
    if m:
        a = _number(m.group(1), "group start", path, line)
        b = a if m.group(2) is None else _number(m.group(2), "group end", path, line)
        if b < a:
            raise FormatError(f"group {excerpt(text)} ends before it starts", path, line=line)
        if b - a >= MAX_GROUP_SPAN:
            raise FormatError(f"group {excerpt(text)} spans {b - a + 1} poses (limit {MAX_GROUP_SPAN})",
                              path, line=line)
        return "group", a, [b]
    m = _LINK_RE.fullmatch(text)
    if m:
        src = _number(m.group(1), "pose", path, line)
        inner = m.group(2).replace(b" ", b"").replace(b"\t", b"")
        if not inner:
            return "link", src, []
        parts = inner.split(b",")
        if len(parts) > MAX_TARGETS:
            raise FormatError(f"link of pose {src} names {len(parts)} targets (limit {MAX_TARGETS})", path,
                              line=line)
        if any(not p for p in parts):
            raise FormatError(f"link {excerpt(text)} has an empty target", path, line=line)
        return "link", src, [_number(p, "target", path, line) for p in parts]
    raise FormatError(f"expected group(A), group(A-B) or N(a,b,...), found {excerpt(text)}", path, line=line)


def _long(raw: bytes, path: PathArg, line: int) -> None:
    if len(raw) > MAX_LINE_BYTES:
        raise FormatError(f"line is {len(raw)} bytes long (limit {MAX_LINE_BYTES})", path, line=line)


def parse(data: bytes, path: PathArg = None) -> CharacterAct:
    """Read a ``characteract`` table; a record that is not ``group(A)``, ``group(A-B)`` or
    ``N(a,b,...)`` is a :class:`FormatError` naming its line."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError("parse() takes the file's bytes")
    data = bytes(data)
    if len(data) > MAX_FILE_BYTES:
        raise FormatError(f"is {len(data)} bytes; a combo table is at most {MAX_FILE_BYTES}", path)
    if b"\x00" in data:
        raise FormatError("holds NUL bytes: not a text file", path, line=data.count(b"\n", 0, data.index(b"\x00")) + 1)
    if not data:
        return CharacterAct()
    lines = data.split(b"\n")
    final = data.endswith(b"\n")
    if final:
        lines.pop()
    out = CharacterAct(newline="\r\n" if lines[0].endswith(b"\r") else "\n", final_newline=final)
    recs = out.records
    row = targets = 0
    i, n = 0, len(lines)
    while i < n:
        _long(lines[i], path, i + 1)
        if len(recs) >= MAX_RECORDS:
            raise FormatError(f"holds more than {MAX_RECORDS} records", path, line=i + 1)
        start = i
        text = _content(lines[i])
        if not text:                       # a run of blank / comment lines: one record
            while i + 1 < n and not _content(lines[i + 1]):
                i += 1
                _long(lines[i], path, i + 1)
            i += 1
            recs.append(Comment(b"\n".join(lines[start:i]), start + 1))
            continue
        # a record continues while it ends with ',' (blank and comment lines in between are
        # skipped by the game, so they belong to the record here)
        parts = [text]
        last = text
        while last.endswith(b","):          # (parts joined once: no quadratic concatenation)
            i += 1
            if i >= n:
                raise FormatError(f"record {excerpt(parts[0])} ends with ',' at the end of the file", path,
                                  line=start + 1)
            if i - start >= MAX_RECORD_LINES:
                raise FormatError(f"record runs over more than {MAX_RECORD_LINES} lines", path, line=start + 1)
            _long(lines[i], path, i + 1)
            piece = _content(lines[i])
            if piece:
                parts.append(piece)
                last = piece
        text = b"".join(parts) if len(parts) > 1 else text
        i += 1
        kind, a, rest = _record(text, path, start + 1)
        raw = lines[start] if i == start + 1 else b"\n".join(lines[start:i])
        if kind == "group":
            row += 1
            recs.append(Group(a, rest[0], row, start + 1, raw))
        else:
            targets += len(rest)
            if targets > MAX_TARGETS:
                raise FormatError(f"links name more than {MAX_TARGETS} targets in all", path, line=start + 1)
            recs.append(Link(a, rest, start + 1, raw))
    return out


def _values(raw: bytes) -> Optional[Tuple[int, ...]]:
    """The values a record's bytes hold, or None if they do not read as one record."""
    text = b"".join(_content(ln) for ln in raw.split(b"\n"))
    try:
        kind, a, rest = _record(text, None, 0)
    except FormatError:
        return None
    return (a, *rest) if kind == "group" else (-1, a, *rest)


def _record_bytes(r: Record, nl: bytes) -> bytes:
    if isinstance(r, Comment):
        return r.raw
    key = (r.first, r.last) if isinstance(r, Group) else (-1, r.source, *r.targets)
    if r.raw and _values(r.raw) == key:
        return r.raw
    # changed (or made in code): canonical text, keeping the comment of its first line
    first = r.raw.split(b"\n", 1)[0].rstrip(b"\r")
    j = first.find(b"#")
    tail = b"" if j < 0 else b" " + first[j:]
    return r._text() + tail + (b"\r" if nl == b"\r\n" else b"")


def serialize(table: CharacterAct) -> bytes:
    """The table's bytes: unchanged records exactly as read, changed ones canonical."""
    if not isinstance(table, CharacterAct):
        raise TypeError(f"serialize() takes a CharacterAct, not {type(table).__name__}")
    nl = table.newline.encode()
    if nl not in (b"\n", b"\r\n"):
        raise FormatError(f"newline must be '\\n' or '\\r\\n', got {table.newline!r}")
    for r in table.records:
        if isinstance(r, Group):
            if not (0 <= r.first <= r.last <= MAX_POSE_ID and r.last - r.first < MAX_GROUP_SPAN):
                raise FormatError(f"group({r.first}-{r.last}) is not a range of pose ids in [0, {MAX_POSE_ID}] "
                                  f"of at most {MAX_GROUP_SPAN}")
        elif isinstance(r, Link):
            if not all(0 <= v <= MAX_POSE_ID for v in (r.source, *r.targets)):
                raise FormatError(f"link {r.source}: pose ids must be in [0, {MAX_POSE_ID}]")
        elif any(_content(ln) for ln in r.raw.split(b"\n")):
            raise FormatError(f"comment {excerpt(r.raw)} must be blank lines or lines starting with '#'")
    body = b"\n".join(_record_bytes(r, nl) for r in table.records)
    return body + (b"\n" if table.final_newline and table.records else b"")
