"""The export's pose entry (``extras.meteor_anim`` of a glTF, the ``pose_table`` of a BVH
sidecar), checked field by field, and carried into the imported pose.

An export of this project records, for every pose, its frames and timing table: Start/End,
loop, Blend/Action segments with their speeds, Attack windows with their bones, NextPose
(combo) and Drag windows, the link and the effect (schema in docs/export.md).  When the
imported file is such an export, :func:`read_entry` checks the pose's entry and
:func:`carry` puts it on the new pose's frame numbers: the imported frames are the pose's
frames again (one per key, sampled at the keys' times), so every frame number moves by
the same offset, ``new Start - old Start``.

Versions of the schema (``version`` in the table):

* 2 (now): times on the game's clock.  The step into frame i lasts ``(1/fps)/speed(i)``
  (the first segment holding i), the animation ends at the key time of End; a block's
  ``start_time``/``end_time`` are the key times of its first and last frame.
* 1 (before issue 9): the step out of frame i lasted ``(1/fps)/speed(i)`` (the last
  segment holding i), End was held one frame (the animation lasted one frame more, with a
  closing key), and a block's ``end_time`` (and the loop's) was the end of its last frame.

Anything in the entry that is not what an export writes (a window whose times are not its
frames', a number that is NaN, a negative frame, a link to a pose the file's table does not
have; an attack's target poses are the hit character's, so they are not looked up) is a :class:`~meteor_anim.errors.FormatError` naming the file and the field.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Set, Tuple

import numpy as np

from ..errors import FormatError, MeteorError
from ..formats.pos import Attack, Drag, NextPose, Pose, Segment

__all__ = ["CarriedPose", "TABLE_VERSIONS", "table_version", "read_entry", "clock", "carry", "shift_frame",
           "MAX_FRAME"]

#: versions of the export's pose table this importer reads
TABLE_VERSIONS = (1, 2)
#: largest frame number a .pos/.amb holds (int32)
MAX_FRAME = (1 << 31) - 1
#: times in the entry are rounded to 6 decimals (and glTF key times are float32)
_TIME_TOL = 1e-4
_BONE = re.compile(r'^[^\x00-\x1f"{},#\x7f]+$')
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_VALUE = re.compile(r"^[^\x00-\x1f{}\x7f]*$")
_POSE_REFS = ("target_pose", "target_pose_front", "target_pose_back", "target_pose_left", "target_pose_right")
_ATTACK_INTS = ("attack_type", "check_friend")
_ATTACK_FLOATS = ("defense_value", "defense_move", "target_value", "target_move")
#: the fields :func:`carry` takes from the entry, in the order the summary lists them
CARRIED_FIELDS = ("loop", "segments", "attacks", "next_poses", "drags", "link", "effect_type", "effect_id", "extra")


@dataclass(eq=False)
class CarriedPose:
    """A checked pose entry: the pose on the file's frame numbers and the times of its keys."""

    version: int
    fps: float
    path: str
    where: str                 # the entry's place in its file ("extras.meteor_anim.poses[3]")
    pose: Pose                 # the original pose (its id, name, frames and table)
    key_times: np.ndarray      # (End-Start+1,) seconds of each frame on the version's clock
    duration: float            # how long the animation lasts in the file
    loop: Optional[Tuple[int, int]] = None
    fields: List[str] = field(default_factory=list)   # CARRIED_FIELDS the entry gives a value

    @property
    def num_frames(self) -> int:
        return int(len(self.key_times))


# ---------------------------------------------------------------------------------------
# the two clocks
# ---------------------------------------------------------------------------------------
def clock(version: int, start: int, end: int, fps: float, segments: Sequence[Any]
          ) -> Tuple[np.ndarray, np.ndarray, float]:
    """(key times (K,), seconds each key lasts (K,), the animation's duration) of frames
    ``start..end`` on the clock of table ``version`` (see the module's docstring)."""
    from ..model.timing import key_times
    if version >= 2:
        k = key_times(start, end, fps, segments)
        d = np.append(np.diff(k), 0.0)
        return k, d, float(k[-1])
    n = end - start + 1
    speed = np.ones(n, np.float64)
    frames = np.arange(start, end + 1)
    for s in segments:                       # the last segment holding a frame wins (version 1)
        if s.start is None or s.end is None:
            continue
        v = s.speed
        speed[(frames >= s.start) & (frames <= s.end)] = float(v) if v is not None and v > 0 else 1.0
    d = 1.0 / (float(fps) * speed)
    k = np.concatenate([[0.0], np.cumsum(d[:-1])])
    return k, d, float(k[-1] + d[-1])


def _block_times(version: int, k: np.ndarray, d: np.ndarray, start: int, end: int, lo: Optional[int],
                 hi: Optional[int]) -> Optional[Tuple[float, float]]:
    """(start_time, end_time) the export writes for a block of frames ``lo..hi``, or None
    (a block without frames, or wholly outside the pose)."""
    if lo is None:
        return None
    hi = lo if hi is None else hi
    if hi < start or lo > end or hi < lo:
        return None
    a, b = max(lo, start) - start, min(hi, end) - start
    return float(k[a]), float(k[b] + (d[b] if version < 2 else 0.0))


# ---------------------------------------------------------------------------------------
# checking the entry
# ---------------------------------------------------------------------------------------
class _Reader:
    """Typed reads of the entry's fields; every failure names the file and the field."""

    def __init__(self, path: str, where: str) -> None:
        self.path, self.where = path, where

    def bad(self, name: str, why: str) -> FormatError:
        return FormatError(f"{self.where}.{name}: {why}", self.path)

    def frame(self, obj: Dict[str, Any], key: str, name: str, required: bool = False) -> Optional[int]:
        v = obj.get(key)
        if v is None:
            if required:
                raise self.bad(name, "missing (a frame number is needed)")
            return None
        if isinstance(v, bool) or not isinstance(v, int):
            if isinstance(v, float) and math.isfinite(v) and v == int(v):
                v = int(v)
            else:
                raise self.bad(name, f"expected a frame number, found {_show(v)}")
        if v < 0:
            raise self.bad(name, f"frame {v} is negative")
        if v > MAX_FRAME:
            raise self.bad(name, f"frame {v} is past {MAX_FRAME}")
        return int(v)

    def integer(self, obj: Dict[str, Any], key: str, name: str) -> Optional[int]:
        v = obj.get(key)
        if v is None:
            return None
        if isinstance(v, float) and math.isfinite(v) and v == int(v):
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int) or not -MAX_FRAME <= v <= MAX_FRAME:
            raise self.bad(name, f"expected a whole number, found {_show(v)}")
        return int(v)

    def number(self, obj: Dict[str, Any], key: str, name: str) -> Optional[float]:
        v = obj.get(key)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.bad(name, f"expected a number, found {_show(v)}")
        if not math.isfinite(v) or abs(v) > 1e9:
            raise self.bad(name, f"{_show(v)} is not a finite number")
        return float(v)

    def text(self, obj: Dict[str, Any], key: str, name: str, pattern: "re.Pattern[str]" = _VALUE) -> Optional[str]:
        v = obj.get(key)
        if v is None:
            return None
        if not isinstance(v, str) or not pattern.match(v) or len(v) > 200:
            raise self.bad(name, f"expected a name a .pos can hold, found {_show(v)}")
        return v

    def items(self, obj: Dict[str, Any], key: str) -> List[Dict[str, Any]]:
        v = obj.get(key)
        if v is None:
            return []
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            raise self.bad(key, "expected a list of objects")
        if len(v) > 10_000:
            raise self.bad(key, f"{len(v)} blocks; at most 10000 are read")
        return v

    def extra(self, obj: Dict[str, Any], name: str) -> Dict[str, str]:
        v = obj.get("extra")
        if v is None:
            return {}
        if not isinstance(v, dict) or not all(isinstance(k, str) and _KEY.match(k) and isinstance(x, str)
                                              and _VALUE.match(x) and x.strip() for k, x in v.items()):
            raise self.bad(name, "expected an object of .pos keys and their texts")
        return dict(v)


def _show(v: Any) -> str:
    """A value quoted for a one-line message (texts escaped and cut, others by repr)."""
    from ..errors import excerpt
    if isinstance(v, str):
        return excerpt(v, 40)
    text = repr(v)          # numbers, lists, None: repr escapes any text inside
    return text if len(text) <= 40 else text[:37] + "..."


def table_version(table: Optional[Dict[str, Any]], path: str, where: str) -> int:
    """The ``version`` of an export's pose table (2 when the table does not say: an entry
    found without its table, as on an animation whose file lost the root extras)."""
    if not isinstance(table, dict) or "version" not in table:
        return TABLE_VERSIONS[-1]
    v = table.get("version")
    if isinstance(v, bool) or not isinstance(v, int) or v not in TABLE_VERSIONS:
        raise FormatError(f"{where}.version: {_show(v)} is not a pose-table version this importer reads "
                          f"({', '.join(map(str, TABLE_VERSIONS))})", path)
    return v


def read_entry(entry: Dict[str, Any], *, version: int, fps: float, path: str, where: str,
               pose_ids: Optional[Set[int]] = None, max_frames: int = 36_000) -> CarriedPose:
    """The checked pose of an export's entry.  ``pose_ids``: the ids of the file's table (a
    link must be one of them); None when the file has no table.  ``max_frames``: the most
    frames one import writes (source.MAX_IMPORT_FRAMES)."""
    r = _Reader(path, where)
    pid = r.integer(entry, "id", "id")
    start = r.frame(entry, "start", "start", required=True)
    end = r.frame(entry, "end", "end", required=True)
    assert start is not None and end is not None
    if end < start:
        raise r.bad("end", f"frame {end} is before start {start}")
    n = end - start + 1
    if n > max_frames:
        raise r.bad("end", f"{n} frames ({start}..{end}); at most {max_frames} are imported")
    frames = r.integer(entry, "frames", "frames")
    if frames is not None and frames != n:
        raise r.bad("frames", f"{frames}, but start..end ({start}..{end}) is {n} frames")
    name = entry.get("name")
    if name is not None and not isinstance(name, str):
        raise r.bad("name", f"expected a text, found {_show(name)}")
    segments: List[Segment] = []
    for i, s in enumerate(r.items(entry, "segments")):
        kind = s.get("kind")
        if kind not in ("blend", "action"):
            raise r.bad(f"segments[{i}].kind", f"expected \"blend\" or \"action\", found {_show(kind)}")
        a = r.frame(s, "start", f"segments[{i}].start", required=True)
        b = r.frame(s, "end", f"segments[{i}].end", required=True)
        assert a is not None and b is not None
        segments.append(Segment(kind, a, b, r.number(s, "speed", f"segments[{i}].speed")))
    k, d, duration = clock(version, start, end, fps, segments)
    dur = r.number(entry, "duration", "duration")
    if dur is not None and abs(dur - duration) > _TIME_TOL:
        raise r.bad("duration", f"{dur:g} s, but frames {start}..{end} with these segments last {duration:.6g} s "
                                f"on the version-{version} clock")

    def times(obj: Dict[str, Any], name: str, lo: Optional[int], hi: Optional[int]) -> None:
        """The block's seconds must be its frames' (or null when it has none in the pose)."""
        want = _block_times(version, k, d, start, end, lo, hi)
        got = [obj.get("start_time"), obj.get("end_time")]
        if got == [None, None] and "start_time" not in obj:
            return                                  # an entry written without times
        for j, key in enumerate(("start_time", "end_time")):
            g = got[j]
            if g is not None:
                r.number(obj, key, f"{name}.{key}")
            if want is None and g is not None:
                raise r.bad(f"{name}.{key}", f"{g:g} s, but frames {lo}..{hi} are outside the pose "
                                             f"({start}..{end})")
            if want is not None and (g is None or abs(float(g) - want[j]) > _TIME_TOL):
                raise r.bad(f"{name}.{key}", f"{_show(g)}, but frame {lo if j == 0 else hi} is at "
                                             f"{want[j]:.6g} s of the pose (0..{duration:.6g} s)")

    for i, s in enumerate(r.items(entry, "segments")):
        times(s, f"segments[{i}]", segments[i].start, segments[i].end)
    loop = None
    lp = entry.get("loop")
    if lp is not None:
        if not isinstance(lp, dict):
            raise r.bad("loop", f"expected an object or null, found {_show(lp)}")
        a = r.frame(lp, "start_frame", "loop.start_frame", required=True)
        b = r.frame(lp, "end_frame", "loop.end_frame", required=True)
        assert a is not None and b is not None
        if not start <= a <= b <= end:
            raise r.bad("loop", f"frames {a}..{b} are not a range inside the pose ({start}..{end})")
        times(lp, "loop", a, b)
        loop = (a, b)
    refs = pose_ids

    def ref(obj: Dict[str, Any], key: str, name: str, table: bool = False) -> Optional[int]:
        """A pose id; ``table``: one of this character's (a link), not the hit target's."""
        v = r.integer(obj, key, name)
        if v is not None and v < 0:
            raise r.bad(name, f"pose {v} is negative")
        if table and v is not None and refs is not None and v not in refs:
            raise r.bad(name, f"pose {v} is not in the file's pose table")
        return v

    attacks: List[Attack] = []
    for i, ad in enumerate(r.items(entry, "attacks")):
        nm = f"attacks[{i}]"
        bones = ad.get("bones")
        if not isinstance(bones, list) or not all(isinstance(b, str) and _BONE.match(b) for b in bones) \
                or len(bones) > 256:
            raise r.bad(f"{nm}.bones", f"expected a list of bone names, found {_show(bones)}")
        lo, hi = r.frame(ad, "start", f"{nm}.start"), r.frame(ad, "end", f"{nm}.end")
        times(ad, nm, lo, hi)
        at = Attack(bones_raw=[b.replace("_", " ") for b in bones], bones=list(bones), start=lo, end=hi,
                    extra=r.extra(ad, f"{nm}.extra"))
        for key in _ATTACK_INTS:
            setattr(at, key, r.integer(ad, key, f"{nm}.{key}"))
        for key in _ATTACK_FLOATS:
            setattr(at, key, r.number(ad, key, f"{nm}.{key}"))
        for key in _POSE_REFS:
            setattr(at, key, ref(ad, key, f"{nm}.{key}"))
        attacks.append(at)
    nexts: List[NextPose] = []
    for i, x in enumerate(r.items(entry, "next_poses")):
        nm = f"next_poses[{i}]"
        lo, hi = r.frame(x, "start", f"{nm}.start"), r.frame(x, "end", f"{nm}.end")
        times(x, nm, lo, hi)
        nexts.append(NextPose(lo, hi, r.number(x, "time", f"{nm}.time"), extra=r.extra(x, f"{nm}.extra")))
    drags: List[Drag] = []
    for i, x in enumerate(r.items(entry, "drags")):
        nm = f"drags[{i}]"
        lo, hi = r.frame(x, "start", f"{nm}.start"), r.frame(x, "end", f"{nm}.end")
        times(x, nm, lo, hi)
        col = x.get("color")
        color = None
        if col is not None:
            if not isinstance(col, list) or len(col) != 3 or not all(
                    isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 255 for c in col):
                raise r.bad(f"{nm}.color", f"expected three whole numbers 0..255, found {_show(col)}")
            color = (col[0], col[1], col[2])
        drags.append(Drag(lo, hi, r.number(x, "time", f"{nm}.time"), color, extra=r.extra(x, f"{nm}.extra")))
    pose = Pose(0 if pid is None else pid, name=name, start=start, end=end,
                loop_start=None if loop is None else loop[0], loop_end=None if loop is None else loop[1],
                effect_type=r.integer(entry, "effect_type", "effect_type"),
                effect_id=r.text(entry, "effect_id", "effect_id", _BONE), link=ref(entry, "link", "link", True),
                segments=segments, attacks=attacks, drags=drags, next_poses=nexts, extra=r.extra(entry, "extra"))
    have = [f for f in CARRIED_FIELDS if getattr(pose, f, None) not in (None, [], {})]
    if loop is not None:
        have.insert(0, "loop")
    return CarriedPose(version, float(fps), path, where, pose, k, duration, loop, have)


# ---------------------------------------------------------------------------------------
# onto the new frames
# ---------------------------------------------------------------------------------------
def shift_frame(v: Optional[int], offset: int) -> Tuple[Optional[int], bool]:
    """(frame + offset, clamped): a frame that would fall below 0 becomes 0.  Only a frame
    before the pose's Start can (the pose's own frames land on the new ones), and the game
    reads every frame before Start alike (a segment from there holds the first frames, an
    entry frame below Start is raised to it, a window from there is open from the start)."""
    if v is None:
        return None, False
    s = int(v) + int(offset)
    if s > MAX_FRAME:
        raise MeteorError(f"frame {v} + {offset} is past {MAX_FRAME}")
    return (0, True) if s < 0 else (s, False)


def carry(c: CarriedPose, *, pose_id: int, first_frame: int, name: Optional[str], name_codec: Optional[str],
          source: int) -> Tuple[Pose, int, List[str]]:
    """(the new pose, the frame offset, warnings): ``c``'s pose with id ``pose_id``, name
    ``name``, ``source``, and every frame number moved by ``first_frame - c.pose.start``."""
    p = c.pose
    assert p.start is not None and p.end is not None
    off = int(first_frame) - int(p.start)
    clamped: List[str] = []

    def mv(v: Optional[int], what: str) -> Optional[int]:
        try:
            s, cl = shift_frame(v, off)
        except MeteorError as e:
            raise FormatError(f"{c.where}.{what}: {e}", c.path) from None
        if cl:
            clamped.append(what)
        return s

    def blocks(items: Sequence[Any], kind: str, make: Callable[[Any, Optional[int], Optional[int]], Any]) -> List[Any]:
        return [make(b, mv(b.start, f"{kind}[{i}].start"), mv(b.end, f"{kind}[{i}].end")) for i, b in enumerate(items)]

    segs = blocks(p.segments, "segments", lambda s, a, b: Segment(s.kind, int(a or 0), int(b or 0), s.speed))

    def attack(a: Attack, lo: Optional[int], hi: Optional[int]) -> Attack:
        n = Attack(bones_raw=list(a.bones_raw), bones=list(a.bones), start=lo, end=hi, extra=dict(a.extra))
        for key in _ATTACK_INTS + _ATTACK_FLOATS + _POSE_REFS:
            setattr(n, key, getattr(a, key))
        return n

    new = Pose(int(pose_id), name=name, name_codec=name_codec if name is not None else None, source=int(source),
               start=int(first_frame), end=int(p.end) + off,
               loop_start=mv(p.loop_start, "loop.start_frame"), loop_end=mv(p.loop_end, "loop.end_frame"),
               effect_type=p.effect_type, effect_id=p.effect_id, link=p.link, segments=segs,
               attacks=blocks(p.attacks, "attacks", attack),
               drags=blocks(p.drags, "drags", lambda d, a, b: Drag(a, b, d.time, d.color, extra=dict(d.extra))),
               next_poses=blocks(p.next_poses, "next_poses", lambda x, a, b: NextPose(a, b, x.time, extra=dict(x.extra))),
               extra=dict(p.extra))
    warns = []
    if clamped:
        warns.append(f"{c.path}: {c.where}: {', '.join(clamped[:6])}{' ...' if len(clamped) > 6 else ''} "
                     f"fall below frame 0 after the shift by {off} and are written as 0 (before Start, as before)")
    return new, off, warns
