"""Clips: a pose's frames as dense local-pose arrays on the game's clock.

A clip is built once from a ``.pos`` pose and the ``.amb`` its ``source`` names, then
sampled many times by the runtime.  Keys are in skeleton (parents-first) node order:
bone 0 takes the frame's root position, other bones keep their rest translation and
only rotate, dummies take their per-frame position and rotation (``d_base`` carries
root motion).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional, Tuple, Union

import numpy as np

from ..formats.amb import MAX_ABS_FLOAT, AmbFile, check_values
from ..errors import MeteorError, MissingDataError
from ..formats.pos import Pose
from .skeleton import Skeleton
from .timing import NotPlayableError, PoseTiming, check_frames

#: `.pos` source numbers
SOURCE_SHARED = 0   # character.amb, shared by all characters, frames numbered from 1
SOURCE_OWN = 1      # the character's own p{N}.amb, frames numbered from 0 (frame 0 = T-pose)
SOURCE_FILES = {SOURCE_SHARED: "character.amb", SOURCE_OWN: "the character's own .amb"}


class ClipError(MeteorError, ValueError):
    """A pose cannot be turned into a clip (frames absent from its source, bad range)."""


@dataclass(eq=False)
class Clip:
    """One playable pose: ``rotations[k]``/``translations[k]`` is the local pose of key ``k``,
    shown at clock time ``timing.key_times[k]`` (the game's clock, model/timing.py)."""

    pose_id: int
    name: str
    source: int
    frame_numbers: np.ndarray   # (K,) int32
    timing: PoseTiming
    rotations: np.ndarray       # (K,N,4) float32
    translations: np.ndarray    # (K,N,3) float32
    fps: float

    @property
    def duration(self) -> float:
        """The game's duration: the key time of End."""
        return self.timing.duration

    @property
    def num_keys(self) -> int:
        return len(self.frame_numbers)

    @property
    def key_times(self) -> np.ndarray:
        return self.timing.key_times

    @property
    def loop(self) -> Optional[Tuple[int, int]]:
        """Loop range as (LoopStart, LoopEnd) frame numbers, or None."""
        return self.timing.loop

    def key_time(self, frame_number: int) -> float:
        """Time at which ``frame_number`` is shown exactly."""
        if not self.timing.start <= frame_number <= self.timing.end:
            raise ClipError(f"frame {frame_number} is not in pose {self.pose_id}")
        return self.timing.key_time(frame_number)

    def locate(self, t: Union[float, np.ndarray], looping: bool = True
               ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(key_a, key_b, alpha) of this clip at play times ``t`` (TimingTable.locate)."""
        return self.timing.locate(t, looping)


def frame_pose(skeleton: Skeleton, amb: AmbFile, record_indices: np.ndarray) -> tuple:
    """Local rotations (K,N,4) and translations (K,N,3) of the given ``.amb`` records."""
    idx = np.asarray(record_indices, dtype=np.int64)
    k = len(idx)
    n = skeleton.num_nodes
    if amb.num_bones != skeleton.num_bones or amb.num_dummies != skeleton.num_dummies:
        raise ClipError(f"frames have {amb.num_bones} bones/{amb.num_dummies} dummies, skeleton has "
                        f"{skeleton.num_bones}/{skeleton.num_dummies}")
    rot = np.empty((k, n, 4), dtype=np.float32)
    trans = np.empty((k, n, 3), dtype=np.float32)
    trans[:] = skeleton.rest_translations
    rot[:, skeleton.bone_nodes] = amb.rotations[idx]
    if skeleton.num_dummies:
        rot[:, skeleton.dummy_nodes] = amb.dummy_rotations[idx]
        trans[:, skeleton.dummy_nodes] = amb.dummy_positions[idx]
    if skeleton.num_bones:
        trans[:, skeleton.bone_nodes[0]] = amb.root_positions[idx]
    # The one rule for non-finite or absurd .amb values (issue 15): every frame reaches a
    # clip, a sample, a render or an export through here, and a record holding one is
    # refused with the file, record, frame and field named.  Checked on the gathered
    # copy (cheap); the slow search for the first bad float runs only on failure.
    if not (_finite(rot) and _finite(trans)):
        check_values(amb, indices=idx)
    # Files hold unit quaternions to 5 digits; renormalise so slerp stays exact.
    norm = np.linalg.norm(rot, axis=-1, keepdims=True)
    bad = ~(norm > 1e-8)
    rot = np.where(bad, np.array([1, 0, 0, 0], np.float32), rot / np.where(bad, 1, norm))
    return rot.astype(np.float32, copy=False), trans


def _finite(a: np.ndarray) -> bool:
    return bool(np.isfinite(a).all() and (np.abs(a) <= MAX_ABS_FLOAT).all())


def build_clip(skeleton: Skeleton, pose: Pose, sources: Mapping[int, Optional[AmbFile]], *,
               timing: Optional[PoseTiming] = None, indices: Optional[np.ndarray] = None) -> Clip:
    """Clip for ``pose`` from ``sources`` (source number -> AmbFile or None if not found).

    ``timing`` and ``indices`` (the pose's record indices, :func:`pose_frame_indices`) are
    what a caller already found for the pose (Character keeps both per pose): given, they
    are used as they are, so the clock is built and the frames checked once per pose."""
    if pose.source is None or pose.start is None or pose.end is None:
        raise ClipError(f"pose {pose.id} is empty (no source/start/end)")
    amb = sources.get(pose.source)
    if amb is None:
        raise MissingDataError(f"pose {pose.id} needs {SOURCE_FILES.get(pose.source, f'source {pose.source}')},"
                               " not found")
    if pose.end < pose.start:
        raise ClipError(f"pose {pose.id}: End {pose.end} is before Start {pose.start}")
    if timing is None:
        try:   # checked before anything is allocated: End 2147483647 must cost nothing
            first, last = amb.first_frame, amb.last_frame
            timing = PoseTiming.from_pose(pose, amb.fps, None if first is None or last is None else (first, last),
                                          source=SOURCE_FILES.get(pose.source, f"source {pose.source}"))
        except NotPlayableError as e:
            raise ClipError(str(e)) from None
    frames = np.arange(pose.start, pose.end + 1, dtype=np.int64)
    if indices is None:
        try:
            indices = amb.frame_indices(frames)
        except (KeyError, IndexError, ValueError) as e:
            raise ClipError(f"pose {pose.id}: frames {pose.start}..{pose.end} not all in "
                            f"{SOURCE_FILES.get(pose.source)} (frames {amb.first_frame}..{amb.last_frame})") from e
    rot, trans = frame_pose(skeleton, amb, indices)
    return Clip(pose.id, pose.name or "", pose.source, frames.astype(np.int32), timing, rot, trans,
                float(amb.fps))


def pose_frame_indices(pose: Pose, sources: Mapping[int, Optional[AmbFile]]) -> Optional[np.ndarray]:
    """Record indices of every frame of ``pose`` in the source it names, or None when the
    pose is not playable (empty, inverted, too long, or frames absent)."""
    if pose.source is None or pose.start is None or pose.end is None or pose.end < pose.start:
        return None
    amb = sources.get(pose.source)
    if amb is None or amb.num_frames == 0:
        return None
    first, last = amb.first_frame, amb.last_frame
    if first is None or last is None:   # only without frames, excluded above
        return None
    try:
        check_frames(pose.id, pose.start, pose.end, (first, last))
    except NotPlayableError:
        return None
    try:
        return amb.frame_indices(np.arange(pose.start, pose.end + 1, dtype=np.int64))
    except (KeyError, IndexError, ValueError, MeteorError):
        return None


def unplayable_reason(pose: Pose, sources: Mapping[int, Optional[AmbFile]],
                      labels: Optional[Mapping[int, str]] = None) -> Optional[str]:
    """None when ``pose`` can play, else the one short reason every command shows for it
    (``poses`` text and JSON ``reason``, ``export``, ``render``, ``sample``, ``view``,
    ``simulate``), e.g. ``"needs character.amb, not found"``.  ``labels`` names the sources
    (default :data:`SOURCE_FILES`; a character passes ``p{N}.amb`` for its own)."""
    names = {**SOURCE_FILES, **(labels or {})}
    if pose.source is None:
        return "empty (no frame source)"
    label = names.get(pose.source, f"source {pose.source}")
    try:
        check_frames(pose.id, pose.start, pose.end)
    except NotPlayableError as e:
        return str(e).split("not playable: ", 1)[-1]
    amb = sources.get(pose.source)
    if amb is None:
        return f"needs {label}, not found"
    first, last = amb.first_frame, amb.last_frame
    if amb.num_frames == 0 or first is None or last is None:
        return f"{label} holds no frames"
    assert pose.start is not None and pose.end is not None     # check_frames said so
    if not (first <= pose.start and pose.end <= last):
        return f"frames {pose.start}..{pose.end} are not all in {label} (frames {first}..{last})"
    if pose_frame_indices(pose, sources) is None:
        return f"frames {pose.start}..{pose.end} are not all in {label} (some are missing)"
    return None


def pose_playable(pose: Pose, sources: Mapping[int, Optional[AmbFile]]) -> bool:
    """Whether every frame of ``pose`` is present in the source it names."""
    return pose_frame_indices(pose, sources) is not None
