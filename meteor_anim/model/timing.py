"""The game's clock for a pose, exactly as the game plays it: the one place of the rules.

Every rule here is read from the Unity remake by the seed article's author
(``365082218/meteor_original_ios``, ``Assets/Meteor/ResLoader/PoseStatus.cs``); docs/timing.md
lists each rule with the remake's function as its source and a worked example.

Two levels:

* :class:`PoseTiming`: one pose's key times, loop, windows and entry frames (reports, exports,
  hand-checking).  Built from a ``.pos`` :class:`~meteor_anim.formats.pos.Pose` in
  O(frames) without touching ``.amb`` data; a pose longer than :data:`MAX_POSE_FRAMES` (or
  than its source's frames) is refused with :class:`NotPlayableError` before anything is
  allocated.
* :class:`~meteor_anim.model.clock.TimingTable` (``model/clock.py``): many poses' timings
  as flat arrays, and the per-tick functions a player calls for thousands of characters at
  once (``advance``, ``locate``, ``frame_at``, ``decide``).

The array cores :func:`wrap_time` and :func:`current_frame` (here) and
``search_keys``/``locate_keys`` (``runtime/locate.py``, shared with the ``locate`` job) are the one
implementation of sampling time, key location and the current frame; PoseTiming (one pose)
and TimingTable / ClipBank (many) both call them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..errors import MeteorError
from ..formats.pos import effective_speed
from ..runtime.locate import locate_keys, search_keys, wrap_loop

#: Frames per second when the ``.amb`` is not at hand (every ``.amb`` seen declares 30).
DEFAULT_FPS = 30.0
#: Longest pose (in frames) the project will time or allocate; the longest real pose has
#: a few hundred.  ``End 2147483647`` must be refused, not allocated.
MAX_POSE_FRAMES = 100_000
#: A blend time at or below this is a cut (PoseStatus.ChangeActionCore: ``BlendTime > 0.01f``).
BLEND_EPSILON = 0.01
#: Blend time at a natural end of a pose without a ``NextPose`` block (OnActionFinished).
NATURAL_END_BLEND = 0.1

#: :func:`blend_time` reasons
CUT_IN = "cut_in"        # an input cuts into the playing pose (LinkAction / TestInputLink)
NATURAL_END = "end"      # the pose reached its End: queued move, link, idle (OnActionFinished)
FALL = "fall"            # ended in the air without a link: falling pose 152, always 0.1 s

#: :meth:`PoseTiming.decide` answers for a queued input (LinkAction)
NOW = "now"              # cut in at once
AT_BLEND = "at_blend"    # wait until the current frame enters a Blend segment
AT_END = "at_end"        # wait for the end of the pose

#: a key time within this below a clock value does not count as passed (current_frame)
FRAME_SLACK = 1e-9
#: the pose the game falls to when a move ends in the air (CommonAction.JumpFall)
FALL_POSE = 152
#: struggle poses (CommonAction.Struggle0 / Struggle): they never end by themselves
#: (PoseStatus.OnActionFinished returns for them, P 394-395) ...
STRUGGLE_POSES = (112, 113)
#: ... and starting one sets a stun of at least this many seconds (ChangeActionCore, P 1357-1360)
STRUGGLE_STUN = 0.32


class NotPlayableError(MeteorError, ValueError):
    """A pose cannot be played: empty, inverted, too long, or outside its source's frames."""


#: A segment's speed as the clock uses it: missing or 0 means 1 (Pose.Bake); negative speeds
#: (no game file has one; the remake would run its clock backwards) are read as 1 too, so key
#: times stay strictly increasing.  The rule is stated once, in the .pos model.
segment_speed = effective_speed


def _i0(v: Optional[int]) -> int:
    """A missing integer field as the remake reads it: 0 (its fields default to 0)."""
    return 0 if v is None else int(v)


def check_frames(pose_id: int, start: Optional[int], end: Optional[int],
                 source_frames: Optional[Tuple[int, int]] = None, *, source: str = "its source") -> int:
    """Number of frames of a pose, or :class:`NotPlayableError` saying why it cannot play.

    Checked before anything is allocated, so ``End 2147483647`` costs nothing."""
    if start is None or end is None:
        raise NotPlayableError(f"pose {pose_id}: not playable: no Start/End")
    if end < start:
        raise NotPlayableError(f"pose {pose_id}: not playable: End {end} is before Start {start}")
    n = int(end) - int(start) + 1
    if n > MAX_POSE_FRAMES:
        raise NotPlayableError(f"pose {pose_id}: not playable: {n} frames (Start {start}, End {end}) "
                               f"exceed the limit of {MAX_POSE_FRAMES}")
    if source_frames is not None:
        first, last = source_frames
        if not (first <= start and end <= last):
            raise NotPlayableError(f"pose {pose_id}: not playable: frames {start}..{end} are not all in "
                                   f"{source} (frames {first}..{last})")
    return n


def frame_speeds(start: int, end: int, segments: Sequence[Any]) -> np.ndarray:
    """Speed of every frame ``start..end``: the **first** segment in file order (Blend and
    Action alike) whose inclusive range holds the frame; none means 1 (Pose.Bake)."""
    n = check_frames(-1, start, end)
    speed = np.ones(n, dtype=np.float64)
    for seg in reversed(list(segments)):          # earlier segments overwrite later ones
        lo = max(_i0(seg.start), start) - start
        hi = min(_i0(seg.end), end) - start
        if lo <= hi:
            speed[lo:hi + 1] = segment_speed(getattr(seg, "speed", None))
    return speed


def key_times(start: int, end: int, fps: float, segments: Sequence[Any] = ()) -> np.ndarray:
    """Clock time (s) of every frame ``start..end``: Start at 0; the step into frame i lasts
    ``(1/fps) / speed(i)``, the speed of the frame the step **arrives at** (Pose.Bake)."""
    fps = _check_fps(fps)
    speed = frame_speeds(start, end, segments)
    k = np.empty(len(speed), dtype=np.float64)
    k[0] = 0.0
    np.cumsum(1.0 / speed[1:], out=k[1:])     # in frames first: exact for whole-number sums
    return k / fps


def _check_fps(fps: float) -> float:
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise NotPlayableError(f"frame rate must be a finite number above 0, got {fps}")
    return fps


# --- the array cores: one implementation for one pose and for many -------------------

def wrap_time(t: np.ndarray, duration: Any, looping: Any, t_loop_start: Any, t_loop_end: Any) -> np.ndarray:
    """Clock time to sample for play time ``t`` (PoseStatus.WrapperTime), element-wise: while
    ``looping``, a time past t(LoopEnd) wraps into t(LoopStart)..t(LoopEnd) (a hold when they
    are equal; runtime.locate.wrap_loop); otherwise it is clamped to 0..duration."""
    over = np.asarray(looping, bool) & (t > np.asarray(t_loop_end, np.float64))
    return np.where(over, wrap_loop(t, t_loop_start, t_loop_end), np.clip(t, 0.0, duration))


def current_frame(axis: np.ndarray, offset: Any, count: Any, start: Any, end: Any, tt: np.ndarray,
                  base: Any = 0.0, left: Optional[np.ndarray] = None) -> np.ndarray:
    """The game's "current frame" at clock time ``tt`` (in 0..duration): the upper frame of
    the interval being interpolated, ``Start + max(1, keys before tt)``, never past End
    (PoseState.EvaluatePoseClamp and Pose.GetFrame); ``Start + 1`` at t = 0.  A key less
    than :data:`FRAME_SLACK` below ``tt`` is not before it (a clock of n ticks that meets a
    key time exactly on paper; ``left`` given: searched at ``tt - FRAME_SLACK``)."""
    if left is None:
        left = np.searchsorted(axis, tt - FRAME_SLACK + base, side="left")
    below = np.clip(left - offset, 0, count)
    return np.minimum(start + np.maximum(below, 1), end)


@dataclass(frozen=True)
class AttackWindow:
    """An ``Attack`` block as the clock sees it: active while ``t0 <= t <= t1`` (clock s)."""

    start: int                 # frame, clamped into the pose (PoseStatus.IsInKeyFrame)
    end: int
    t0: float
    t1: float
    bones: Tuple[str, ...]     # spaces read as ``_`` (the .pos reader does it)


@dataclass(frozen=True)
class NextPoseWindow:
    """The last ``NextPose`` block: input accepted while ``start < frame < end`` (strict)."""

    start: int
    end: int
    time: float                # blend time of a move leaving this pose; missing -> 0


@dataclass(frozen=True, eq=False)
class PoseTiming:
    """One pose's clock: key times, game duration, loop, windows and entry frames.

    All times are clock seconds from the pose's ``Start`` frame.  Build with
    :meth:`from_pose`; the fields are plain data, so tests can check them against the file.
    """

    pose_id: int
    start: int
    end: int
    fps: float
    key_times: np.ndarray                      # (end-start+1,) float64, strictly increasing
    loop: Optional[Tuple[int, int]]            # (LoopStart, LoopEnd) frames, or None
    blends: Tuple[Tuple[int, int], ...]        # Blend segments (start, end) in file order
    attacks: Tuple[AttackWindow, ...]          # every Attack block, file order (first active wins)
    drag: Optional[Tuple[int, int]]            # last Drag block (frames, clamped), or None
    next_pose: Optional[NextPoseWindow]        # last NextPose block, or None
    is_attack: bool                            # has Attack blocks ("previous pose was an attack")
    entry_frame: int                           # entry frame after a non-attack pose
    entry_frame_after_attack: int              # entry frame after an attack pose
    extra: Dict[str, Any] = field(default_factory=dict, compare=False)

    # construction ------------------------------------------------------------------
    @classmethod
    def from_pose(cls, pose: Any, fps: float = DEFAULT_FPS,
                  source_frames: Optional[Tuple[int, int]] = None, *, source: str = "its source"
                  ) -> "PoseTiming":
        """The clock of a ``.pos`` pose at ``fps``; ``source_frames`` = (first, last) frame of
        the ``.amb`` it plays from, when known (a pose outside them is not playable)."""
        if getattr(pose, "source", None) is None:
            raise NotPlayableError(f"pose {pose.id}: not playable: empty (no source)")
        check_frames(pose.id, pose.start, pose.end, source_frames, source=source)
        start, end = int(pose.start), int(pose.end)
        segments = list(pose.segments)
        k = key_times(start, end, fps, segments)
        k.setflags(write=False)
        loop = _loop(start, end, pose.loop_start, pose.loop_end)

        def kt(frame: int) -> float:
            return float(k[min(max(frame, start), end) - start])

        attacks = tuple(AttackWindow(min(max(_i0(a.start), start), end), min(max(_i0(a.end), start), end),
                                     kt(_i0(a.start)), kt(_i0(a.end)), tuple(a.bones)) for a in pose.attacks)
        drag = None
        if pose.drags:
            d = pose.drags[-1]
            drag = (min(max(_i0(d.start), start), end), min(max(_i0(d.end), start), end))
        nxt = None
        if pose.next_poses:
            n = pose.next_poses[-1]
            nxt = NextPoseWindow(_i0(n.start), _i0(n.end), 0.0 if n.time is None else float(n.time))
        blends = tuple((_i0(s.start), _i0(s.end)) for s in segments if s.kind == "blend")
        return cls(int(pose.id), start, end, float(fps), k, loop, blends, attacks, drag, nxt,
                   bool(pose.attacks), _entry(start, end, segments, loop, False),
                   _entry(start, end, segments, loop, True))

    # the clock ---------------------------------------------------------------------
    @property
    def num_keys(self) -> int:
        return int(len(self.key_times))

    @property
    def duration(self) -> float:
        """The game's duration: the key time of ``End`` (End is not held for a frame)."""
        return float(self.key_times[-1])

    def key_time(self, frame: int) -> float:
        """Clock time at which ``frame`` is shown exactly."""
        if not self.start <= frame <= self.end:
            raise NotPlayableError(f"pose {self.pose_id}: frame {frame} is outside {self.start}..{self.end}")
        return float(self.key_times[frame - self.start])

    @property
    def loop_seconds(self) -> Optional[Tuple[float, float]]:
        """(t(LoopStart), t(LoopEnd)): one cycle lasts their difference; 0 is a frame hold."""
        if self.loop is None:
            return None
        return self.key_time(self.loop[0]), self.key_time(self.loop[1])

    def wrap(self, t: Union[float, np.ndarray], looping: bool = True) -> np.ndarray:
        """Clock time to sample for play time ``t`` (see :func:`wrap_time`)."""
        ls = self.loop_seconds
        tt = np.asarray(t, dtype=np.float64)
        return wrap_time(tt, self.duration, bool(looping and ls is not None), *(ls or (0.0, 0.0)))

    def frame_at(self, t: Union[float, np.ndarray]) -> np.ndarray:
        """The game's "current frame" at clock time ``t`` (see :func:`current_frame`)."""
        tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration)
        return current_frame(self.key_times, 0, self.num_keys, self.start, self.end, tt)

    def locate(self, t: Union[float, np.ndarray], looping: bool = True
               ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(key_a, key_b, alpha) with key indices local to this pose (see :func:`locate_keys`)."""
        return locate_keys(self.key_times, self.key_times, 0, self.num_keys - 1, self.wrap(t, looping))

    # windows -----------------------------------------------------------------------
    def attack_at(self, t: float) -> int:
        """Index of the Attack block active at clock ``t`` (the first in file order), or -1."""
        for i, a in enumerate(self.attacks):
            if a.t0 <= t <= a.t1:
                return i
        return -1

    @property
    def drag_seconds(self) -> Optional[Tuple[float, float]]:
        """The weapon trail is drawn while ``t0 <= t <= t1`` (last Drag block only)."""
        if self.drag is None:
            return None
        return self.key_time(self.drag[0]), self.key_time(self.drag[1])

    def input_open(self, frame: int) -> bool:
        """Whether the last NextPose block accepts an input at ``frame`` (strict bounds,
        MeteorController.CheckPos).  Without NextPose the game's action table decides: False."""
        n = self.next_pose
        return n is not None and n.start < frame < n.end

    def frames_seconds(self, lo: int, hi: int) -> Optional[Tuple[float, float]]:
        """Clock span during which the current frame is in ``lo..hi``: ``t0 < t <= t1``
        (closed at 0 when it holds from the pose's first tick); None if it never is."""
        first = min(self.start + 1, self.end)
        a, b = max(lo, first), min(hi, self.end)
        if a > b:
            return None
        t0 = 0.0 if a == first else float(self.key_times[a - 1 - self.start])
        return t0, float(self.key_times[b - self.start])

    @property
    def next_pose_seconds(self) -> Optional[Tuple[float, float]]:
        """Clock span of the NextPose input window (``start < frame < end``)."""
        n = self.next_pose
        return None if n is None else self.frames_seconds(n.start + 1, n.end - 1)

    @property
    def blend_seconds(self) -> List[Tuple[float, float]]:
        """Clock spans in which a queued input cuts in (current frame inside a Blend)."""
        spans = (self.frames_seconds(a, b) for a, b in self.blends)
        return [s for s in spans if s is not None]

    def decide(self, frame: int) -> str:
        """When a queued move starts, asked at ``frame`` (PoseStatus.LinkAction): NOW inside a
        Blend segment (inclusive), AT_BLEND before one, else AT_END for an attack pose or a pose
        with NextPose, else NOW (a plain pose past its blends takes the input at once)."""
        for a, b in self.blends:
            if a <= frame <= b:
                return NOW
            if frame < a:
                return AT_BLEND
        if self.is_attack or self.next_pose is not None:
            return AT_END
        return NOW

    # changing pose -----------------------------------------------------------------
    def entry(self, after_attack: bool) -> int:
        """The frame a blend into this pose freezes on (PoseStatus.ChangeActionCore)."""
        return self.entry_frame_after_attack if after_attack else self.entry_frame

    def start_time(self, after_attack: bool, blend: float) -> float:
        """Clock value the pose starts from: the entry frame's key time when ``blend`` is a
        real blend (> 0.01 s; the clock is frozen there during it), else 0."""
        return self.key_time(self.entry(after_attack)) if blend > BLEND_EPSILON else 0.0

    def windows(self) -> Dict[str, Any]:
        """The ``windows`` object of ``poses --timeline`` (seconds, rounded to µs): ``attack``
        [t0, t1, bones] per Attack block, ``drag``/``next_pose`` [t0, t1] or None, ``blend``
        [t0, t1] per Blend segment the current frame can be in."""
        def r(span: Optional[Tuple[float, float]]) -> Optional[List[float]]:
            return None if span is None else [round(span[0], 6), round(span[1], 6)]
        return {"attack": [[round(a.t0, 6), round(a.t1, 6), list(a.bones)] for a in self.attacks],
                "drag": r(self.drag_seconds), "next_pose": r(self.next_pose_seconds),
                "blend": [r(s) for s in self.blend_seconds]}


def _loop(start: int, end: int, loop_start: Optional[int], loop_end: Optional[int]) -> Optional[Tuple[int, int]]:
    """Loop frames per PoseStatus.Parse/ChangeActionCore: a LoopStart below Start is raised to
    Start; the pose loops only when both values are then non-zero.  Values past End (the
    remake would index past its key list) are clamped to End; a LoopEnd below LoopStart is
    read as a hold at LoopStart.  Neither case occurs in the game's files."""
    ls = loop_start
    if ls is not None and ls < start:
        ls = start
    if not ls or not loop_end:
        return None
    ls = min(int(ls), end)
    le = min(max(int(loop_end), ls), end)
    return ls, le


def _entry(start: int, end: int, segments: Sequence[Any], loop: Optional[Tuple[int, int]],
           after_attack: bool) -> int:
    """Entry frame (PoseStatus.ChangeActionCore): the first segment, or after an attack the
    first that does not span exactly Start..End; Blend -> its start (its end after an attack),
    Action -> Start (its start after an attack); no segment -> Start.  Clamped into the pose
    and, for a looping pose, to LoopStart."""
    seg = None
    if segments:
        if after_attack:
            seg = next((s for s in segments if not (_i0(s.start) == start and _i0(s.end) == end)), None)
        else:
            seg = segments[0]
    if seg is None:
        f = start
    elif seg.kind == "action":
        f = _i0(seg.start) if after_attack else start
    else:
        f = _i0(seg.end) if after_attack else _i0(seg.start)
    f = min(max(f, start), end)
    if loop is not None and f > loop[0]:
        f = loop[0]
    return f


def blend_time(outgoing: Optional[PoseTiming], reason: str, *, same_pose: bool = False) -> float:
    """Seconds the game blends from ``outgoing`` into the next pose (0 = a cut).

    The outgoing pose's NextPose ``Time``; without NextPose 0.1 s at a natural end and 0 for
    an input that cuts in; 0.1 s when falling to pose 152; 0 when replaying the playing pose
    (PoseStatus.ChangeAction / LinkAction / OnActionFinished).  Values <= 0.01 s are cuts."""
    if reason not in (CUT_IN, NATURAL_END, FALL):
        raise ValueError(f"blend reason must be one of {CUT_IN!r}, {NATURAL_END!r}, {FALL!r}; got {reason!r}")
    if same_pose:
        return 0.0
    if reason == FALL:
        b = NATURAL_END_BLEND
    elif outgoing is not None and outgoing.next_pose is not None:
        b = outgoing.next_pose.time
    else:
        b = NATURAL_END_BLEND if reason == NATURAL_END else 0.0
    return b if b > BLEND_EPSILON and math.isfinite(b) else 0.0


#: loop exit kinds (PoseStatus.PlayPosEvent): what makes a pose leave its loop at LoopEnd
LOOP_NEVER = 0       # idle 0-21, walk/run 140-150, boomerang waits 219/221/223
LOOP_ON_GROUND = 1   # every other looping pose (landing 180 and 332 included): leaves on the ground
LOOP_ALWAYS = 2      # weapon change 24 and 36: leave the first time they reach LoopEnd


def loop_exit_kind(pose_id: Union[int, np.ndarray]) -> np.ndarray:
    """Loop exit kind per pose id (vectorised).  Hit stun is separate: while a stun time is
    running the pose keeps looping whatever its kind, and leaves when it runs out."""
    p = np.asarray(pose_id, dtype=np.int64)
    kind = np.full(p.shape, LOOP_ON_GROUND, dtype=np.int8)
    kind[((p >= 0) & (p <= 21)) | ((p >= 140) & (p <= 150)) | np.isin(p, (219, 221, 223))] = LOOP_NEVER
    kind[np.isin(p, (24, 36))] = LOOP_ALWAYS
    return kind


def leaves_loop(kind: np.ndarray, on_ground: np.ndarray) -> np.ndarray:
    """Whether a character whose pose reaches LoopEnd leaves the loop this time."""
    kind = np.asarray(kind)
    return (kind == LOOP_ALWAYS) | ((kind == LOOP_ON_GROUND) & np.asarray(on_ground, dtype=bool))
