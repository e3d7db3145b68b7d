"""Clips ready to write: one pose's keys after the root-motion mode, and the one
load-select-prepare step that batch export and the viewer share.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..errors import MeteorError
from ..model.character import Character, load_character
from ..model.folder import GameFolder
from ..play.root_motion import apply_root_motion
from .options import ExportOptions, select_poses

if TYPE_CHECKING:
    from ..formats.pos import Pose
    from ..model.clip import Clip
    from ..model.timing import PoseTiming

__all__ = ["ExportClip", "prepare_clips", "Prepared", "prepare_export"]


@dataclass(eq=False)
class ExportClip:
    """One pose ready to write: its clip plus local keys after the root-motion mode.

    ``rotations``/``translations`` are (K,N,·) native local keys shown at
    ``clip.key_times`` on the game's clock (docs/timing.md); the animation ends at the key
    time of ``End``.
    """

    pose: "Pose"
    clip: "Clip"
    rotations: np.ndarray     # (K,N,4) float32
    translations: np.ndarray  # (K,N,3) float32

    @property
    def timing(self) -> "PoseTiming":
        return self.clip.timing

    @property
    def duration(self) -> float:
        return float(self.clip.duration)


def prepare_clips(character: Character, poses: Sequence["Pose"], root_motion: str = "keep",
                  progress: Optional[Callable[[int], None]] = None) -> List[ExportClip]:
    """Build the clip of every pose and apply the root-motion mode to its keys."""
    out = []
    for p in poses:
        clip = character.clip(p.id)
        rot, trans = apply_root_motion(character.skeleton, clip.rotations, clip.translations, root_motion)
        out.append(ExportClip(p, clip, rot, trans))
        if progress is not None:
            progress(1)
    return out


@dataclass(eq=False)
class Prepared:
    """A loaded character, the poses chosen for it and their clips, with every warning."""

    character: Character
    poses: List["Pose"]
    clips: List[ExportClip]
    warnings: List[str]


def prepare_export(folder: Union[str, "os.PathLike[str]", GameFolder], number: int, options: ExportOptions, *,
                   lod: Optional[str] = None, with_mesh: bool = True, strict: bool = True, what: str = "exported",
                   on_selected: Optional[Callable[[int], None]] = None,
                   progress: Optional[Callable[[int], None]] = None) -> Prepared:
    """Load character ``number``, select ``options.poses`` and prepare their clips.

    ``lod`` overrides ``options.lod``.  With ``strict``, a request (``options.poses``) of
    which nothing can be used is an error (``what`` says how, in the message).  ``on_selected(count)`` is called once the poses
    are chosen, ``progress(1)`` after each clip (progress bars).
    """
    ch = load_character(folder, number, options.lod if lod is None else lod, with_mesh=with_mesh)
    poses, warnings = select_poses(ch, options.poses)
    if strict and options.poses is not None and not poses:
        raise MeteorError(f"character {number}: none of the requested poses can be {what}"
                          + (f" ({'; '.join(warnings)})" if warnings else ""))
    if on_selected is not None:
        on_selected(len(poses))
    if strict and not poses and (not with_mesh or ch.mesh is None):
        # nothing usable: no animation, and no mesh either (or a BVH, which has no mesh)
        why = "; ".join(list(ch.notes) + warnings) or "no playable pose"
        raise MeteorError(f"character {number}: nothing can be {what}: no playable pose"
                          f"{'' if not with_mesh else ' and no mesh'} ({why})")
    clips = prepare_clips(ch, poses, options.root_motion, progress=progress)
    return Prepared(ch, poses, clips, list(ch.notes) + warnings)
