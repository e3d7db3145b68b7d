"""A character: skeleton, mesh, pose table and the frame sources found for it.

``load_character(folder, number)`` reads what the game folder has and records what it
lacks, so a character without the shared ``character.amb`` still loads, shows its mesh
and plays the poses whose frames are in its own file, and says what the rest would need.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Tuple, Union

from .. import formats
from ..formats.amb import AmbFile
from ..errors import MeteorError, MissingDataError
from ..formats.pos import Pose, PosFile
from .clip import SOURCE_OWN, SOURCE_SHARED, Clip, ClipError, build_clip, pose_frame_indices, unplayable_reason
from .folder import SHARED_AMB, GameFolder
from .mesh import Mesh, build_mesh
from .skeleton import Skeleton
from .timing import DEFAULT_FPS, NotPlayableError, PoseTiming

_AMB_CACHE: Dict[tuple, AmbFile] = {}


def _read_amb(path: Path) -> AmbFile:
    """Read and cache by path+mtime: the 12 MB shared file is used by every character of
    a folder.  A copy in memory, not a memory map: a map of a file that another program
    truncates kills the process with SIGBUS on the next access (issue 15), and reading
    12 MB costs a few milliseconds."""
    try:
        st = path.stat()
    except OSError as e:
        raise formats.read_error(path, e) from None
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    amb = _AMB_CACHE.get(key)
    if amb is None:
        amb = formats.read(path)
        if len(_AMB_CACHE) > 8:
            _AMB_CACHE.clear()
        _AMB_CACHE[key] = amb
    return amb


@dataclass(eq=False)
class Character:
    number: int
    folder: GameFolder
    skeleton: Skeleton
    poses: Optional[PosFile]
    mesh: Optional[Mesh] = None
    sources: Dict[int, Optional[AmbFile]] = field(default_factory=dict)
    lod: Optional[str] = None
    notes: List[str] = field(default_factory=list)
    _clips: Dict[int, Clip] = field(default_factory=dict, repr=False)
    # a pose's record indices (None: not playable) and its clock, by what they depend on (an
    # edited pose is checked again): an export asks while selecting poses, for every row of
    # its pose table and for the clip, which takes both from here (one check, one clock)
    _playable: Dict[tuple, Tuple[Pose, Any]] = field(default_factory=dict, repr=False)
    _timings: Dict[tuple, Tuple[Pose, Optional[PoseTiming]]] = field(default_factory=dict, repr=False)

    # poses ----------------------------------------------------------------------------
    def pose(self, pose_id: int) -> Pose:
        if self.poses is None:
            raise MissingDataError(f"character {self.number}: no .pos pose table found")
        p = self.poses.by_id().get(int(pose_id))
        if p is None:
            raise MeteorError(f"character {self.number}: no pose {pose_id}")
        return p

    def is_playable(self, pose: Union[int, Pose]) -> bool:
        p = pose if isinstance(pose, Pose) else self.pose(pose)
        return self._frame_indices(p) is not None

    def why_not_playable(self, pose: Union[int, Pose]) -> Optional[str]:
        """None when the pose can play, else its one reason string
        (:func:`meteor_anim.model.clip.unplayable_reason`), e.g. "needs character.amb, not found"."""
        p = pose if isinstance(pose, Pose) else self.pose(pose)
        if self._frame_indices(p) is not None:
            return None
        return unplayable_reason(p, self.sources, {SOURCE_OWN: f"p{self.number}.amb"}) or "frames not found"

    def _frame_indices(self, p: Pose) -> Any:
        """The pose's record indices in its source, or None when it is not playable (kept;
        the pose is held with them so its id is not reused while the entry lives)."""
        key = (id(p), p.source, p.start, p.end)
        hit = self._playable.get(key)
        if hit is None:
            hit = self._playable[key] = (p, pose_frame_indices(p, self.sources))
        return hit[1]

    def playable_poses(self) -> List[Pose]:
        return [p for p in (self.poses or []) if self.is_playable(p)]

    def clip(self, pose_id: int) -> Clip:
        """The clip of a pose (built on first use, then kept)."""
        c = self._clips.get(int(pose_id))
        if c is None:
            p = self.pose(pose_id)
            idx = self._frame_indices(p)
            if idx is None:   # not playable: the one reason string, as `poses` shows it
                why = self.why_not_playable(p)
                err = MissingDataError if why and why.startswith("needs ") else ClipError
                raise err(f"character {self.number}: pose {p.id} is not playable: {why}")
            else:
                c = build_clip(self.skeleton, p, self.sources, timing=self.timing(p), indices=idx)
            self._clips[int(pose_id)] = c
        return c

    def clips(self) -> Iterator[Clip]:
        for p in self.playable_poses():
            yield self.clip(p.id)

    def timing(self, pose: Pose) -> Optional[PoseTiming]:
        """The pose's clock even when its frames are absent (fps from a found source, else 30);
        None when it cannot be timed (empty, inverted, longer than MAX_POSE_FRAMES).  Built
        once per pose and kept: the pose table, the viewer and the pose's clip share it."""
        amb = self.sources.get(pose.source) if pose.source is not None else None
        fps = amb.fps if amb is not None else DEFAULT_FPS
        key = (id(pose), pose.source, pose.start, pose.end, fps)
        hit = self._timings.get(key)
        if hit is None:
            try:
                tm: Optional[PoseTiming] = PoseTiming.from_pose(pose, fps)
            except NotPlayableError:
                tm = None
            hit = self._timings[key] = (pose, tm)
        return hit[1]

    def forget(self, pose_id: Optional[int] = None) -> None:
        """Drop what was built from pose ``pose_id`` (every pose when None): its clip, clock
        and frame check are built again on next use.  An editor calls it after it changed a
        pose of :attr:`poses` (clips are kept by pose id)."""
        if pose_id is None:
            self._clips.clear()
            self._playable.clear()
            self._timings.clear()
            return
        self._clips.pop(int(pose_id), None)
        for cache in (self._playable, self._timings):
            for k in [k for k, (p, _) in cache.items() if p.id == pose_id]:
                del cache[k]

    def edit_limits(self) -> Tuple[Dict[int, Tuple[int, int]], List[str]]:
        """What an edit of this character's pose table is checked against
        (:func:`meteor_anim.formats.pos.edit.check_pose`): the first and last frame number of
        every ``.amb`` source found, and the skeleton's bone and dummy names."""
        spans: Dict[int, Tuple[int, int]] = {}
        for src, amb in self.sources.items():
            if amb is not None and amb.num_frames and amb.first_frame is not None \
                    and amb.last_frame is not None:
                spans[src] = (int(amb.first_frame), int(amb.last_frame))
        return spans, list(self.skeleton.names)

    # reporting -------------------------------------------------------------------------
    def summary(self) -> Dict[str, object]:
        poses = list(self.poses or [])
        non_empty = [p for p in poses if p.source is not None]
        return {"number": self.number, "poses": len(poses),
                "playable_poses": sum(1 for p in non_empty if self.is_playable(p)),
                "notes": list(self.notes)}


def _missing_costs(number: int, poses: Optional[PosFile], sources: Dict[int, Optional[AmbFile]]) -> List[str]:
    notes: List[str] = []
    if poses is None:
        return notes
    total = len(poses.poses)
    for src, label in ((SOURCE_SHARED, SHARED_AMB), (SOURCE_OWN, f"p{number}.amb")):
        if sources.get(src) is None:
            need = sum(1 for p in poses if p.source == src)
            if need:
                notes.append(f"character {number}: {need} of {total} poses need {label}, not found")
    return notes


def load_character(folder: Union[str, os.PathLike, GameFolder], number: int, lod: Optional[str] = None,
                   *, with_mesh: bool = True) -> Character:
    """Load character ``number`` from a game folder.

    ``lod`` is ``"full"``, ``"800"``, ``"300"`` or None (the most detailed mesh found).
    Missing frames are not an error here: the character records them in ``notes`` and
    reports the affected poses as not playable.
    """
    gf = folder if isinstance(folder, GameFolder) else GameFolder(folder)
    cf = gf.character(number)
    if cf.bnc is None:
        raise MissingDataError(f"character {number}: no p{number}.bnc skeleton in {gf.path}")
    skeleton = Skeleton.from_bnc(formats.read(cf.bnc))
    poses = formats.read(cf.pos) if cf.pos is not None else None
    sources: Dict[int, Optional[AmbFile]] = {
        SOURCE_SHARED: _read_amb(gf.shared_amb) if gf.shared_amb is not None else None,
        SOURCE_OWN: _read_amb(cf.amb) if cf.amb is not None else None,
    }
    notes = _missing_costs(number, poses, sources)
    if cf.amb_from is not None:
        notes.append(f"character {number}: has no .amb of its own; uses p{cf.amb_from}.amb (as the game does)")
    if poses is None:
        notes.append(f"character {number}: no p{number}.pos pose table found")
    elif not poses.poses:
        notes.append(f"character {number}: {cf.pos}: holds no poses")
    mesh = None
    if with_mesh:
        skc_path = cf.skc_for(lod)
        if skc_path is None:
            if lod is not None and cf.skc:
                raise MissingDataError(f"character {number}: no LOD {lod!r} mesh (have {', '.join(cf.skc)})")
            notes.append(f"character {number}: no .skc mesh found")
        else:
            mesh = build_mesh(formats.read(skc_path), skeleton, gf.texture, skc_path)
            for mm in mesh.materials:
                if mm.material.has_texture and mm.texture_path is None:
                    notes.append(f"character {number}: texture {mm.material.texture} not found")
    return Character(number, gf, skeleton, poses, mesh, sources, lod, notes)
