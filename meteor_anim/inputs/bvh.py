"""BVH reader: the hierarchy and the motion of a Biovision file, checked line by line.

The grammar is the common one (``HIERARCHY``, ``ROOT``/``JOINT``/``End Site`` blocks with
``OFFSET`` and ``CHANNELS``, then ``MOTION``, ``Frames:``, ``Frame Time:`` and one row of
numbers per frame).  Several ``ROOT`` blocks are accepted (each a separate tree).
Rotation channels compose in the order they are listed (``Zrotation Xrotation
Yrotation`` means ``R = Rz @ Rx @ Ry``), angles in degrees; a position channel holds the
joint's whole local translation and replaces ``OFFSET`` (the convention of the project's
own BVH export and of Blender's importer).

Robustness: the file is parsed without recursion (a depth counter), every count is
bounded before anything is allocated, the motion numbers are read by numpy in one pass
and every value must be finite.  Anything wrong is a :class:`FormatError` naming the
line.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from ..errors import FormatError, PathArg

__all__ = ["BvhFile", "parse", "MAX_BVH_BYTES", "MAX_JOINTS", "MAX_FRAMES", "MAX_DEPTH", "CHANNEL_NAMES"]

#: Largest BVH accepted (a long motion-capture take is a few tens of MB).
MAX_BVH_BYTES = 256 << 20
#: Most joints one file may declare (motion-capture rigs have < 100, the game's 36).
MAX_JOINTS = 1024
#: Most words before MOTION (a joint takes about 21: JOINT, name, braces, OFFSET, CHANNELS,
#: End Site); each costs ~45 bytes as a Python object, so this also bounds the memory.
MAX_WORDS = 24 * MAX_JOINTS
#: Longest line of the hierarchy (its lines are a few dozen bytes).
MAX_HIERARCHY_LINE = 1 << 16
#: Most frames one file may declare (an hour at 120 fps).
MAX_FRAMES = 432_000
#: Deepest nesting of joints.
MAX_DEPTH = 1024
#: Largest absolute value of an OFFSET or a motion number.
MAX_ABS_VALUE = 1e9
CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
_CHANNEL_LOWER = {c.lower(): c for c in CHANNEL_NAMES}
# unambiguous (one way to match any string), so a long token cannot make the regex backtrack
_NUMBER = re.compile(rb"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?\Z")
_WS = re.compile(rb"\s*")
_BLANK = re.compile(rb"[ \t]*")
_WORD = re.compile(rb"\S*")
_MOTION_CHARS = re.compile(rb"[^0-9eE+\-.\s]")


@dataclass(eq=False)
class BvhFile:
    """A parsed BVH: joints in file order (parents before children) and the motion.

    ``channels[j]`` lists joint ``j``'s channel names in file order; ``columns[j]`` is the
    index of its first column in :attr:`motion` (F, C).  ``end_sites[j]`` is the End Site
    offset of a leaf joint (or None)."""

    names: List[str]
    parents: np.ndarray            # (J,) int64, -1 for a root
    offsets: np.ndarray            # (J,3) float64
    channels: List[Tuple[str, ...]]
    columns: np.ndarray            # (J,) int64
    end_sites: List[Optional[np.ndarray]]
    frame_time: float
    motion: np.ndarray             # (F, C) float64
    lines: Tuple[int, int] = (0, 0)  # (line of "MOTION", line of the first frame), 1-based

    @property
    def num_joints(self) -> int:
        return len(self.names)

    @property
    def num_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def num_channels(self) -> int:
        return int(self.motion.shape[1])

    def local_transforms(self, first: int = 0, count: Optional[int] = None) -> Tuple[np.ndarray, np.ndarray]:
        """Local rotations (F,J,4) ``w x y z`` and translations (F,J,3) of frames
        ``first .. first + count - 1`` (default all), in the file's own axes and units:
        rotation channels composed in their listed order, position channels replacing OFFSET."""
        motion = self.motion[first:None if count is None else first + count]
        f, j = len(motion), self.num_joints
        rot = np.zeros((f, j, 4))
        rot[..., 0] = 1.0
        pos = np.broadcast_to(self.offsets, (f, j, 3)).copy()
        for k in range(j):
            col = int(self.columns[k])
            q = None
            for c in self.channels[k]:
                v = motion[:, col]
                col += 1
                axis = "XYZ".index(c[0])
                if c.endswith("position"):
                    pos[:, k, axis] = v
                else:
                    h = np.radians(v) * 0.5
                    a = np.zeros((f, 4))
                    a[:, 0] = np.cos(h)
                    a[:, 1 + axis] = np.sin(h)
                    q = a if q is None else _qmul(q, a)
            if q is not None:
                rot[:, k] = q
        return rot, pos


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


class _Lines:
    """Tokens of the hierarchy part with their 1-based line numbers."""

    def __init__(self, data: bytes, path: PathArg) -> None:
        self.path = path
        self.toks: List[Tuple[bytes, int]] = []
        self.i = 0
        self.motion_at = -1          # byte offset just after the "MOTION" token
        self.motion_line = 0
        pos = 0
        line = 1
        n = len(data)
        while pos < n:
            end = data.find(b"\n", pos)
            if end < 0:
                end = n
            raw = data[pos:end]
            if len(raw) > MAX_HIERARCHY_LINE:
                # only MOTION may start a long line (the motion rows, or a file whose lines end in CR)
                cut = raw.find(b"MOTION", 0, MAX_HIERARCHY_LINE)
                if cut < 0:
                    raise FormatError(f"line of {len(raw)} bytes before MOTION; at most {MAX_HIERARCHY_LINE}",
                                      path, line=line)
                raw = raw[:cut + len(b"MOTION")]
            for t in raw.split():
                if t == b"MOTION":
                    self.toks.append((t, line))
                    self.motion_at = pos + raw.index(b"MOTION") + len(b"MOTION")
                    self.motion_line = line
                    return
                self.toks.append((t, line))
                if len(self.toks) > MAX_WORDS:
                    raise FormatError(f"more than {MAX_WORDS} words before MOTION", path, line=line)
            pos = end + 1
            line += 1

    def err(self, reason: str, line: Optional[int] = None) -> FormatError:
        if line is None:
            line = self.toks[min(self.i, len(self.toks) - 1)][1] if self.toks else 1
        return FormatError(reason, self.path, line=line)

    def next(self, what: str) -> Tuple[bytes, int]:
        if self.i >= len(self.toks):
            last = self.toks[-1][1] if self.toks else 1
            raise FormatError(f"file ends where {what} was expected", self.path, line=last)
        t = self.toks[self.i]
        self.i += 1
        return t

    def expect(self, word: bytes) -> int:
        t, line = self.next(repr(word.decode()))
        if t != word:
            raise self.err(f"expected {word.decode()!r}, found {_show(t)}", line)
        return line

    def number(self, what: str) -> float:
        t, line = self.next(what)
        if len(t) > 64 or not _NUMBER.match(t):
            raise self.err(f"{what}: expected a number, found {_show(t)}", line)
        v = float(t)
        if not abs(v) <= MAX_ABS_VALUE:
            raise self.err(f"{what}: {_show(t)} is beyond ±{MAX_ABS_VALUE:g}", line)
        return v

    def integer(self, what: str, lo: int, hi: int) -> int:
        t, line = self.next(what)
        if not re.fullmatch(rb"[+-]?\d{1,12}", t):
            raise self.err(f"{what}: expected a whole number, found {_show(t)}", line)
        v = int(t)
        if not lo <= v <= hi:
            raise self.err(f"{what} {v} is outside {lo}..{hi}", line)
        return v


def _show(t: bytes) -> str:
    s = t[:40].decode("utf-8", "replace")
    return repr(s) + ("..." if len(t) > 40 else "")


def parse(data: bytes, path: PathArg = None) -> BvhFile:
    """Parse the bytes of a BVH file (see the module doc for the grammar and limits)."""
    if len(data) > MAX_BVH_BYTES:
        raise FormatError(f"file is {len(data)} bytes; the limit for BVH is {MAX_BVH_BYTES}", path)
    if data[:3] == b"\xef\xbb\xbf":
        data = data[3:]
    lx = _Lines(data, path)
    lx.expect(b"HIERARCHY")
    names: List[str] = []
    parents: List[int] = []
    offsets: List[Tuple[float, float, float]] = []
    channels: List[Tuple[str, ...]] = []
    end_sites: List[Optional[np.ndarray]] = []
    seen = set()
    stack: List[int] = []            # open joints; -2 marks an End Site block
    roots = 0
    while True:
        t, line = lx.next("ROOT, JOINT, End Site, '}' or MOTION")
        if t == b"MOTION":
            if stack:
                raise lx.err(f"MOTION inside the block of joint {names[stack[-1]]!r} ({len(stack)} "
                             "'}' missing)", line)
            break
        if t in (b"ROOT", b"JOINT"):
            if (t == b"ROOT") != (not stack):
                raise lx.err("ROOT must be at the top level and JOINT inside a joint" if t == b"JOINT"
                             else "ROOT inside a joint (use JOINT)", line)
            if stack and stack[-1] == -2:
                raise lx.err("a joint inside an End Site", line)
            nm, nline = lx.next("a joint name")
            if nm in (b"{", b"}"):
                raise lx.err(f"{t.decode()} without a name", nline)
            name = nm.decode("utf-8", "replace")
            if name in seen:
                raise lx.err(f"joint name {name!r} appears twice", nline)
            if len(names) >= MAX_JOINTS:
                raise lx.err(f"more than {MAX_JOINTS} joints", nline)
            if len(stack) >= MAX_DEPTH:
                raise lx.err(f"joints nest deeper than {MAX_DEPTH}", nline)
            seen.add(name)
            roots += t == b"ROOT"
            lx.expect(b"{")
            j = len(names)
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            lx.expect(b"OFFSET")
            offsets.append((lx.number("OFFSET x"), lx.number("OFFSET y"), lx.number("OFFSET z")))
            cw, cline = lx.next("CHANNELS")
            chans: Tuple[str, ...] = ()
            if cw == b"CHANNELS":
                k = lx.integer("channel count", 0, 6)
                got = []
                for _ in range(k):
                    c, l2 = lx.next("a channel name")
                    cn = _CHANNEL_LOWER.get(c.decode("latin-1").lower())
                    if cn is None:
                        raise lx.err(f"unknown channel {_show(c)}; expected one of {', '.join(CHANNEL_NAMES)}", l2)
                    if cn in got:
                        raise lx.err(f"channel {cn} listed twice for joint {name!r}", l2)
                    got.append(cn)
                chans = tuple(got)
            else:
                lx.i -= 1                    # a joint without channels (rare, but legal)
            channels.append(chans)
            end_sites.append(None)
            stack.append(j)
        elif t == b"End":
            lx.expect(b"Site")
            if not stack or stack[-1] < 0:
                raise lx.err("End Site outside a joint", line)
            lx.expect(b"{")
            lx.expect(b"OFFSET")
            end_sites[stack[-1]] = np.array([lx.number("End Site x"), lx.number("End Site y"),
                                             lx.number("End Site z")])
            stack.append(-2)
        elif t == b"}":
            if not stack:
                raise lx.err("'}' without an open block", line)
            stack.pop()
        else:
            raise lx.err(f"expected ROOT, JOINT, End Site or '}}', found {_show(t)}", line)
    if not names:
        raise lx.err("no joints before MOTION")
    # MOTION ------------------------------------------------------------------------
    rest = data[lx.motion_at:]
    base_line = lx.motion_line
    hd = _motion_header(rest)
    if hd is None:
        raise FormatError("expected 'Frames: N' and 'Frame Time: T' after MOTION", path, line=base_line + 1)
    (f_at, ftxt), (t_at, ttxt), end, eol = hd
    header_lines = rest[:end].count(b"\n") + (1 if eol == b"\r" else 0)
    fline = base_line + rest[:f_at].count(b"\n")
    if not re.fullmatch(rb"\d{1,12}", ftxt):
        raise FormatError(f"Frames: expected a whole number, found {_show(ftxt)}", path, line=fline)
    frames = int(ftxt)
    if frames > MAX_FRAMES:
        raise FormatError(f"Frames: {frames} is more than {MAX_FRAMES}", path, line=fline)
    tline = base_line + rest[:t_at].count(b"\n")
    if len(ttxt) > 64 or not _NUMBER.match(ttxt) or not (0 < float(ttxt) <= 10.0):
        raise FormatError(f"Frame Time: expected seconds in (0, 10], found {_show(ttxt)}", path, line=tline)
    frame_time = float(ttxt)
    body = rest[end:]
    first_line = base_line + header_lines
    cols = np.cumsum([0] + [len(c) for c in channels])
    width = int(cols[-1])
    values = _motion(body, frames * width, path, first_line)
    if frames and width == 0:
        values = np.zeros(0)
    motion = values.reshape(frames, width)
    return BvhFile(names, np.asarray(parents, np.int64), np.asarray(offsets, np.float64).reshape(-1, 3),
                   channels, cols[:-1].astype(np.int64), end_sites, frame_time, motion, (base_line, first_line))


def _motion_header(rest: bytes) -> Optional[Tuple[Tuple[int, bytes], Tuple[int, bytes], int, bytes]]:
    """``Frames: N`` and ``Frame Time: T`` after MOTION, read with a cursor (each step one
    greedy scan, no backtracking: a run of a million blanks costs one pass).  Returns
    ((offset, N text), (offset, T text), end of the Frame Time line, its line break)."""
    i = _WS.match(rest, 0).end()                       # type: ignore[union-attr]
    if not rest.startswith(b"Frames:", i):
        return None
    i = _BLANK.match(rest, i + 7).end()                # type: ignore[union-attr]
    f_at, i = i, _WORD.match(rest, i).end()            # type: ignore[union-attr]
    ftxt = rest[f_at:i]
    i = _WS.match(rest, i).end()                       # type: ignore[union-attr]
    if not rest.startswith(b"Frame", i):
        return None
    j = _BLANK.match(rest, i + 5).end()                # type: ignore[union-attr]
    if j == i + 5 or not rest.startswith(b"Time:", j):
        return None
    i = _BLANK.match(rest, j + 5).end()                # type: ignore[union-attr]
    t_at, i = i, _WORD.match(rest, i).end()            # type: ignore[union-attr]
    ttxt = rest[t_at:i]
    i = _BLANK.match(rest, i).end()                    # type: ignore[union-attr]
    for eol in (b"\r\n", b"\n", b"\r"):
        if rest.startswith(eol, i):
            return (f_at, ftxt), (t_at, ttxt), i + len(eol), eol
    if i == len(rest):
        return (f_at, ftxt), (t_at, ttxt), i, b""
    return None


def _motion(body: bytes, count: int, path: PathArg, first_line: int) -> np.ndarray:
    """``count`` finite numbers from the motion rows (one numpy pass; the line of the first
    bad token is searched only when something is wrong)."""
    bad = _MOTION_CHARS.search(body)
    if bad is not None:
        raise FormatError(f"motion data: unexpected character {_show(body[bad.start():bad.start() + 1])}",
                          path, line=first_line + body.count(b"\n", 0, bad.start()))
    text = body.decode("ascii")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            vals = np.fromstring(text, dtype=np.float64, sep=" ") if text.strip() else np.zeros(0)
        except (ValueError, DeprecationWarning):
            vals = None
    if vals is None:
        _find_bad(body, path, first_line)
        raise FormatError("motion data is not a list of numbers", path, line=first_line)
    if vals.size != count:
        rows = body.count(b"\n") + 1
        raise FormatError(f"motion data: expected {count} numbers (Frames x channels), found {vals.size}",
                          path, line=first_line + min(rows - 1, max(0, body.rstrip().count(b"\n"))))
    big = ~(np.abs(vals) <= MAX_ABS_VALUE)
    if big.any():
        k = int(np.argmax(big))
        reason = f"value {vals[k]!r} is beyond ±{MAX_ABS_VALUE:g}"
        del vals, big
        _find_index(body, k, path, first_line, reason)
    return vals


#: a token that is not a number (the regex engine scans; Python never loops over tokens)
_BAD_TOKEN = re.compile(rb"(?<!\S)(?![-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?(?!\S))\S+")


def _find_bad(body: bytes, path: PathArg, first_line: int) -> None:
    """The line of the first token that is not a number (one regex scan: a 1 MB line must
    not become half a million Python objects, nor a Python loop)."""
    m = _BAD_TOKEN.search(body)
    if m is not None:
        raise FormatError(f"motion data: expected a number, found {_show(m.group())}", path,
                          line=first_line + body.count(b"\n", 0, m.start()))


def _find_index(body: bytes, k: int, path: PathArg, first_line: int, reason: str) -> None:
    """The line of the ``k``-th number (0-based): token starts found with numpy."""
    a = np.frombuffer(body, np.uint8)
    ws = (a == 32) | ((a >= 9) & (a <= 13))
    first = ~ws
    first[1:] &= ws[:-1]
    starts = np.flatnonzero(first)
    at = int(starts[k]) if k < len(starts) else 0
    raise FormatError(f"motion data: {reason}", path, line=first_line + body.count(b"\n", 0, at))
