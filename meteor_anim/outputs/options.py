"""Export options and pose selection: what an export writes and which poses go into it.

:class:`ExportOptions` maps one to one onto the ``export`` flags; :func:`parse_pose_list`
reads ``--poses 0,3,10-20``; :func:`select_poses` picks the poses of one character and
says which requested ones cannot be exported.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, List, Optional, Sequence, Tuple

from ..errors import MeteorError
from ..play.modes import ROOT_MOTION_MODES

if TYPE_CHECKING:
    from ..formats.pos import Pose
    from ..model.character import Character

__all__ = ["FORMATS", "ALPHA_MODES", "ROOT_MOTION_MODES", "MAX_POSE_IDS", "ExportOptions", "parse_pose_list",
           "select_poses"]

#: output formats and their file extension
FORMATS = {"glb": ".glb", "gltf": ".gltf", "bvh": ".bvh"}
#: how "ALPHA" materials are drawn: alpha test at 0.5 (their alpha is 0 or 255) or blended
ALPHA_MODES = ("mask", "blend")
#: the most poses one --poses list may name (ids are small; this stops "0-999999999")
MAX_POSE_IDS = 100_000


#: scales (output units per game unit) accepted: a game position (at most ~1e4 units) times
#: the scale stays a normal float32 with its precision; 1e-300 made every position 0
MIN_SCALE, MAX_SCALE = 1e-6, 1e6


@dataclass
class ExportOptions:
    """What an export writes; the CLI flags map one to one onto these fields."""

    format: str = "glb"                      # "glb" | "gltf" | "bvh"
    lod: Optional[str] = None                # "full" | "800" | "300" | None (best mesh found)
    poses: Optional[Sequence[int]] = None    # pose ids; None = every playable pose
    root_motion: str = "keep"                # "keep" | "bake" | "drop"
    scale: Optional[float] = None            # metres per game unit; None = spaces.DEFAULT_GLTF_SCALE
    force: bool = False                      # overwrite existing files
    alpha: str = "mask"                      # "mask" | "blend": glTF alphaMode of "ALPHA" materials
    skip_existing: bool = False              # keep outputs that exist and are complete (resume a batch)
    separate: bool = False                   # gltf: buffer in .bin and textures as image files beside it
    split: bool = False                      # bvh: one file (+ sidecar) per pose
    #: "default" (the character's own weapon, model/weapon_table.py) | "none" | a model name
    #: or weapon-item id (model/weapon.py load_weapon)
    weapon: str = "default"

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise MeteorError(f"unknown format {self.format!r}; expected one of {', '.join(FORMATS)}")
        if self.root_motion not in ROOT_MOTION_MODES:
            raise MeteorError(f"unknown root-motion mode {self.root_motion!r}; expected one of "
                              f"{', '.join(ROOT_MOTION_MODES)}")
        if self.alpha not in ALPHA_MODES:
            raise MeteorError(f"unknown alpha mode {self.alpha!r}; expected one of {', '.join(ALPHA_MODES)}")
        if not isinstance(self.weapon, str) or not self.weapon.strip():
            raise MeteorError(f"weapon must be 'default', 'none' or a weapon name, not {self.weapon!r}")
        if self.scale is not None and not (math.isfinite(self.scale) and MIN_SCALE <= self.scale <= MAX_SCALE):
            raise MeteorError(f"scale must be a number in {MIN_SCALE:g}..{MAX_SCALE:g}, not {self.scale!r}")
        if self.skip_existing and self.force:
            raise MeteorError("skip_existing and force cannot be used together")
        if self.separate and self.format != "gltf":
            raise MeteorError(f"separate files are for the gltf format, not {self.format!r}")
        if self.split and self.format != "bvh":
            raise MeteorError(f"one file per pose (split) is for the bvh format, not {self.format!r}")

    @property
    def resolved_scale(self) -> float:
        from ..spaces import DEFAULT_GLTF_SCALE
        return float(DEFAULT_GLTF_SCALE if self.scale is None else self.scale)


_ITEM = re.compile(r"^\s*(\d+)\s*(?:-\s*(\d+)\s*)?$")


def parse_pose_list(text: str) -> List[int]:
    """``"0,3,10-20"`` -> ``[0, 3, 10, 11, ..., 20]`` (sorted, no duplicates).

    Raises ValueError naming the bad item, so the CLI can say what it did not understand.
    """
    out: set = set()
    items = [s for s in str(text).split(",")]
    if not any(s.strip() for s in items):
        raise ValueError("empty pose list")
    for item in items:
        if not item.strip():
            continue
        m = _ITEM.match(item)
        if not m:
            raise ValueError(f"bad pose list item {item.strip()!r}: expected a pose id like 3 or a range like 10-20")
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) is not None else a
        if b < a:
            raise ValueError(f"bad pose range {item.strip()!r}: {b} is before {a}")
        if b - a + 1 + len(out) > MAX_POSE_IDS:
            raise ValueError(f"pose list names more than {MAX_POSE_IDS} poses")
        out.update(range(a, b + 1))
    return sorted(out)


def select_poses(character: "Character", wanted: Optional[Sequence[int]] = None) -> Tuple[List["Pose"], List[str]]:
    """The poses to export and a warning for each requested pose that cannot be.

    ``wanted`` None means every playable pose.  A requested id that does not exist or whose
    frames are missing is skipped with a warning (``--all`` applies one list to characters
    whose tables differ); the caller decides whether an empty result is an error.
    """
    if character.poses is None:
        return [], [f"character {character.number}: no pose table; exporting the mesh and skeleton only"]
    if wanted is None:
        return character.playable_poses(), []
    by_id = character.poses.by_id()
    chosen: List["Pose"] = []
    warnings: List[str] = []
    missing: List[int] = []
    unplayable: Dict[str, List[int]] = {}     # reason -> pose ids (one warning per reason)
    for pid in sorted(set(int(x) for x in wanted)):
        p = by_id.get(pid)
        if p is None:
            missing.append(pid)
            continue
        why = character.why_not_playable(p)
        if why is not None:
            unplayable.setdefault(why, []).append(pid)
        else:
            chosen.append(p)
    if missing:
        warnings.append(f"character {character.number}: no pose {_ranges(missing)} in the pose table")
    for why, ids in unplayable.items():
        warnings.append(f"character {character.number}: pose {_ranges(ids)} skipped: {why}")
    return chosen, warnings


def _ranges(ids: Sequence[int]) -> str:
    """[1,2,3,7] -> "1-3,7" (short warnings even for thousands of ids)."""
    out, i = [], 0
    ids = sorted(ids)
    while i < len(ids):
        j = i
        while j + 1 < len(ids) and ids[j + 1] == ids[j] + 1:
            j += 1
        out.append(str(ids[i]) if i == j else f"{ids[i]}-{ids[j]}")
        i = j + 1
    return ",".join(out)
