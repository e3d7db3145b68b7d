"""The data classes of a ``.pos`` file: poses and their segments, attacks, trails and combo
windows, with equality that ignores layout (see :mod:`.writer` for how layout is kept)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Iterator, List, Optional, Tuple

from .names import decode_name, _encode_name

__all__ = ["Segment", "Attack", "Drag", "NextPose", "Pose", "PosFile", "FILE_TYPE", "effective_speed"]


def effective_speed(speed: Optional[float]) -> float:
    """Segment speed as the game uses it: missing or 0 (or negative) means 1.  The one
    statement of the rule; a frame in the segment lasts ``1 / (fps * effective_speed)``."""
    if speed is None or not speed > 0:
        return 1.0
    return float(speed)


def _bones_from_raw(raw: List[str]) -> List[str]:
    """.pos lists write Biped names with spaces ("bau R Hand"); the .bnc uses underscores."""
    return [b.replace(" ", "_") for b in raw]


@dataclass(eq=False, slots=True)
class Segment:
    """A time segment (``Blend`` or ``Action`` block) inside a pose.

    A frame inside the segment lasts ``1/(fps*speed)``; ``speed`` None (absent), 0 or
    negative counts as 1 (:func:`effective_speed`).  ``kind`` is ``"blend"`` or ``"action"``.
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
        """The speed the game plays the segment at (absent, 0 or negative means 1)."""
        return effective_speed(self.speed)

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
