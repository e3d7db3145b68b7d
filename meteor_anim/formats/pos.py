"""Reader and writer for ``.pos``, the action table of a Meteor Blade character.

A ``.pos`` file lists numbered poses (moves).  Each names a frame range in an
``.amb`` file plus timing segments, attack volumes, weapon trails and combo windows.
The full specification is in ``docs/formats.md`` §4.

Design notes (why the code looks the way it does):

* Speed: P0.pos has ~18k lines and must parse in well under 20 ms, so the main loop
  works on ``bytes.split()`` tokens and handles the common ``Key value`` line inline,
  collecting values in a dict per block and building each dataclass once, at its
  ``}``.  Any line that is not plain (braces glued to words, comments, quoted
  strings, unknown keys) goes through a careful tokenizer and the general token
  processor.  Both paths share one state, so the fast path is only a shortcut
  (``_FAST = False`` switches it off; the tests compare the two).  Byte checks use
  int needles (``95 in tok``): a bytes needle costs six times as much.
* Fidelity: every pose keeps a handle on the exact bytes it was read from
  (``Pose._raw``, sliced on demand).  The writer emits those bytes again when the
  pose still equals what they parse to, and otherwise regenerates the pose in the
  game's layout, re-reading the original bytes to recover the pose's own keyword
  spellings and item order.  So an unedited file is written back byte for byte.
* Memory: the only per-line structure is the list of lines (8 bytes a line); line
  offsets are computed only when the writer needs them.
* No recursion: nesting is tracked with states and a depth counter, so a hostile
  file cannot exhaust the stack.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from array import array
from itertools import accumulate, islice
from typing import Any, Callable, Dict, Iterator, List, Literal, Optional, Sequence, Tuple, Union

from ._text import MAX_ABS_FLOAT, MAX_INT, MAX_LINE_BYTES
from ..errors import FormatError, PathArg

__all__ = ["Segment", "Attack", "Drag", "NextPose", "Pose", "PosFile", "FILE_TYPE",
           "parse", "serialize", "decode_name", "MAX_FILE_BYTES", "MAX_DEPTH", "MAX_BONES"]

#: A .pos file is a few hundred KB; refuse anything absurdly larger before splitting it.
MAX_FILE_BYTES = 64 << 20
#: Deepest brace nesting accepted (real files nest 2 deep: pose -> block).
MAX_DEPTH = 64
#: Most bone names one Attack may list (real files list at most 6).
MAX_BONES = 1024

_FAST = True  # the inline fast path; tests switch it off to cross-check the general path


# ---------------------------------------------------------------------------------------
# data model
# ---------------------------------------------------------------------------------------

def _bones_from_raw(raw: List[str]) -> List[str]:
    """.pos lists write Biped names with spaces ("bau R Hand"); the .bnc uses underscores."""
    return [b.replace(" ", "_") for b in raw]


@dataclass(eq=False, slots=True)
class Segment:
    """A time segment (``Blend`` or ``Action`` block) inside a pose.

    A frame inside the segment lasts ``1/(fps*speed)``; ``speed`` None (absent) or 0
    counts as 1.  ``kind`` is ``"blend"`` or ``"action"``.
    """

    kind: str
    start: int
    end: int
    speed: Optional[float] = None
    extra: Dict[str, str] = field(default_factory=dict)  # unknown keys, kept
    _keys: Optional[dict] = field(default=None, init=False, repr=False)
    _order: Optional[list] = field(default=None, init=False, repr=False)

    @property
    def effective_speed(self) -> float:
        """The speed the game plays the segment at (absent or 0 means 1)."""
        return self.speed if self.speed else 1.0

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Segment):
            return NotImplemented
        return (self.kind == other.kind and self.start == other.start and self.end == other.end
                and self.speed == other.speed and self.extra == other.extra)


@dataclass(eq=False, slots=True)
class Attack:
    """An ``Attack`` block: bones that hit during ``start..end`` and what a hit does."""

    bones_raw: List[str] = field(default_factory=list)
    bones: List[str] = field(default_factory=list)
    start: Optional[int] = None
    end: Optional[int] = None
    attack_type: Optional[int] = None
    check_friend: Optional[int] = None
    defense_value: Optional[float] = None
    defense_move: Optional[float] = None   # fractional in real files (0.6)
    target_value: Optional[float] = None
    target_move: Optional[float] = None    # fractional in real files (1.25)
    target_pose: Optional[int] = None
    target_pose_front: Optional[int] = None
    target_pose_back: Optional[int] = None
    target_pose_left: Optional[int] = None
    target_pose_right: Optional[int] = None
    extra: Dict[str, str] = field(default_factory=dict)
    _keys: Optional[dict] = field(default=None, init=False, repr=False)
    _order: Optional[list] = field(default=None, init=False, repr=False)

    def written_bones(self) -> List[str]:
        """The names as they will be written: ``bones_raw`` while it still matches
        ``bones``, else ``bones`` with underscores turned back into spaces."""
        if _bones_from_raw(self.bones_raw) == list(self.bones):
            return list(self.bones_raw)
        return [b.replace("_", " ") for b in self.bones]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Attack):
            return NotImplemented
        return (list(self.bones) == list(other.bones)
                and self.written_bones() == other.written_bones()
                and all(getattr(self, a) == getattr(other, a) for a in _ATTACK_ATTRS)
                and self.extra == other.extra)


@dataclass(eq=False, slots=True)
class Drag:
    """A ``Drag`` block: a weapon trail drawn during ``start..end``."""

    start: Optional[int] = None
    end: Optional[int] = None
    time: Optional[float] = None
    color: Optional[Tuple[int, int, int]] = None
    extra: Dict[str, str] = field(default_factory=dict)
    _keys: Optional[dict] = field(default=None, init=False, repr=False)
    _order: Optional[list] = field(default=None, init=False, repr=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Drag):
            return NotImplemented
        return (self.start == other.start and self.end == other.end and self.time == other.time
                and (None if self.color is None else tuple(self.color))
                == (None if other.color is None else tuple(other.color))
                and self.extra == other.extra)


@dataclass(eq=False, slots=True)
class NextPose:
    """A ``NextPose`` block: the combo window in which the next input is accepted."""

    start: Optional[int] = None
    end: Optional[int] = None
    time: Optional[float] = None
    extra: Dict[str, str] = field(default_factory=dict)
    _keys: Optional[dict] = field(default=None, init=False, repr=False)
    _order: Optional[list] = field(default=None, init=False, repr=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, NextPose):
            return NotImplemented
        return (self.start == other.start and self.end == other.end and self.time == other.time
                and self.extra == other.extra)


@dataclass(eq=False, slots=True)
class Pose:
    """One ``Pose N { ... }`` entry.

    ``name``/``name_raw``: the text after ``#`` on the Pose line (decoded, blanks
    stripped) and its exact bytes.  ``name_raw`` is written as long as ``name`` is
    unchanged; assign a new ``name`` and the writer encodes it (``name_codec`` first,
    then Big5, then GBK, preferring bytes that read back as the same text).
    Placeholder poses (``{}``) have every field None: see ``empty``.
    """

    id: int
    name: Optional[str] = None
    name_raw: Optional[bytes] = None
    name_codec: Optional[str] = None
    source: Optional[int] = None
    start: Optional[int] = None
    end: Optional[int] = None
    loop_start: Optional[int] = None
    loop_end: Optional[int] = None
    effect_type: Optional[int] = None
    effect_id: Optional[str] = None
    link: Optional[int] = None
    segments: List[Segment] = field(default_factory=list)
    attacks: List[Attack] = field(default_factory=list)
    drags: List[Drag] = field(default_factory=list)
    next_poses: List[NextPose] = field(default_factory=list)
    extra: Dict[str, str] = field(default_factory=dict)
    # layout kept from the file (not part of equality)
    _keys: Optional[dict] = field(default=None, init=False, repr=False)
    _order: Optional[list] = field(default=None, init=False, repr=False)
    _src: Optional[tuple] = field(default=None, init=False, repr=False)  # (_Source, line span)
    _name_read: Optional[Tuple[bytes, str]] = field(default=None, init=False, repr=False)

    @property
    def _raw(self) -> Optional[bytes]:
        """The exact bytes this pose was read from (header line to closing brace)."""
        if self._src is None:
            return None
        src, a, b, _ = self._src
        return src.data[src.offset(a):src.offset(b)]

    @property
    def _trail(self) -> bytes:
        """The blank/comment lines that followed the pose in its file."""
        if self._src is None:
            return b""
        src, _, b, c = self._src
        return src.data[src.offset(b):src.offset(c)]

    @property
    def empty(self) -> bool:
        """True for placeholder poses (``{}`` or no ``source``): the game has no move here."""
        return self.source is None

    def written_name(self) -> Optional[bytes]:
        """The bytes that will follow ``#`` when this pose is written (None: no name)."""
        if self.name is None:
            return None
        raw = self.name_raw
        if raw is not None:
            read = self._name_read
            if read is not None and read[0] == raw:
                if read[1] == self.name:        # unchanged since parse
                    return bytes(raw)
            elif decode_name(raw)[0] == self.name:
                return bytes(raw)
        return _encode_name(self.name, self.name_codec)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Pose):
            return NotImplemented
        return (self.id == other.id and self.name == other.name
                and _written_or_none(self) == _written_or_none(other)
                and all(getattr(self, a) == getattr(other, a) for a in _POSE_ATTRS)
                and self.segments == other.segments and self.attacks == other.attacks
                and self.drags == other.drags and self.next_poses == other.next_poses
                and self.extra == other.extra)


def _written_or_none(p: "Pose") -> Optional[bytes]:
    """written_name() for comparisons: a name no codec can hold compares by text only."""
    try:
        return p.written_name()
    except ValueError:
        return None


@dataclass(eq=False)
class PosFile:
    """A whole ``.pos`` file: poses in file order plus what is needed to write it back."""

    poses: List[Pose] = field(default_factory=list)
    newline: str = "\n"
    header: List[bytes] = field(default_factory=list)  # blank/comment lines before the first Pose
    _header_raw: Optional[bytes] = field(default=None, init=False, repr=False)

    def by_id(self) -> Dict[int, Pose]:
        return {p.id: p for p in self.poses}

    def get(self, pose_id: int, default: Optional[Pose] = None) -> Optional[Pose]:
        for p in self.poses:
            if p.id == pose_id:
                return p
        return default

    def __len__(self) -> int:
        return len(self.poses)

    def __iter__(self) -> Iterator[Pose]:
        return iter(self.poses)

    def __eq__(self, other: object) -> bool:
        """Same poses and header lines; the line ending is layout, not content."""
        if not isinstance(other, PosFile):
            return NotImplemented
        return self.poses == other.poses and list(self.header) == list(other.header)


FILE_TYPE = PosFile

_POSE_ATTRS = ("source", "start", "end", "loop_start", "loop_end", "effect_type", "effect_id", "link")
_ATTACK_ATTRS = ("start", "end", "attack_type", "check_friend", "defense_value", "defense_move",
                 "target_value", "target_move", "target_pose", "target_pose_front",
                 "target_pose_back", "target_pose_left", "target_pose_right")


# ---------------------------------------------------------------------------------------
# names: Big5 or GBK, decided per name
# ---------------------------------------------------------------------------------------

# Python's "cp950" is the Big5 that Traditional-Chinese Windows (where these files were
# written) uses; "gbk" is cp936.  Both are what the game's era tools produced.
_CODECS = {"big5": "cp950", "gbk": "gbk"}
_score_cache: Dict[str, float] = {}


def _char_score(ch: str) -> float:
    """How plausible ``ch`` is in a move name.  The codec tables act as frequency lists:
    Big5 level 1 holds the 5401 common Traditional characters, GB2312 level 1 the 3755
    common Simplified ones; mis-decoded bytes land on rare characters, kana, Cyrillic,
    box drawing or private-use code points instead."""
    s = _score_cache.get(ch)
    if s is not None:
        return s
    o = ord(ch)
    if o < 0x80:
        s = 0.0
    else:
        b5 = _code(ch, "cp950")
        gb = _code(ch, "gb2312")
        if 0xA440 <= b5 <= 0xC67E:
            s = 3.0                                   # common Traditional
        elif 0xB0A1 <= gb <= 0xD7FE:
            s = 1.5                                   # common Simplified
        elif 0xC940 <= b5 <= 0xF9D5 or 0xD8A1 <= gb <= 0xF7FE:
            s = 0.5                                   # less common
        elif 0x4E00 <= o <= 0x9FFF or 0x3400 <= o <= 0x4DBF:
            s = -1.0                                  # rare ideograph
        elif 0x3000 <= o <= 0x303F or 0xFF00 <= o <= 0xFFEF or 0x3100 <= o <= 0x312F \
                or 0x2010 <= o <= 0x2027 or 0x2200 <= o <= 0x223F:
            s = -0.5                                  # CJK / full-width punctuation, bopomofo
        else:
            s = -3.0                                  # kana, Greek, Cyrillic, boxes, PUA ...
    if len(_score_cache) < 100_000:
        _score_cache[ch] = s
    return s


def _code(ch: str, codec: str) -> int:
    try:
        b = ch.encode(codec)
    except UnicodeEncodeError:
        return -1
    return int.from_bytes(b, "big") if len(b) == 2 else -1


_name_cache: Dict[bytes, Tuple[str, Optional[str], bool]] = {}


def decode_name(raw: bytes, vocab: Optional[frozenset] = None) -> Tuple[str, Optional[str]]:
    """Decode one pose name: ``(text, codec)`` with codec ``"ascii"``, ``"big5"`` or
    ``"gbk"``; surrounding blanks are stripped from the text.

    Each name is decoded on its own because the files mix both encodings.  When only
    one codec decodes the bytes it wins; when both do, the text whose characters are
    more plausible wins (common characters score high; kana, Cyrillic, box drawing,
    private use score low), and ties go to Big5 because most names are Big5.  A few
    names mix both encodings inside the name: codec ``"mixed"``, read character by
    character.  Bytes no reading covers give Big5 text with U+FFFD and codec None.

    ``vocab``: characters known from the other names of the same file; each one found
    in a candidate reading counts extra.  ``parse`` uses this for ambiguous names.
    """
    return _decode(bytes(raw), vocab)[:2]


def _decode(raw: bytes, vocab: Optional[frozenset] = None) -> Tuple[str, Optional[str], bool]:
    """(text, codec, ambiguous); ambiguous means file context could change the answer."""
    if vocab is None:
        hit = _name_cache.get(raw)
        if hit is not None:
            return hit
    res = _decode_uncached(raw, vocab)
    if vocab is None and len(_name_cache) < 20_000 and len(raw) < 256:
        _name_cache[raw] = res
    return res


def _score(text: str, vocab: Optional[frozenset]) -> float:
    s = sum(map(_char_score, text))
    if vocab:
        s += _VOCAB_BONUS * sum(1 for ch in text if ch in vocab)
    return s


def _decode_uncached(raw: bytes, vocab: Optional[frozenset]) -> Tuple[str, Optional[str], bool]:
    if raw.isascii():
        return raw.decode("ascii").strip(), "ascii", False
    cands: List[Tuple[float, int, str, str]] = []   # (score, preference, text, codec)
    for pref, (label, codec) in enumerate((("big5", "cp950"), ("gbk", "gbk"))):
        try:
            text = raw.decode(codec)
        except UnicodeDecodeError:
            continue
        cands.append((_score(text, vocab), -pref, text, label))
    best = max(cands) if cands else None
    clean = best is not None and min(map(_char_score, best[2])) > _JUNK
    if not clean and len(raw) <= _MIXED_MAX_BYTES:   # the DP is O(n^2) in the length
        # No clean whole-name reading: some names were partly re-typed in the other
        # encoding (P0.pos pose 209 is GBK "暗器重" followed by a Big5 "重").
        mixed = _decode_mixed(raw, vocab)
        if mixed is not None and (best is None or mixed[0] >= best[0] + _MIXED_MARGIN):
            return mixed[1].strip(), "mixed", True
    if best is None:
        return raw.decode("cp950", errors="replace").strip(), None, False
    close = len(cands) > 1 and abs(cands[0][0] - cands[1][0]) < _AMBIGUOUS
    return best[2].strip(), best[3], close or not clean


_JUNK = -3.0          # score of a character no real name contains (kana, Cyrillic, ...)
_SWITCH = 1.0         # cost of changing encoding inside one name
_MIXED_MARGIN = 3.0   # a mixed reading must beat the best whole-name reading by this
_VOCAB_BONUS = 2.0    # per character also seen in the file's unambiguous names
_AMBIGUOUS = 3.0      # readings closer than this (one common character) need context
_MIXED_MAX_BYTES = 256  # longer "names" (the game's are < 70 bytes) skip the mixed reading


def _decode_mixed(raw: bytes, vocab: Optional[frozenset]) -> Optional[Tuple[float, str]]:
    """Best reading choosing Big5 or GBK per character (dynamic programming over byte
    positions, penalising each switch).  None if no reading covers the bytes."""
    n = len(raw)
    NEG = float("-inf")
    # best[i][c]: (score, text) of raw[:i] whose last double-byte char was read with codec c
    best: List[List[Tuple[float, str]]] = [[(NEG, "")] * 2 for _ in range(n + 1)]
    best[0] = [(0.0, ""), (0.0, "")]
    for i in range(n):
        for c in (0, 1):
            s, t = best[i][c]
            if s == NEG:
                continue
            b = raw[i]
            if b < 0x80:
                if s > best[i + 1][c][0]:
                    best[i + 1][c] = (s, t + chr(b))
                continue
            if i + 1 >= n:
                continue
            for c2, codec in ((0, "cp950"), (1, "gbk")):
                try:
                    ch = raw[i:i + 2].decode(codec)
                except UnicodeDecodeError:
                    continue
                s2 = s + _score(ch, vocab) - (_SWITCH if c2 != c and not t.isascii() else 0.0)
                if s2 > best[i + 2][c2][0]:
                    best[i + 2][c2] = (s2, t + ch)
    end = max(best[n])
    return None if end[0] == NEG else end


def _resolve_names(poses: List["Pose"], ambiguous: List[int]) -> None:
    """Re-decide ambiguous names with the characters of the file's clear names."""
    amb = set(ambiguous)
    vocab = frozenset(ch for k, p in enumerate(poses) if k not in amb and p.name
                      for ch in p.name if ord(ch) >= 0x80)
    if not vocab:
        return
    for k in ambiguous:
        p = poses[k]
        raw = p.name_raw
        if raw is None:      # only named poses are listed as ambiguous
            continue
        text, codec, _ = _decode(raw, vocab)
        p.name, p.name_codec = text, codec
        p._name_read = (raw, text)


def _encode_name(name: str, codec: Optional[str]) -> bytes:
    """Bytes for a new name: ``codec`` first, then Big5, then GBK, taking the first
    whose bytes read back as ``name`` without needing context (short GBK names are
    often also valid Big5 and would read back as other characters)."""
    if name.isascii():
        return name.encode("ascii")
    order = [codec] if codec in _CODECS else []
    order += [c for c in ("big5", "gbk") if c not in order]
    encoded = []
    for c in order:
        try:
            encoded.append(name.encode(_CODECS[c]))
        except UnicodeEncodeError:
            continue
    if not encoded:
        raise ValueError(f"pose name {name!r} cannot be written in Big5 or GBK")
    reads = [_decode(b) for b in encoded]
    for b, (text, _, ambiguous) in zip(encoded, reads):
        if text == name.strip() and not ambiguous:
            return b
    for b, (text, _, _) in zip(encoded, reads):
        if text == name.strip():
            return b
    return encoded[0]


# ---------------------------------------------------------------------------------------
# grammar tables
# ---------------------------------------------------------------------------------------

class _Bad(Exception):
    """A value did not convert; carries the reason (the line is added by the parser)."""


_INT_RE = re.compile(rb"[+-]?[0-9]+\Z")
_FLOAT_RE = re.compile(rb"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
_COLOR_RE = re.compile(rb"([0-9]{1,3}),([0-9]{1,3}),([0-9]{1,3})\Z")


def _int(tok: bytes) -> int:
    if not _INT_RE.match(tok):
        raise _Bad(f"expected an integer, found {_show(tok)}")
    if len(tok.lstrip(b"+-").lstrip(b"0")) > 10:
        raise _Bad(f"integer {_show(tok)} is out of range [{-MAX_INT}, {MAX_INT}]")
    v = int(tok)
    if not -MAX_INT <= v <= MAX_INT:
        raise _Bad(f"integer {_show(tok)} is out of range [{-MAX_INT}, {MAX_INT}]")
    return v


def _float(tok: bytes) -> float:
    if not _FLOAT_RE.match(tok) or len(tok) > 64:
        raise _Bad(f"expected a number, found {_show(tok)}")
    v = float(tok)
    if not math.isfinite(v) or abs(v) > MAX_ABS_FLOAT:
        raise _Bad(f"number {_show(tok)} is not a finite value within ±{MAX_ABS_FLOAT:g}")
    return v


def _text(tok: bytes) -> str:
    return tok.decode("latin-1")


def _color(tok: bytes) -> Tuple[int, int, int]:
    m = _COLOR_RE.match(tok)
    if not m:
        raise _Bad(f"expected a colour r,g,b, found {_show(tok)}")
    c = (int(m.group(1)), int(m.group(2)), int(m.group(3)))
    if max(c) > 255:
        raise _Bad(f"colour component out of range 0..255 in {_show(tok)}")
    return c


def _show(tok: bytes) -> str:
    s = tok[:40].decode("latin-1")
    return repr(s + ("..." if len(tok) > 40 else ""))


# canonical key -> (attribute, converter, default spelling)
_Spec = Dict[str, Tuple[str, Callable, str]]
_POSE_SPEC: _Spec = {
    "source": ("source", _int, "source"), "start": ("start", _int, "Start"),
    "end": ("end", _int, "End"), "loopstart": ("loop_start", _int, "LoopStart"),
    "loopend": ("loop_end", _int, "LoopEnd"), "effecttype": ("effect_type", _int, "EffectType"),
    "effectid": ("effect_id", _text, "EffectID"), "link": ("link", _int, "link"),
}
_BLEND_SPEC: _Spec = {"start": ("start", _int, "Start"), "end": ("end", _int, "End"),
                      "speed": ("speed", _float, "Speed")}
_ACTION_SPEC: _Spec = {"start": ("start", _int, "start"), "end": ("end", _int, "end"),
                       "speed": ("speed", _float, "speed")}
_ATTACK_SPEC: _Spec = {
    "start": ("start", _int, "Start"), "end": ("end", _int, "End"),
    "attacktype": ("attack_type", _int, "AttackType"),
    "checkfriend": ("check_friend", _int, "CheckFriend"),
    "defensevalue": ("defense_value", _float, "DefenseValue"),
    "defensemove": ("defense_move", _float, "DefenseMove"),
    "targetvalue": ("target_value", _float, "TargetValue"),
    "targetmove": ("target_move", _float, "TargetMove"),
    "targetpose": ("target_pose", _int, "TargetPose"),
    "targetposefront": ("target_pose_front", _int, "TargetPoseFront"),
    "targetposeback": ("target_pose_back", _int, "TargetPoseBack"),
    "targetposeleft": ("target_pose_left", _int, "TargetPoseLeft"),
    "targetposeright": ("target_pose_right", _int, "TargetPoseRight"),
}
_DRAG_SPEC: _Spec = {"start": ("start", _int, "Start"), "end": ("end", _int, "End"),
                     "time": ("time", _float, "Time"), "color": ("color", _color, "Color")}
_NEXT_SPEC: _Spec = {"start": ("start", _int, "start"), "end": ("end", _int, "end"),
                     "time": ("time", _float, "Time")}
# block keyword -> (kind, spec, default spelling)
_BLOCKS = {"blend": ("blend", _BLEND_SPEC, "Blend"), "action": ("action", _ACTION_SPEC, "Action"),
           "attack": ("attack", _ATTACK_SPEC, "Attack"), "drag": ("drag", _DRAG_SPEC, "Drag"),
           "nextpose": ("nextpose", _NEXT_SPEC, "NextPose")}
# attributes that name another pose: the game's files write them with 3 digits ("034")
_POSE_REFS = {"link", "target_pose", "target_pose_front", "target_pose_back",
              "target_pose_left", "target_pose_right"}
# key column widths of the game's layout, per block kind
_WIDTH = {"pose": 11, "blend": 6, "action": 6, "attack": 12, "drag": 7, "nextpose": 6}
_ATTACK_WIDE = {"defensevalue", "defensemove", "targetvalue", "targetmove", "targetpose",
                "targetposefront", "targetposeback", "targetposeleft", "targetposeright"}

_CAREFUL = re.compile(rb'"[^"]*"?|[{}]|[^\s{}"]+')



# ---------------------------------------------------------------------------------------
# parser
# ---------------------------------------------------------------------------------------

def parse(data: bytes, path: PathArg = None) -> PosFile:
    """Parse the bytes of a .pos file.  Raises FormatError naming the line on bad input."""
    return _parse(data, path, record=False)


def _parse(data: bytes, path: PathArg, record: bool) -> PosFile:
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"parse() needs bytes, not {type(data).__name__}")
    data = bytes(data)
    if len(data) > MAX_FILE_BYTES:
        raise FormatError(f"file is {len(data)} bytes; a .pos file is at most {MAX_FILE_BYTES}", path)
    parser = _Parser(data, path, record)
    if max(map(len, parser.lines)) > MAX_LINE_BYTES:
        raise FormatError(f"line is longer than {MAX_LINE_BYTES} bytes", path,
                          line=next(i for i, ln in enumerate(parser.lines) if len(ln) > MAX_LINE_BYTES) + 1)
    return parser.run()


_K_INT, _K_FLOAT, _K_TEXT, _K_OTHER = range(4)
_CONV_KIND = {_int: _K_INT, _float: _K_FLOAT, _text: _K_TEXT, _color: _K_OTHER}
_SPECS = {"pose": _POSE_SPEC, "blend": _BLEND_SPEC, "action": _ACTION_SPEC,
          "attack": _ATTACK_SPEC, "drag": _DRAG_SPEC, "nextpose": _NEXT_SPEC}
# raw key token as spelled -> (attribute, converter kind, converter) or False, per block
# kind.  Shared by all parses (bounded), so the hot loop does one lookup per line.
_FastEntry = Union[Tuple[str, int, Callable[[bytes], Any]], Literal[False]]
_FAST_SPECS: Dict[str, Dict[bytes, _FastEntry]] = {k: {} for k in _SPECS}
_BLOCK_WORDS: Dict[bytes, Union[str, Literal[False]]] = {}   # raw token -> canonical block keyword or False


def _fast_entry(kind: str, tok: bytes) -> _FastEntry:
    ent = _SPECS[kind].get(tok.decode("latin-1").lower())
    val: _FastEntry = (ent[0], _CONV_KIND[ent[1]], ent[1]) if ent is not None else False
    cache = _FAST_SPECS[kind]
    if len(cache) < 512:
        cache[tok] = val
    return val


def _block_word(tok: bytes) -> Union[str, Literal[False]]:
    c = tok.decode("latin-1").lower()
    val: Union[str, Literal[False]] = c if c in _BLOCKS else False
    if len(_BLOCK_WORDS) < 512:
        _BLOCK_WORDS[tok] = val
    return val


_bone_cache: Dict[Tuple[bytes, bool], Optional[List[str]]] = {}


def _bone_line(line: bytes, key_line: bool) -> Optional[List[str]]:
    """Names of a bone-list line in the usual shape (``bone = "a", "b",`` or a
    continuation ``"c","d"``), or None when the general path must look at it.
    The same few lines recur hundreds of times, hence the (bounded) cache."""
    key = (line, key_line)
    try:
        return _bone_cache[key]
    except KeyError:
        pass
    res = _bone_line_uncached(line, key_line)
    if len(_bone_cache) < 4096 and len(line) < 512:
        _bone_cache[key] = res
    return res


def _bone_line_uncached(line: bytes, key_line: bool) -> Optional[List[str]]:
    parts = line.split(b'"')
    if len(parts) < 3 or not len(parts) & 1:
        return None
    head = parts[0].strip()
    if key_line:
        if head[-1:] != b"=" or head[:-1].rstrip().lower() not in (b"bone", b"bones"):
            return None
    elif head:
        return None
    tail = parts[-1].strip()
    if tail and tail != b",":
        return None
    names = parts[1::2]
    for sep in parts[2:-1:2]:
        if sep.strip() != b",":
            return None
    out = []
    for n in names:
        if not n.strip() or b"#" in n or b"{" in n or b"}" in n or b"\r" in n:
            return None
        out.append(n.decode("latin-1"))
    return out


# parser states (the two hot ones first, so "state <= _IN_BLOCK" tests both)
_IN_POSE, _IN_BLOCK, _TOP, _POSE_OPEN, _BLOCK_OPEN, _MAYBE_OPEN, _RAW = range(7)


class _Ctx:
    """The pose or block whose keys are being read."""

    __slots__ = ("kind", "vals", "extra", "fs", "keys", "order", "bones", "line", "word", "xn")

    def __init__(self, kind: str, line: int, word: bytes, record: bool) -> None:
        self.kind = kind
        self.vals: dict = {}
        self.extra: Dict[str, str] = {}
        self.fs = _FAST_SPECS[kind]
        self.keys: Optional[dict] = {"": word} if record else None  # "" = keyword as written
        self.order: Optional[list] = [] if record else None
        self.bones: List[str] = []
        self.line = line
        self.word = word
        self.xn: Dict[str, int] = {}    # next "#n" to try per repeated unknown key


class _Source:
    """The bytes a PosFile was read from, with line offsets computed on first use
    (only the writer needs them, so parsing does not pay for them)."""

    __slots__ = ("data", "nlines", "starts")

    def __init__(self, data: bytes, nlines: int) -> None:
        self.data = data
        self.nlines = nlines
        self.starts: Optional[array] = None

    def offset(self, i: int) -> int:
        """Byte offset where line ``i`` (0-based) starts; the end of the data past the last."""
        if i >= self.nlines:
            return len(self.data)
        if self.starts is None:
            st = array("q", [0])
            st.extend(accumulate(n + 1 for n in map(len, self.data.split(b"\n"))))
            self.starts = st
        return self.starts[i]


_NO_PENDING: Tuple[str, bytes, int] = ("", b"", 0)   # Parser.pending when nothing awaits '{'


class _Parser:
    """One parse.  ``run`` holds the hot loop; ``feed`` is the general token processor
    for every line the fast path does not take.  Values are collected in a dict per
    pose/block (``_Ctx``) and the dataclass is built when its block closes.  The hot
    loop keeps state and context in locals and syncs them around every slow call.

    With ``record`` the keyword spellings and item order are stored on the objects
    (``_keys``/``_order``) so the writer can regenerate an edited pose in its own style;
    recording turns the fast path off."""

    def __init__(self, data: bytes, path: PathArg, record: bool = False) -> None:
        self.data = data
        self.path = path
        self.record = record
        self.lines = data.split(b"\n")
        self.state = _TOP
        self.poses: List[Pose] = []
        self.ids: Dict[int, int] = {}           # id -> line of its Pose header
        self.spans: List[Tuple[int, int]] = []  # (header line index, closing line index)
        # the pose being read
        self.pose_id = -1
        self.pose_name: Tuple = (None, None, None, False)
        self.ambiguous: List[int] = []          # poses whose name needs the file's context
        self.pose_idx = 0
        self.pctx = _Ctx("pose", 0, b"Pose", record)
        self.segs: list = []
        self.attacks: list = []
        self.drags: list = []
        self.nexts: list = []
        self.ctx = self.pctx                    # the pose or block receiving keys
        self.pending: Tuple[str, bytes, int] = _NO_PENDING  # (canon, spelled, line) awaiting '{'
        self.ret = _IN_POSE                     # state to return to after _MAYBE_OPEN / _RAW
        self.raw_depth = 0
        self.raw_key = ""
        self.raw_line = 0
        self.raw_open = (0, 0)                  # (line, column) of an unknown block's '{'
        self.bone_cont = False                  # an Attack bone list may continue here

    # -- helpers -----------------------------------------------------------------------
    def err(self, reason: str, line: int) -> FormatError:
        return FormatError(reason, self.path, line=line)

    def where(self) -> str:
        p = f"pose {self.pose_id}" if self.pose_id >= 0 else "the file"
        return p if self.ctx.kind == "pose" else f"the {self.ctx.kind} block of {p}"

    def dup(self, key: bytes, no: int) -> FormatError:
        return self.err(f"{key.decode('latin-1')!r} given twice in {self.where()}", no)

    # -- main loop -----------------------------------------------------------------------
    def run(self) -> PosFile:
        IN_POSE, IN_BLOCK, TOP, POSE_OPEN, BLOCK_OPEN = _IN_POSE, _IN_BLOCK, _TOP, _POSE_OPEN, _BLOCK_OPEN
        if not (_FAST and not self.record):
            for idx, line in enumerate(self.lines):
                toks = line.split()
                if toks:
                    if self.state == TOP and toks[0].lower() == b"pose":
                        self.pose_header(line, idx, toks)
                    else:
                        self.careful(line, idx)
            return self.finish()
        block_words = _BLOCK_WORDS
        K_INT, K_FLOAT, K_TEXT = _K_INT, _K_FLOAT, _K_TEXT
        max_int, min_int, max_float = MAX_INT, -MAX_INT, MAX_ABS_FLOAT
        bad = _Bad
        Ctx = _Ctx
        build = self.build
        state = self.state
        ctx = self.ctx
        vals = ctx.vals
        fs = ctx.fs
        bone_cont = False
        lines = self.lines
        for idx, toks in enumerate(map(bytes.split, lines)):
            if not toks:
                continue
            if state <= IN_BLOCK:
                t0 = toks[0]
                n = len(toks)
                if n == 2:
                    ent = fs.get(t0)
                    if ent is None:
                        ent = _fast_entry(ctx.kind, t0)
                    if ent:
                        attr, ck, conv = ent
                        tok = toks[1]
                        v: Union[int, float, str, None] = None
                        if ck == K_INT:
                            try:
                                v = int(tok)   # also takes "+5", "-5"; "1_0" is refused below
                            except ValueError:
                                pass
                            else:
                                if v > max_int or v < min_int or 95 in tok:   # 95: "_"
                                    v = None
                        elif ck == K_FLOAT:
                            try:
                                v = float(tok)
                            except ValueError:
                                pass
                            else:
                                if not abs(v) <= max_float or 95 in tok:
                                    v = None
                        elif ck == K_TEXT:
                            if not (35 in tok or 123 in tok or 125 in tok or 34 in tok):   # # { } "
                                v = tok.decode("latin-1")
                        else:
                            try:
                                v = conv(tok)
                            except bad:
                                pass
                        if v is not None:
                            if attr in vals:
                                self.ctx = ctx
                                raise self.dup(t0, idx + 1)
                            vals[attr] = v
                            bone_cont = False
                            continue
                elif n == 1:
                    if t0 == b"}":
                        if state == IN_BLOCK:
                            build(ctx, idx + 1)
                            ctx = self.pctx
                            vals = ctx.vals
                            fs = ctx.fs
                            state = IN_POSE
                        else:
                            self.close_pose(idx + 1)
                            state = TOP
                        bone_cont = False
                        continue
                    if state == IN_POSE:
                        c = block_words.get(t0)
                        if c is None:
                            c = _block_word(t0)
                        if c:
                            self.pending = (c, t0, idx + 1)
                            state = BLOCK_OPEN
                            continue
                if state == IN_BLOCK and ctx.kind == "attack":
                    c0 = t0[0]
                    if (c0 == 34 and bone_cont) or ((c0 == 98 or c0 == 66) and not ctx.bones):  # '"' 'b' 'B'
                        names = _bone_line(lines[idx], c0 != 34)
                        if names is not None and len(ctx.bones) + len(names) <= MAX_BONES:
                            ctx.bones.extend(names)
                            bone_cont = True
                            continue
            elif state == BLOCK_OPEN:
                if len(toks) == 1 and toks[0] == b"{":
                    c, word, kline = self.pending
                    ctx = Ctx(c, kline, word, False)
                    vals = ctx.vals
                    fs = ctx.fs
                    state = IN_BLOCK
                    bone_cont = False
                    continue
            elif state == POSE_OPEN and len(toks) == 1 and (toks[0] == b"{" or toks[0] == b"{}"):
                ctx = self.pctx
                vals = ctx.vals
                fs = ctx.fs
                if toks[0] == b"{}":
                    self.close_pose(idx + 1)
                    state = TOP
                else:
                    state = IN_POSE
                continue
            # the general path
            self.state = state
            self.ctx = ctx
            self.bone_cont = bone_cont
            if state == TOP and toks[0].lower() == b"pose":
                self.pose_header(lines[idx], idx, toks)
            else:
                self.careful(lines[idx], idx)
            state = self.state
            ctx = self.ctx
            vals = ctx.vals
            fs = ctx.fs
            bone_cont = self.bone_cont
        self.state = state
        self.ctx = ctx
        del lines                     # finish() releases the line list; keep no reference
        return self.finish()

    def careful(self, line: bytes, idx: int) -> None:
        """Tokenize a line the fast path did not take (braces split off, quoted strings
        kept whole, ``#`` comments removed) and feed it to the general processor."""
        toks: List[bytes] = []
        cols: List[int] = []
        for m in _CAREFUL.finditer(line):
            t = m.group()
            if t[:1] != b'"' and b"#" in t:
                h = t.find(b"#")
                if h > 0:
                    toks.append(t[:h])
                    cols.append(m.start())
                break
            toks.append(t)
            cols.append(m.start())
        if toks:
            self.feed(toks, cols, idx + 1)

    def pose_header(self, line: bytes, idx: int, toks: List[bytes]) -> None:
        """``Pose N [#name]`` at the top level.  The name is cut off first because its
        Big5/GBK bytes may contain '{' or '}'."""
        no = idx + 1
        h = line.find(35)   # "#"
        name_raw = None
        if h >= 0:
            head = line[:h]
            name_raw = line[h + 1:]
            if name_raw.endswith(b"\r"):
                name_raw = name_raw[:-1]
            toks = head.split()
        else:
            head = line
        rest: List[bytes] = []
        rest_cols: List[int] = []
        if len(toks) != 2 or not toks[1].isdigit():
            ms = list(_CAREFUL.finditer(head))
            toks = [m.group() for m in ms]
            rest = toks[2:]
            rest_cols = [m.start() for m in ms[2:]]
        if len(toks) < 2 or toks[1] in (b"{", b"}"):
            raise self.err("'Pose' without an id", no)
        try:
            pid = _int(toks[1])
        except _Bad as e:
            raise self.err(f"pose id: {e}", no) from None
        if pid < 0:
            raise self.err(f"pose id {pid} is negative", no)
        if pid in self.ids:
            raise self.err(f"duplicate pose id {pid} (first defined at line {self.ids[pid]})", no)
        self.ids[pid] = no
        self.pose_id = pid
        if name_raw is None:
            self.pose_name = (None, None, None, False)
        else:
            self.pose_name = (name_raw,) + _decode(name_raw)
        self.pctx = self.ctx = _Ctx("pose", no, toks[0], self.record)
        self.segs = []
        self.attacks = []
        self.drags = []
        self.nexts = []
        self.pose_idx = idx
        self.state = _POSE_OPEN
        if rest:                              # "Pose 5 {" : the brace on the header line
            self.feed(rest, rest_cols, no)

    # -- general token processor ---------------------------------------------------------
    def feed(self, toks: List[bytes], cols: List[int], no: int) -> None:
        i = 0
        n = len(toks)
        record = self.record
        while i < n:
            t = toks[i]
            st = self.state
            if st == _RAW:
                if t == b"{":
                    self.raw_depth += 1
                    if self.raw_depth + (2 if self.ret == _IN_BLOCK else 1) > MAX_DEPTH:
                        raise self.err(f"braces nested deeper than {MAX_DEPTH}", no)
                elif t == b"}":
                    self.raw_depth -= 1
                    if self.raw_depth == 0:
                        self.end_raw(no, cols[i])
                i += 1
                continue
            if st == _TOP:
                if t.lower() == b"pose":
                    raise self.err("'Pose' must start its own line", no)
                if t == b"}":
                    raise self.err("'}' without a matching '{'", no)
                if t == b"{":
                    raise self.err("'{' outside a pose (expected 'Pose N')", no)
                raise self.err(f"expected 'Pose N', found {_show(t)}", no)
            if st == _POSE_OPEN:
                if t != b"{":
                    raise self.err(f"expected '{{' to open pose {self.pose_id}, found {_show(t)}", no)
                self.state = _IN_POSE
                self.ctx = self.pctx
                i += 1
                continue
            if st == _BLOCK_OPEN:
                canon, spelled, kline = self.pending
                if t != b"{":
                    raise self.err(f"expected '{{' after {spelled.decode('latin-1')!r} (line {kline}), "
                                   f"found {_show(t)}", no)
                self.ctx = _Ctx(canon, kline, spelled, record)
                if self.pctx.order is not None:    # recording
                    self.pctx.order.append("seg" if canon in ("blend", "action") else canon)
                self.bone_cont = False
                self.state = _IN_BLOCK
                i += 1
                continue
            if st == _MAYBE_OPEN:
                canon, spelled, kline = self.pending
                self.pending = _NO_PENDING
                self.state = self.ret
                if t == b"{":
                    if 1 + (2 if self.ret == _IN_BLOCK else 1) > MAX_DEPTH:
                        raise self.err(f"braces nested deeper than {MAX_DEPTH}", no)
                    self.raw_key = spelled.decode("latin-1")
                    self.raw_line = kline
                    self.raw_open = (no, cols[i])
                    self.raw_depth = 1
                    self.state = _RAW
                    i += 1
                    continue
                self.add_extra(spelled.decode("latin-1"), "")  # a key without value
                continue                                       # t again, in the restored state
            # _IN_POSE or _IN_BLOCK
            ctx = self.ctx
            if t == b"}":
                self.bone_cont = False
                if st == _IN_BLOCK:
                    self.build(ctx, no)
                    self.ctx = self.pctx
                    self.state = _IN_POSE
                else:
                    self.close_pose(no)
                    if i + 1 < n:
                        raise self.err(f"text after the '}}' that closes pose {self.poses[-1].id}", no)
                i += 1
                continue
            if t == b"{":
                raise self.err(f"unexpected '{{' in {self.where()} (a block needs a keyword before it)", no)
            j = i + 1
            while j < n and toks[j] != b"{" and toks[j] != b"}":
                j += 1
            if t[:1] == b'"' or t[:1] == b",":
                if not self.bone_cont:
                    raise self.err(f"unexpected {_show(t)} in {self.where()}", no)
                self.bone_items(toks[i:j], no)
                i = j
                continue
            self.bone_cont = False
            if t[:1] == b"=":
                raise self.err(f"unexpected {_show(t)} in {self.where()}", no)
            c = t.decode("latin-1").lower()
            if c == "pose":
                raise self.err(f"'Pose' inside {self.where()} (opened at line {self.pctx.line}): "
                               "a '}' is missing", no)
            vals = toks[i + 1:j]
            if st == _IN_BLOCK and ctx.kind == "attack" and c in ("bone", "bones"):
                if ctx.bones:
                    raise self.err(f"bone list given twice in {self.where()}", no)
                if ctx.keys is not None and ctx.order is not None:    # recording
                    ctx.keys[c] = t
                    ctx.order.append(c)
                if vals and vals[0] == b"=":
                    vals = vals[1:]
                elif vals and vals[0][:1] == b"=":
                    vals = [vals[0][1:]] + vals[1:]
                self.bone_cont = True
                self.bone_items(vals, no)
                i = j
                continue
            ent = _SPECS[ctx.kind].get(c)
            if ent is not None:
                attr, conv, _ = ent
                if len(vals) != 1:
                    what = "needs a value" if not vals else f"takes one value, found {len(vals)}"
                    raise self.err(f"{t.decode('latin-1')!r} {what}", no)
                try:
                    v = conv(vals[0])
                except _Bad as e:
                    raise self.err(f"{t.decode('latin-1')}: {e}", no) from None
                if attr in ctx.vals:
                    raise self.dup(t, no)
                ctx.vals[attr] = v
                if ctx.keys is not None and ctx.order is not None:    # recording
                    ctx.keys[c] = t
                    ctx.order.append(c)
                i = j
                continue
            if st == _IN_POSE and c in _BLOCKS:
                if vals:
                    raise self.err(f"{t.decode('latin-1')!r} takes no value, found {_show(vals[0])}", no)
                self.pending = (c, t, no)
                self.state = _BLOCK_OPEN
                i = j
                continue
            # unknown key: keep it in .extra
            if vals:
                a = cols[i] + len(t)
                b = cols[j - 1] + len(toks[j - 1])
                self.add_extra(t.decode("latin-1"), self.lines[no - 1][a:b].strip().decode("latin-1"))
                i = j
                continue
            self.pending = (c, t, no)
            self.ret = st
            self.state = _MAYBE_OPEN
            i = j

    def add_extra(self, key: str, value: str) -> None:
        ctx = self.ctx
        extra = ctx.extra
        k = key
        if k in extra:             # repeated unknown keys: "Key", "Key#2", ...
            n = ctx.xn.get(key, 2)  # resume where the last repeat stopped: linear, not O(n^2)
            k = f"{key}#{n}"
            while k in extra:
                n += 1
                k = f"{key}#{n}"
            ctx.xn[key] = n + 1
        extra[k] = value
        if ctx.order is not None:    # recording
            ctx.order.append(("x", k))

    def end_raw(self, no: int, col: int) -> None:
        """Close an unknown block: its text from '{' to '}' becomes an extra value."""
        lno, lcol = self.raw_open
        if lno == no:
            text = self.lines[no - 1][lcol:col + 1]
        else:
            parts = [self.lines[lno - 1][lcol:]]
            parts += self.lines[lno:no - 1]
            parts.append(self.lines[no - 1][:col + 1])
            text = b"\n".join(p[:-1] if p.endswith(b"\r") else p for p in parts)
        self.state = self.ret
        self.add_extra(self.raw_key, text.decode("latin-1"))

    def bone_items(self, toks: List[bytes], no: int) -> None:
        """Quoted names of an Attack bone list: ``"a", "b",`` (the list may continue on
        later lines and may end with a comma before the next key)."""
        bones = self.ctx.bones
        want_name = True
        for k, t in enumerate(toks):
            if t[:1] == b'"':
                if not want_name:
                    raise self.err(f"expected ',' between bone names, found {_show(t)}", no)
                if len(t) < 2 or not t.endswith(b'"'):
                    raise self.err(f"unterminated bone name {_show(t)}", no)
                name = t[1:-1].decode("latin-1")
                if not name.strip():
                    raise self.err("empty bone name", no)
                bones.append(name)
                if len(bones) > MAX_BONES:
                    raise self.err(f"more than {MAX_BONES} bones in one attack", no)
                want_name = False
            elif t == b",":
                if want_name and k > 0:   # a leading comma continues the previous line
                    raise self.err("two commas in a row in the bone list", no)
                want_name = True
            elif not t.strip(b","):
                raise self.err("two commas in a row in the bone list", no)
            else:
                raise self.err(f"expected a quoted bone name, found {_show(t)}", no)
        self.bone_cont = True

    # -- structure -----------------------------------------------------------------------
    def build(self, ctx: _Ctx, no: int) -> None:
        """A block closed: build its object and add it to the pose."""
        kind = ctx.kind
        v = ctx.vals
        obj: Union[Segment, Attack, Drag, NextPose]
        if kind == "blend" or kind == "action":
            s = v.get("start")
            e = v.get("end")
            if s is None or e is None:
                raise self.err(f"{ctx.word.decode('latin-1')} block (line {ctx.line}) "
                               f"of pose {self.pose_id} needs both start and end", no)
            obj = Segment(kind, s, e, v.get("speed"), ctx.extra)
            self.segs.append(obj)
        elif kind == "attack":
            braw = ctx.bones
            obj = Attack(braw, [b.replace(" ", "_") for b in braw], extra=ctx.extra, **v)
            self.attacks.append(obj)
        elif kind == "drag":
            obj = Drag(v.get("start"), v.get("end"), v.get("time"), v.get("color"), ctx.extra)
            self.drags.append(obj)
        else:
            obj = NextPose(v.get("start"), v.get("end"), v.get("time"), ctx.extra)
            self.nexts.append(obj)
        if ctx.keys is not None:
            obj._keys = ctx.keys
            obj._order = ctx.order

    def close_pose(self, no: int) -> None:
        ctx = self.pctx
        v = ctx.vals
        g = v.get
        name_raw, name, codec, ambiguous = self.pose_name
        p = Pose(self.pose_id, name, name_raw, codec, g("source"), g("start"), g("end"),
                 g("loop_start"), g("loop_end"), g("effect_type"), g("effect_id"), g("link"),
                 self.segs, self.attacks, self.drags, self.nexts, ctx.extra)
        if ctx.keys is not None:
            keys = ctx.keys
            if keys.get("") == b"Pose":
                del keys[""]
            else:
                keys["pose"] = keys.pop("")
            p._keys = keys
            p._order = ctx.order
        if name_raw is not None:
            p._name_read = (name_raw, name)
            if ambiguous:
                self.ambiguous.append(len(self.poses))
        self.poses.append(p)
        self.spans.append((self.pose_idx, no - 1))
        self.pose_id = -1
        self.state = _TOP

    def finish(self) -> PosFile:
        st = self.state
        if st != _TOP:           # an EOF error names the last line that holds anything
            last = len(self.lines)
            while last > 1 and not self.lines[last - 1].strip():
                last -= 1
        if st == _MAYBE_OPEN:
            self.state = self.ret
            self.add_extra(self.pending[1].decode("latin-1"), "")
            st = self.state
        if st == _POSE_OPEN:
            raise self.err(f"unexpected end of file: pose {self.pose_id} (line {self.pctx.line}) "
                           "has no '{' block", last)
        if st == _BLOCK_OPEN:
            raise self.err(f"unexpected end of file: expected '{{' after line {self.pending[2]}", last)
        if st == _RAW:
            raise self.err(f"unexpected end of file: block {self.raw_key!r} (line "
                           f"{self.raw_line}) is not closed", last)
        if st == _IN_BLOCK:
            raise self.err(f"unexpected end of file: {self.ctx.kind} block (line {self.ctx.line}) "
                           f"of pose {self.pose_id} is not closed", last)
        if st == _IN_POSE:
            raise self.err(f"unexpected end of file: pose {self.pose_id} (line {self.pctx.line}) "
                           "is not closed", last)
        if self.ambiguous:
            _resolve_names(self.poses, self.ambiguous)
        data = self.data
        lines = self.lines
        src = _Source(data, len(lines))
        poses = self.poses
        spans = self.spans
        for k, (a, b) in enumerate(spans):
            poses[k]._src = (src, a, b + 1, spans[k + 1][0] if k + 1 < len(spans) else len(lines))
        first = spans[0][0] if spans else len(lines)
        head = data[:sum(map(len, islice(lines, first))) + first] if spans else data
        self.lines = []               # released before the header list: keeps the peak low
        del lines
        pf = PosFile(poses, _newline(data), _header_lines(head))
        pf._header_raw = head
        return pf


def _header_lines(head: bytes) -> List[bytes]:
    if not head:
        return []
    lines = head.split(b"\n")
    if lines[-1] == b"":
        lines.pop()
    if b"\r" in head:
        lines = [ln[:-1] if ln.endswith(b"\r") else ln for ln in lines]
    return lines


def _newline(data: bytes) -> str:
    i = data.find(b"\n")
    return "\r\n" if i > 0 and data[i - 1:i] == b"\r" else "\n"


# ---------------------------------------------------------------------------------------
# writer
# ---------------------------------------------------------------------------------------

def serialize(obj: PosFile) -> bytes:
    """Write a PosFile.  A pose that still equals the bytes it was read from is written
    as those bytes; any other pose in the game's layout, keeping the keyword spellings
    and item order it was read with (new items go after the old ones)."""
    if not isinstance(obj, PosFile):
        raise TypeError(f"serialize() needs a PosFile, not {type(obj).__name__}")
    if obj.newline not in ("\n", "\r\n"):
        raise ValueError(f"newline must be '\\n' or '\\r\\n', not {obj.newline!r}")
    nl = obj.newline.encode("ascii")
    out: List[bytes] = []
    head = obj._header_raw
    if head is not None and _header_lines(head) == [bytes(h) for h in obj.header]:
        if head:
            out.append(head)
    else:
        for h in obj.header:
            h = bytes(h)
            if (h.strip() and not h.lstrip().startswith(b"#")) or b"\n" in h:
                raise ValueError(f"header line {h!r} is not a comment line; it would not read back")
            out.append(h + nl)
    seen = set()
    for p in obj.poses:
        if not isinstance(p, Pose):
            raise TypeError(f"PosFile.poses holds {type(p).__name__}, not Pose")
        if isinstance(p.id, bool) or not isinstance(p.id, int) or not 0 <= p.id <= MAX_INT:
            raise ValueError(f"pose id {p.id!r} must be an integer in 0..{MAX_INT}")
        if p.id in seen:
            raise ValueError(f"duplicate pose id {p.id}")
        seen.add(p.id)
        if out and out[-1] and not out[-1].endswith(b"\n"):
            out.append(nl)
        layout = _layout(p)
        raw = p._raw if layout is not None and layout == p else None   # not None: _layout read it
        out.append(raw if raw is not None else _emit_pose(p, nl, layout))
        if p._trail:                  # blank or comment lines that followed the pose
            out.append(p._trail)
    return b"".join(out)


def _layout(p: Pose) -> Optional[Pose]:
    """The pose re-read from its original bytes with spellings and order recorded:
    equal to ``p`` means "unchanged, write the bytes"; else it styles the new text."""
    if p._raw is None:
        return None
    try:
        q = _parse(p._raw, None, record=True).poses
    except FormatError:
        return None
    if len(q) != 1:
        return None
    lay = q[0]
    read = p._name_read
    if read is not None and lay.name_raw == read[0]:
        # the name was decided with the whole file as context; the lone pose lacks it
        lay.name, lay.name_codec, lay._name_read = read[1], p.name_codec, read
    return lay


def _fmt_int(v, attr: str) -> str:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{attr} must be an integer, not {v!r}")
    if not -MAX_INT <= v <= MAX_INT:
        raise ValueError(f"{attr} = {v} is out of range [{-MAX_INT}, {MAX_INT}]")
    if attr in _POSE_REFS and v >= 0:
        return f"{v:03d}"        # the game's files write pose numbers with three digits
    return str(v)


def _fmt_float(v, attr: str) -> str:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{attr} must be a number, not {v!r}")
    x = float(v)
    if not math.isfinite(x) or abs(x) > MAX_ABS_FLOAT:
        raise ValueError(f"{attr} = {v!r} is not a finite value within ±{MAX_ABS_FLOAT:g}")
    if x.is_integer():
        return str(int(x))
    return repr(x)               # shortest text that reads back to the same float


def _fmt_text(v, attr: str) -> str:
    s = str(v)
    if not s or any(ord(ch) > 255 or ch.isspace() or ch in '#{}"' for ch in s):
        raise ValueError(f"{attr} = {v!r}: must be one Latin-1 word without # {{ }} or quotes")
    return s


def _fmt_color(v, attr: str) -> str:
    try:
        r, g, b = v
    except (TypeError, ValueError):
        raise ValueError(f"{attr} must be three integers, not {v!r}") from None
    for c in (r, g, b):
        if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c <= 255:
            raise ValueError(f"{attr} components must be integers in 0..255, not {v!r}")
    return f"{r},{g},{b}"


_FMT = {_int: _fmt_int, _float: _fmt_float, _text: _fmt_text, _color: _fmt_color}


def _word(keys: Optional[dict], canon: str, default: str) -> str:
    s = keys.get(canon) if keys else None
    return s.decode("latin-1") if isinstance(s, bytes) else default


def _emit_extra(lines: List[str], indent: str, key: str, value: str, width: int) -> None:
    base = key.split("#", 1)[0]
    if not base or not base.isascii() or any(ch.isspace() or ch in '{}"=,' for ch in base) \
            or base.lower() == "pose":
        raise ValueError(f"extra key {key!r} cannot be written as a key")
    if not isinstance(value, str) or any(ord(ch) > 255 for ch in value):
        raise ValueError(f"extra value for {key!r} must be Latin-1 text, not {value!r}")
    if value.startswith("{"):                      # an unknown block, kept as text
        lines.append(indent + base)
        vl = value.split("\n")
        lines.append(indent + vl[0])
        lines.extend(vl[1:])
    elif value:
        if "\n" in value or "\r" in value or "#" in value or "{" in value or "}" in value:
            raise ValueError(f"extra value for {key!r} must be one line without # {{ }}")
        lines.append(f"{indent}{base.ljust(width - 1)} {value}")
    else:
        lines.append(indent + base)


def _emit_bones(a: Attack, indent: str, lines: List[str], word: str) -> None:
    names = a.written_bones()
    if not names:
        return
    for n in names:
        if not isinstance(n, str) or any(ch in '"\n\r' or ord(ch) > 255 for ch in n) or not n.strip():
            raise ValueError(f"bone name {n!r} cannot be written")
    q = [f'"{n}"' for n in names]
    cont = indent + " " * (len(word) + 3)          # continuation lines align after "bone = "
    rows = [q[i:i + 3] for i in range(0, len(q), 3)]
    for r, row in enumerate(rows):
        text = ",".join(row) + ("," if r + 1 < len(rows) else "")
        lines.append((f"{indent}{word} = " if r == 0 else cont) + text)


def _emit_fields(obj, lay, spec: _Spec, kind: str, indent: str, lines: List[str],
                 blocks: Optional[Dict[str, Callable[[], bool]]] = None) -> None:
    """Emit the keys of ``obj``: first in the order ``lay`` (the same object as read
    from the file, or None) had them, then whatever is new in the game's canonical
    order (scalars, blocks, unknown keys)."""
    keys = lay._keys if lay is not None else None
    order = list(lay._order or []) if lay is not None else []
    width = _WIDTH[kind]
    extra = obj.extra
    done = set()
    done_extra = set()

    def scalar(canon: str) -> None:
        attr, conv, default = spec[canon]
        done.add(canon)
        v = getattr(obj, attr)
        if v is None:
            return
        w = 17 if kind == "attack" and canon in _ATTACK_WIDE else width
        lines.append(f"{indent}{_word(keys, canon, default).ljust(w - 1)} {_FMT[conv](v, attr)}")

    if kind == "attack" and "bone" not in order and "bones" not in order:
        _emit_bones(obj, indent, lines, "bone")    # the game's files list bones first
    for item in order:
        if isinstance(item, tuple):
            k = item[1]
            if k in extra and k not in done_extra:
                done_extra.add(k)
                _emit_extra(lines, indent, k, extra[k], width)
        elif item in spec:
            if item not in done:
                scalar(item)
        elif item in ("bone", "bones"):
            _emit_bones(obj, indent, lines, _word(keys, item, "bone"))
        elif blocks is not None and item in blocks:
            blocks[item]()
    for canon in spec:
        if canon not in done:
            scalar(canon)
    if blocks is not None:
        for tag in ("seg", "attack", "drag", "nextpose"):
            while blocks[tag]():
                pass
    for k, v in extra.items():
        if k not in done_extra:
            _emit_extra(lines, indent, k, v, width)


def _emit_block(obj, lay, kind: str, lines: List[str]) -> None:
    _, spec, default = _BLOCKS[kind]
    if lay is not None and lay._keys and not _BLOCKS[_word(lay._keys, "", default).lower()][0] == kind:
        lay = None                                 # a Blend turned into an Action: default style
    lines.append("  " + _word(lay._keys if lay is not None else None, "", default))
    lines.append("  {")
    _emit_fields(obj, lay, spec, kind, "    ", lines)
    lines.append("  }")


def _emit_pose(p: Pose, nl: bytes, lay: Optional[Pose] = None) -> bytes:
    """One pose in the game's layout (styled after ``lay``, its original, if given)."""
    kw = _word(lay._keys if lay is not None else None, "pose", "Pose")
    nm = p.written_name()
    if nm is None:
        head = f"{kw} {p.id}".encode("ascii")
    else:
        if b"\n" in nm or b"\r" in nm:
            raise ValueError(f"pose {p.id}: the name contains a line break")
        head = f"{kw} {p.id:<3}     #".encode("ascii") + nm
    has_content = (any(getattr(p, a) is not None for a in _POSE_ATTRS) or p.segments
                   or p.attacks or p.drags or p.next_poses or p.extra)
    if not has_content:
        return head + nl + b"{}" + nl
    lines: List[str] = ["{"]
    mine: Dict[str, Sequence[object]] = {"seg": p.segments, "attack": p.attacks, "drag": p.drags,
                                         "nextpose": p.next_poses}
    theirs: Optional[Dict[str, Sequence[object]]] = {"seg": lay.segments, "attack": lay.attacks, "drag": lay.drags,
              "nextpose": lay.next_poses} if lay is not None else None
    pos = dict.fromkeys(mine, 0)
    want = {"attack": Attack, "drag": Drag, "nextpose": NextPose}

    def emitter(tag: str) -> Callable[[], bool]:
        def go() -> bool:
            k = pos[tag]
            if k >= len(mine[tag]):
                return False
            pos[tag] = k + 1
            o = mine[tag][k]
            ol = theirs[tag][k] if theirs is not None and k < len(theirs[tag]) else None
            if tag == "seg":
                if not isinstance(o, Segment) or o.kind not in ("blend", "action"):
                    raise ValueError(f"pose {p.id}: segments must be Segment('blend'|'action', ...)")
                if o.start is None or o.end is None:
                    raise ValueError(f"pose {p.id}: a {o.kind} segment needs start and end")
                _emit_block(o, ol, o.kind, lines)
            else:
                if not isinstance(o, want[tag]):
                    raise ValueError(f"pose {p.id}: {type(o).__name__} in the {tag} list")
                _emit_block(o, ol, tag, lines)
            return True
        return go

    _emit_fields(p, lay, _POSE_SPEC, "pose", "  ", lines, {t: emitter(t) for t in mine})
    lines.append("}")
    try:
        body = nl.decode("ascii").join(lines).encode("latin-1")
    except UnicodeEncodeError as e:
        raise ValueError(f"pose {p.id}: text outside Latin-1 cannot be written ({e})") from None
    return head + nl + body + nl
