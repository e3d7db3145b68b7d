"""Exporters: glTF 2.0 / GLB and BVH, for one character or a whole game folder.

This package module holds what both exporters share: the export options, the pose
selection (``--poses 0,3,10-20``), the root-motion modes applied to the clips' local
keys, and the pose table (timing, loops, links, attack / combo / trail windows) that
goes into the files' ``extras`` or the BVH sidecar.  Everything here stays in the
native space; the writers convert at the very end through :mod:`meteor_anim.spaces`.

The writers live in :mod:`.gltf`, :mod:`.bvh`; :mod:`.batch` runs them for one or all
characters with atomic, non-clobbering writes.  They are imported lazily so that
``import meteor_anim.outputs`` stays cheap.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..errors import MeteorError
from ..play.root_motion import ROOT_MOTION_MODES, apply_root_motion, root_displacements

__all__ = ["FORMATS", "ROOT_MOTION_MODES", "ALPHA_MODES", "ExportOptions", "ExportClip", "parse_pose_list",
           "select_poses", "prepare_clips", "pose_table", "pose_entry",
           "build_gltf", "export_gltf", "build_bvh", "export_bvh",
           "export_character", "export_folder", "ExportResult", "BatchResult", "output_paths"]

#: output formats and their file extension
FORMATS = {"glb": ".glb", "gltf": ".gltf", "bvh": ".bvh"}
#: how "ALPHA" materials are drawn: alpha test at 0.5 (their alpha is 0 or 255) or blended
ALPHA_MODES = ("mask", "blend")
#: version of the ``extras["meteor_anim"]`` schema written into the files
EXTRAS_VERSION = 1
#: the most poses one --poses list may name (ids are small; this stops "0-999999999")
MAX_POSE_IDS = 100_000

_LAZY = {"build_gltf": "gltf", "export_gltf": "gltf", "build_bvh": "bvh", "export_bvh": "bvh",
         "export_character": "batch", "export_folder": "batch", "ExportResult": "batch",
         "BatchResult": "batch", "output_paths": "batch"}


def __getattr__(name: str) -> Any:
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(name)
    import importlib
    return getattr(importlib.import_module(f"{__name__}.{mod}"), name)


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

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise MeteorError(f"unknown format {self.format!r}; expected one of {', '.join(FORMATS)}")
        if self.root_motion not in ROOT_MOTION_MODES:
            raise MeteorError(f"unknown root-motion mode {self.root_motion!r}; expected one of "
                              f"{', '.join(ROOT_MOTION_MODES)}")
        if self.alpha not in ALPHA_MODES:
            raise MeteorError(f"unknown alpha mode {self.alpha!r}; expected one of {', '.join(ALPHA_MODES)}")
        if self.scale is not None and not (np.isfinite(self.scale) and self.scale > 0):
            raise MeteorError(f"scale must be a positive number, not {self.scale!r}")

    @property
    def resolved_scale(self) -> float:
        from ..spaces import DEFAULT_GLTF_SCALE
        return float(DEFAULT_GLTF_SCALE if self.scale is None else self.scale)


# ---------------------------------------------------------------------------------------
# pose selection
# ---------------------------------------------------------------------------------------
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


def select_poses(character: Any, wanted: Optional[Sequence[int]] = None) -> Tuple[List[Any], List[str]]:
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
    chosen, warnings = [], []
    missing: List[int] = []
    unplayable: List[int] = []
    for pid in sorted(set(int(x) for x in wanted)):
        p = by_id.get(pid)
        if p is None:
            missing.append(pid)
        elif not character.is_playable(p):
            unplayable.append(pid)
        else:
            chosen.append(p)
    if missing:
        warnings.append(f"character {character.number}: no pose {_ranges(missing)} in the pose table")
    if unplayable:
        warnings.append(f"character {character.number}: pose {_ranges(unplayable)} skipped "
                        f"(empty, or frames not found)")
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


# ---------------------------------------------------------------------------------------
# clips with root motion applied
# ---------------------------------------------------------------------------------------
@dataclass(eq=False)
class ExportClip:
    """One pose ready to write: its clip plus local keys after the root-motion mode.

    ``rotations``/``translations`` are (K,N,·) native local keys on ``clip.timeline``.
    :meth:`keys_with_end` adds the one key that makes a sampled animation last as long as
    the game plays the pose (see docs/export.md).
    """

    pose: Any
    clip: Any
    rotations: np.ndarray     # (K,N,4) float32
    translations: np.ndarray  # (K,N,3) float32

    @property
    def timeline(self) -> Any:
        return self.clip.timeline

    @property
    def duration(self) -> float:
        return float(self.clip.timeline.duration)

    def end_key(self) -> int:
        """Key shown at the end of the pose: the loop's first key when the loop runs to the
        last frame (the animation closes the loop), else the last key (held)."""
        tl = self.clip.timeline
        k = tl.num_keys
        if tl.loop is not None and tl.loop[1] == k - 1:
            return int(tl.loop[0])
        return k - 1

    def keys_with_end(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times (K+1,), rotations (K+1,N,4), translations (K+1,N,3)): the keys at their
        start times plus one key at ``duration`` equal to :meth:`end_key`."""
        tl = self.clip.timeline
        e = self.end_key()
        times = np.append(np.asarray(tl.key_times, np.float64), tl.duration)
        rot = np.concatenate([self.rotations, self.rotations[e:e + 1]])
        trans = np.concatenate([self.translations, self.translations[e:e + 1]])
        return times, rot, trans


def prepare_clips(character: Any, poses: Sequence[Any], root_motion: str = "keep",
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


# ---------------------------------------------------------------------------------------
# the pose table written into extras / the BVH sidecar
# ---------------------------------------------------------------------------------------
def _clean(x: Any) -> Any:
    """JSON-safe plain values (numpy scalars, tuples, non-finite floats)."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        f = float(x)
        return f if np.isfinite(f) else None
    if isinstance(x, bytes):
        return x.decode("latin-1")
    return x


def _window(timeline: Any, start_frame: int, first: Optional[int], last: Optional[int]) -> Dict[str, Any]:
    """Frame window -> seconds on the pose's clock (start of ``first`` to end of ``last``),
    clamped into the pose; None when the window lies wholly outside it."""
    out: Dict[str, Any] = {"start_time": None, "end_time": None}
    if timeline is None or first is None:
        return out
    k = timeline.num_keys
    lo = int(first) - start_frame
    hi = (int(last) if last is not None else int(first)) - start_frame
    if hi < 0 or lo > k - 1 or hi < lo:
        return out
    lo, hi = max(lo, 0), min(hi, k - 1)
    out["start_time"] = round(float(timeline.key_times[lo]), 6)
    out["end_time"] = round(float(timeline.key_times[hi] + timeline.durations[hi]), 6)
    return out


def pose_entry(character: Any, pose: Any, animation: Optional[int] = None,
               displacement: Optional[Sequence[float]] = None) -> Dict[str, Any]:
    """The extras record of one pose (schema in docs/export.md): frames, seconds on the
    game's clock, loop, link and every timed window, with times for engines."""
    tl = character.timeline(pose) if pose.start is not None else None
    start = pose.start if pose.start is not None else 0
    loop = None
    if tl is not None and tl.loop is not None:
        a, b = tl.loop
        loop = {"start_frame": start + a, "end_frame": start + b,
                "start_time": round(float(tl.key_times[a]), 6),
                "end_time": round(float(tl.key_times[b] + tl.durations[b]), 6)}
    entry: Dict[str, Any] = {
        "id": pose.id, "name": pose.name, "source": pose.source, "start": pose.start, "end": pose.end,
        "frames": None if tl is None else tl.num_keys,
        "duration": None if tl is None else round(tl.duration, 6),
        "animation": animation, "playable": bool(character.is_playable(pose)),
        "loop": loop, "link": pose.link, "effect_type": pose.effect_type, "effect_id": pose.effect_id,
        "segments": [{"kind": s.kind, "start": s.start, "end": s.end, "speed": s.speed,
                      **_window(tl, start, s.start, s.end)} for s in pose.segments],
        "attacks": [{"bones": list(a.bones), "start": a.start, "end": a.end,
                     **_window(tl, start, a.start, a.end),
                     "attack_type": a.attack_type, "check_friend": a.check_friend,
                     "defense_value": a.defense_value, "defense_move": a.defense_move,
                     "target_value": a.target_value, "target_move": a.target_move,
                     "target_pose": a.target_pose, "target_pose_front": a.target_pose_front,
                     "target_pose_back": a.target_pose_back, "target_pose_left": a.target_pose_left,
                     "target_pose_right": a.target_pose_right, **({"extra": dict(a.extra)} if a.extra else {})}
                    for a in pose.attacks],
        "next_poses": [{"start": n.start, "end": n.end, "time": n.time, **_window(tl, start, n.start, n.end),
                        **({"extra": dict(n.extra)} if n.extra else {})} for n in pose.next_poses],
        "drags": [{"start": d.start, "end": d.end, "time": d.time,
                   "color": None if d.color is None else list(d.color), **_window(tl, start, d.start, d.end),
                   **({"extra": dict(d.extra)} if d.extra else {})} for d in pose.drags],
    }
    if pose.extra:
        entry["extra"] = dict(pose.extra)
    if displacement is not None:
        entry["root_displacement"] = [round(float(v), 6) for v in displacement]
    return entry   # plain values already (the .pos reader gives ints, floats, strings)


def pose_table(character: Any, animations: Mapping[int, int], *, fmt: str, scale: float, root_motion: str,
               displacements: Optional[Mapping[int, Sequence[float]]] = None) -> Dict[str, Any]:
    """The file-level table: every pose of the ``.pos`` (exported or not), with the index
    of its animation (glTF) or clip (BVH) when it was exported."""
    sk = character.skeleton
    rm = sk.root_motion_node
    disp = displacements or {}
    poses = [pose_entry(character, p, animations.get(p.id), disp.get(p.id)) for p in (character.poses or [])]
    fps = None
    for src in sorted(character.sources):
        amb = character.sources[src]
        if amb is not None:
            fps = amb.fps
            break
    head = _clean({
        "schema": "meteor-anim pose table", "version": EXTRAS_VERSION, "format": fmt,
        "character": character.number, "fps": fps, "space": "gltf", "up": "+Y", "units": "metres",
        "scale": scale, "root_motion": root_motion,
        "root_motion_node": None if rm is None else sk.names[rm],
        "exported": len(animations)})
    head["poses"] = poses
    return head
