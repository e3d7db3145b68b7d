"""One animation of a BVH or glTF file as plain arrays: the source rig and its local
pose at every frame of the ``.amb`` clock (``j / fps``), still in the file's own space.

This is where the file's own markers are read: the export's ``extras.meteor_anim``
(glTF) or sidecar ``NAME.bvh.json`` (BVH) give the scale, the pose's duration and its
loop; without them a glTF is glTF's metres and a BVH's unit is found from its rig.  When
the marker's pose table is carried (:mod:`.table`), the animation is sampled at the
pose's own key times, so the frames are the pose's frames again, one per key.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np

from ..errors import FormatError, MeteorError
from .table import CarriedPose, read_entry, table_version

__all__ = ["SourceMotion", "SampledRig", "read_source", "MAX_SECONDS", "MAX_IMPORT_FRAMES", "ANIM_EXTENSIONS"]

#: Longest animation imported (the game's longest move lasts a few seconds; a whole
#: motion-capture session is not a move).
MAX_SECONDS = 600.0
#: Most frames one import may write (MAX_SECONDS at 60 fps).
MAX_IMPORT_FRAMES = 36_000
#: Most joint-frames (frames x joints) sampled or read in one import: bounds the working
#: memory (~200 bytes each) whatever the file says (a 4,096-joint rig at 36,000 frames
#: would need 30 GB).  Real moves: 36 nodes x a few hundred frames.
MAX_JOINT_FRAMES = 2_000_000
ANIM_EXTENSIONS = (".glb", ".gltf", ".bvh")
#: key times closer than this to a frame time count as on it (float32 times in glTF)
_TIME_EPS = 1e-4


@dataclass(eq=False)
class SourceMotion:
    """The rig of one animation (joints parents first) and its local poses at ``times``.

    Rotations ``w x y z`` and positions are in :attr:`space` (``"gltf"``: Y up) and in
    the file's length unit; :attr:`unit_scale` says how many of those units make a game
    unit when the file says so (None: not known from the file)."""

    path: str
    format: str                     # "bvh" | "gltf"
    animation: str                  # name of the animation read
    names: List[str]
    parents: np.ndarray             # (J,) parents[j] < j
    rest_rot: np.ndarray            # (J,4)
    rest_pos: np.ndarray            # (J,3)
    rest_scale: np.ndarray          # (J,) uniform scale of each joint's local transform
    times: np.ndarray               # (F,) seconds from the animation's start
    rot: np.ndarray                 # (F,J,4)
    pos: np.ndarray                 # (F,J,3)
    scale: np.ndarray               # (F,J)
    moves: np.ndarray               # (J,) bool: translation animated
    preferred: np.ndarray           # (J,) bool: joints of a skin (win name clashes)
    rest_is_zero: bool              # BVH: the all-zero-channel pose is the rig's rest
    unit_scale: Optional[float] = None
    #: the rig's height at rest along the file's up axis (BVH: end sites included), file units
    rest_height: Optional[float] = None
    marker: Optional[Dict[str, Any]] = None     # the export's pose entry for this animation
    root_motion_mode: Optional[str] = None      # the export's --root-motion, from its markers
    space: str = "gltf"
    warnings: List[str] = field(default_factory=list)
    #: version of the export's pose table the marker comes from (None: no marker)
    table_version: Optional[int] = None
    #: the marker's pose, checked, when it is carried: then ``times`` are its keys' times
    carried: Optional[CarriedPose] = None
    #: the file holding the marker (the BVH's sidecar) and the marker's place in it
    marker_file: Optional[str] = None
    marker_where: Optional[str] = None

    @property
    def num_frames(self) -> int:
        return int(len(self.times))


def _frame_count(duration: float, fps: float, closed: bool, path: str, rate: Optional[float] = None,
                 warns: Optional[List[str]] = None) -> int:
    """Frames on the ``1/fps`` grid.  ``closed``: the last key is a pose of its own (frames
    up to and including it); else the animation lasts ``duration`` (frames before it).

    A closed animation whose last key falls between two frames of the grid (its keys are
    ``rate`` per second, another rate: a Blender scene at 24 fps; 0: unknown; None: the
    duration is a recorded one, not the last key's) gets the frame after it
    too, holding the last key, so no part of it is dropped (89/30 s at 24 fps ends at
    71/24 = 2.958 s: 90 frames, not 89), and ``warns`` says it was resampled."""
    if not (math.isfinite(duration) and duration >= 0):
        raise FormatError(f"animation duration {duration!r} is not a number of seconds", path)
    if duration > MAX_SECONDS:
        raise MeteorError(f"{path}: the animation lasts {duration:.1f} s; at most {MAX_SECONDS:g} s are imported")
    n = int(math.floor(duration * fps + _TIME_EPS)) + 1 if closed else max(1, int(math.ceil(duration * fps - _TIME_EPS)))
    if closed and rate is not None:       # the duration is the file's last key, not a recorded one
        up = int(math.ceil(duration * fps - _TIME_EPS)) + 1
        if up > n:
            if warns is not None:
                at = f"its keys are {rate:g} per second" if rate > 0 else "its keys are off the grid"
                warns.append(f"{path}: the last key ({duration:.4f} s) falls between two frames at {fps:g} fps "
                             f"({at}): resampled to {fps:g} fps, {up} frames, the last holding the last key")
            n = up
    if n > MAX_IMPORT_FRAMES:
        raise MeteorError(f"{path}: {n} frames at {fps:g} fps; at most {MAX_IMPORT_FRAMES} are imported")
    return n


def _key_rate(times: List[np.ndarray]) -> Optional[float]:
    """Keys per second of the most-keyed channel (the median step), None with < 3 keys."""
    best = max(times, key=len, default=None)
    if best is None or len(best) < 3:
        return None
    step = float(np.median(np.diff(best)))
    return 1.0 / step if step > 0 else None


def _check_work(frames: int, joints: int, path: str) -> None:
    if frames * joints > MAX_JOINT_FRAMES:
        raise MeteorError(f"{path}: {frames} frames x {joints} joints is more than the {MAX_JOINT_FRAMES} "
                          "joint-frames one import handles")


def _topological(parents: np.ndarray) -> np.ndarray:
    """Node order with every parent before its children (depth first, file order)."""
    n = len(parents)
    kids: List[List[int]] = [[] for _ in range(n)]
    roots: List[int] = []
    for i, p in enumerate(parents.tolist()):
        (roots if p < 0 else kids[p]).append(i)
    order: List[int] = []
    stack = list(reversed(roots))
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(kids[i]))
    return np.asarray(order, np.int64)


def _pick(items: List[Tuple[str, Any]], wanted: Union[None, int, str], path: str, kind: str) -> int:
    """Index of the wanted animation: an exact name first, then the first word of one name
    (the export names animations ``"{pose id} {name}"``), then a whole-number index."""
    if wanted is None:
        if not items:
            raise MeteorError(f"{path}: has no animation")
        return 0
    listing = ", ".join(f"{i} {n!r}" for i, (n, _) in enumerate(items[:12])) + (" ..." if len(items) > 12 else "")
    s = str(wanted)
    for i, (n, _) in enumerate(items):
        if n == s:
            return i
    first = [i for i, (n, _) in enumerate(items) if n.split(" ", 1)[0] == s]
    if len(first) == 1:
        return first[0]
    if isinstance(wanted, int) or s.strip().isdigit():
        k = int(s)
        if 0 <= k < len(items):
            return k
        raise MeteorError(f"{path}: no {kind} {k} (it has {len(items)}: {listing})")
    raise MeteorError(f"{path}: no {kind} named {s!r} (it has {len(items)}: {listing})")


# ---------------------------------------------------------------------------------------
# glTF
# ---------------------------------------------------------------------------------------
def _gltf_source(data: bytes, path: Path, fps: float, animation: Union[None, int, str],
                 carry: bool = True) -> SourceMotion:
    from . import gltf as G
    def select(names: List[str]) -> List[int]:
        if not names:
            raise MeteorError(f"{path}: has no animation")
        return [_pick([(nm, None) for nm in names], animation, str(path), "animation")]
    scene = G.parse(data, str(path), base_dir=path.parent, select=select)
    an = scene.animations[0]
    if not an.channels:
        raise MeteorError(f"{path}: animation {an.name!r} has no translation or rotation channels")
    table = scene.marker()
    entry = an.extras.get(G.MARKER) if isinstance(an.extras.get(G.MARKER), dict) else None
    where = f"animations[{an.index}].extras.{G.MARKER}"
    if entry is None and table is not None:
        # the scene's table (Blender keeps scene extras, not animation ones): its entry only
        # when it names this animation, since a re-export renumbers and renames animations
        poses: List[Any] = table["poses"] if isinstance(table.get("poses"), list) else []
        at = next((k for k, e in enumerate(poses) if isinstance(e, dict) and e.get("animation") == an.index
                   and an.name == " ".join(str(v) for v in (e.get("id"), e.get("name")) if v not in (None, ""))),
                  None)
        if at is not None:
            entry, where = poses[at], f"extras.{G.MARKER}.poses[{at}]"
    unit = _marker_scale(table)
    start = an.start
    version = None if entry is None else table_version(table, str(path), f"extras.{G.MARKER}")
    warns = list(scene.warnings)
    carried = _carried(entry, version, table, fps, carry, str(path), where, an.end - start, None, warns)
    if carried is not None:
        times = carried.key_times
    else:
        dur = _marker_duration(entry)
        # version 2: the export's last key is a pose of its own, at the key time of End;
        # version 1 held End one frame (a closing key at the duration, not a frame of its own)
        n = _frame_count(an.end - start if dur is None else dur, fps, version != 1 or dur is None, str(path),
                         (_key_rate([c.times for c in an.channels]) or 0.0) if dur is None else None, warns)
        times = np.arange(n, dtype=np.float64) / fps
    _check_work(len(times), scene.num_nodes, str(path))
    rot, tr, sc, moves = G.sample_locals(scene, an, (start + times).tolist())
    order = _topological(scene.parents)
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    parents = np.where(scene.parents[order] < 0, -1, inv[np.maximum(scene.parents[order], 0)])
    uni, bad = _uniform(sc[:, order])
    rest_uni, rest_bad = _uniform(scene.scales[order][None])
    for j in sorted(set(np.nonzero(bad | rest_bad[0])[0].tolist()))[:5]:
        warns.append(f"{path}: node {scene.names[order[j]]!r} is scaled unevenly; its mean scale is used")
    return SourceMotion(str(path), "gltf", an.name, [scene.names[i] for i in order], parents,
                        scene.rotations[order], scene.translations[order], rest_uni[0], times,
                        rot[:, order], tr[:, order], uni, moves[order], scene.joints[order], False,
                        unit_scale=unit, marker=entry, root_motion_mode=_marker_mode(table), space="gltf",
                        warnings=warns, table_version=version, carried=carried, marker_file=str(path),
                        marker_where=where)


def _carried(entry: Optional[Dict[str, Any]], version: Optional[int], table: Optional[Dict[str, Any]], fps: float,
             carry: bool, path: str, where: str, length: Optional[float], clip_frames: Optional[Tuple[int, float]],
             warns: List[str]) -> Optional[CarriedPose]:
    """The marker's pose, checked (bad extras are errors), when its table can be carried:
    the file's table is at the ``.amb``'s fps and the animation still lasts what the entry
    says (``length`` s for glTF; ``clip_frames`` = (BVH frames, frame time) for a BVH clip).
    Otherwise None, with a warning saying why (the frames are then sampled every 1/fps)."""
    if entry is None or version is None or not carry:
        return None
    tfps = table.get("fps") if isinstance(table, dict) else None
    if isinstance(tfps, bool) or not isinstance(tfps, (int, float)) or not (math.isfinite(tfps) and 0 < tfps <= 1000):
        warns.append(f"{path}: {where}: the pose table gives no frame rate; its timing is not carried")
        return None
    ids = None
    if isinstance(table, dict) and isinstance(table.get("poses"), list):
        ids = {e["id"] for e in table["poses"] if isinstance(e, dict) and isinstance(e.get("id"), int)
               and not isinstance(e.get("id"), bool)}
    c = read_entry(entry, version=version, fps=float(tfps), path=path, where=where, pose_ids=ids,
                   max_frames=MAX_IMPORT_FRAMES)
    if c.duration > MAX_SECONDS:
        raise MeteorError(f"{path}: the animation lasts {c.duration:.1f} s; at most {MAX_SECONDS:g} s are imported")
    if abs(float(tfps) - float(fps)) > 1e-9:
        warns.append(f"{path}: the pose table is at {tfps:g} fps and the .amb at {fps:g}: its frame numbers do not "
                     "carry over; the animation is resampled (only the name and the loop's seconds are kept)")
        return None
    if length is not None and abs(length - c.duration) > 1e-3:
        warns.append(f"{path}: the animation lasts {length:.4f} s, its entry {where} says {c.duration:.4f} s "
                     "(edited after export?): its timing is not carried, the animation is resampled")
        return None
    if clip_frames is not None:
        count, ft = clip_frames
        x = c.duration / ft
        want = int(math.floor(x + 1e-3)) + 1 if version >= 2 else max(1, int(math.ceil(x - 1e-3)))
        if count != want:
            warns.append(f"{path}: the clip has {count} frames, its entry {where} lasts {c.duration:.4f} s "
                         f"({want} frames): its timing is not carried, the clip is resampled")
            return None
    return c


def _uniform(s: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(mean scale (..., J), uneven (J,) bool) of (..., J, 3) scales."""
    m = s.mean(axis=-1)
    uneven = (np.abs(s - m[..., None]).max(axis=-1) > 1e-4 * np.abs(m).clip(1e-12)).reshape(-1, s.shape[-2])
    return m, uneven.any(axis=0)


def _marker_scale(table: Optional[Dict[str, Any]]) -> Optional[float]:
    if not isinstance(table, dict):
        return None
    s = table.get("scale")
    if isinstance(s, (int, float)) and not isinstance(s, bool) and math.isfinite(s) and s > 0:
        return float(s)
    return None


def _marker_mode(table: Optional[Dict[str, Any]]) -> Optional[str]:
    m = table.get("root_motion") if isinstance(table, dict) else None
    return m if isinstance(m, str) else None


def _marker_duration(entry: Optional[Dict[str, Any]]) -> Optional[float]:
    d = entry.get("duration") if isinstance(entry, dict) else None
    if isinstance(d, (int, float)) and not isinstance(d, bool) and math.isfinite(d) and d > 0:
        return float(d)
    return None


# ---------------------------------------------------------------------------------------
# BVH
# ---------------------------------------------------------------------------------------
def sidecar_of(path: Path) -> Path:
    """``move.bvh`` -> ``move.bvh.json`` (the export's sidecar)."""
    return path.with_name(path.name + ".json")


def _bvh_sidecar(path: Path, warns: List[str]) -> Optional[Dict[str, Any]]:
    side = sidecar_of(path)
    if not side.is_file():
        return None
    try:
        if side.stat().st_size > 64 << 20:
            raise ValueError("larger than 64 MB")
        doc = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as e:
        warns.append(f"{side}: not read ({str(e)[:80]}); importing the BVH without it")
        return None
    if not isinstance(doc, dict) or not isinstance(doc.get("pose_table"), dict) or \
            doc["pose_table"].get("schema") != "meteor-anim pose table":
        warns.append(f"{side}: not a meteor-anim sidecar; ignored")
        return None
    return doc


def _bvh_source(data: bytes, path: Path, fps: float, animation: Union[None, int, str],
                carry: bool = True) -> SourceMotion:
    from . import bvh as B
    bv = B.parse(data, str(path))
    warns: List[str] = []
    side = _bvh_sidecar(path, warns)
    if bv.num_frames == 0:
        raise MeteorError(f"{path}: the motion has no frames")
    first, count, entry, unit, table, where = 0, bv.num_frames, None, None, None, "pose_table"
    clips = side.get("clips") if side else None
    if side is not None and isinstance(clips, list) and clips:
        items = [(" ".join(str(v) for v in (c.get("id"), c.get("name")) if v not in (None, "")), c)
                 for c in clips if isinstance(c, dict)]
        names = [(n, c) for n, c in items]
        c = names[_pick(names, animation, str(path), "clip")][1]
        try:
            first, count = int(c["first_frame"]), int(c["frames"])
        except (KeyError, TypeError, ValueError):
            raise FormatError("clip without first_frame/frames", str(sidecar_of(path))) from None
        if not (0 <= first and count >= 1 and first + count <= bv.num_frames):
            raise FormatError(f"clip frames {first}+{count} are outside the BVH's {bv.num_frames}",
                              str(sidecar_of(path)))
        table = side["pose_table"]
        unit = _marker_scale(table)
        poses: List[Any] = table["poses"] if isinstance(table.get("poses"), list) else []
        at = next((k for k, e in enumerate(poses) if isinstance(e, dict) and e.get("id") == c.get("id")), None)
        if at is not None:
            entry, where = poses[at], f"pose_table.poses[{at}]"
        animation_name = items[[i for i, (_, cc) in enumerate(items) if cc is c][0]][0]
    else:
        if animation is not None and str(animation) not in ("0", path.stem):
            raise MeteorError(f"{path}: a BVH holds one animation (0 {path.stem!r}); no animation {animation!r}")
        animation_name = path.stem
    ft = bv.frame_time
    side_path = str(sidecar_of(path))
    version = None if entry is None else table_version(table, side_path, "pose_table")
    carried = _carried(entry, version, table, fps, carry, side_path, where, None, (count, ft), warns)
    if carried is not None:
        times = carried.key_times        # the pose's keys, on the clip's frames (1/30 s apart)
    else:
        n = _frame_count((count - 1) * ft, fps, True, str(path),   # frames up to and including the last
                         1.0 / ft if ft > 0 else None, warns)
        times = np.arange(n, dtype=np.float64) / fps
    n = len(times)
    _check_work(max(n, count), bv.num_joints, str(path))
    rot_f, pos_f = bv.local_transforms(first, count)
    # resample: frame k of the clip is shown at k * ft
    x = np.clip(times / ft, 0, count - 1)
    k = np.minimum(np.floor(x + _TIME_EPS).astype(np.int64), count - 1)
    u = np.where(np.abs(x - k) <= _TIME_EPS, 0.0, x - k)
    k2 = np.minimum(k + 1, count - 1)
    from ..runtime import quat
    rot = np.asarray(quat.slerp(rot_f[k], rot_f[k2], np.broadcast_to(u[:, None], (n, bv.num_joints))), np.float64)
    pos = pos_f[k] + u[:, None, None] * (pos_f[k2] - pos_f[k])
    moves = np.array([any(c.endswith("position") for c in ch) for ch in bv.channels])
    j = bv.num_joints
    rest_rot = np.tile(np.array([1.0, 0, 0, 0]), (j, 1))
    rest_pos, height = _grounded_rest(bv, moves)
    return SourceMotion(str(path), "bvh", animation_name, list(bv.names), bv.parents.copy(), rest_rot,
                        rest_pos, np.ones(j), times, rot, pos, np.ones((n, j)), moves, np.ones(j, bool),
                        True, unit_scale=unit, rest_height=height, marker=entry,
                        root_motion_mode=_marker_mode(side.get("pose_table") if side else None), space="gltf",
                        warnings=warns, table_version=version, carried=carried, marker_file=side_path,
                        marker_where=where)


def _grounded_rest(bv: Any, moves: np.ndarray) -> Tuple[np.ndarray, float]:
    """(rest translations, rest height along Y) of a BVH rig in its zero pose.  A root
    whose position is a channel stands on the floor at rest: its height is how far the
    rig's lowest point (joints and End Sites) hangs below it, so a frame that puts the
    hips at that height is the rest height, lower is a crouch."""
    rest = bv.offsets.copy()
    world = np.zeros_like(rest)
    for k, p in enumerate(bv.parents.tolist()):
        world[k] = rest[k] if p < 0 else world[p] + rest[k]
    pts = [world] + [(world[k] + e)[None] for k, e in enumerate(bv.end_sites) if e is not None]
    allp = np.concatenate(pts)
    for r in np.nonzero((bv.parents < 0) & moves)[0].tolist():
        below = [world[k, 1] for k in range(len(world)) if _root_of(bv.parents, k) == r]
        below += [world[k, 1] + e[1] for k, e in enumerate(bv.end_sites)
                  if e is not None and _root_of(bv.parents, k) == r]
        rest[r, 1] = world[r, 1] - min(below)
    return rest, float(np.ptp(allp[:, 1]))


def _root_of(parents: np.ndarray, k: int) -> int:
    while parents[k] >= 0:
        k = int(parents[k])
    return k


# ---------------------------------------------------------------------------------------
# a rig that samples itself (the Blender add-on's armature)
# ---------------------------------------------------------------------------------------
@dataclass(eq=False)
class SampledRig:
    """An animation that is not a file: a rig (the skeleton's nodes, native space, game
    units) and a function giving its local pose at any times, e.g. an action of the
    Blender add-on's armature evaluated by Blender.  ``rate``: the frames per second it was
    made at (the scene's); another rate than the ``.amb``'s is resampled with a warning.
    ``marker``/``table``: the pose entry and table it carries (the add-on keeps them on the
    action as custom properties), read like an export's."""

    path: str                       # what messages call it ("Blender action '20 walk'")
    animation: str
    names: List[str]
    parents: np.ndarray
    rest_rot: np.ndarray            # (J,4) native
    rest_pos: np.ndarray            # (J,3) native, game units
    duration: float                 # seconds from the first key to the last
    rate: float
    sample: Callable[[np.ndarray], Tuple[np.ndarray, np.ndarray]]   # times (F,) -> (F,J,4), (F,J,3)
    marker: Optional[Dict[str, Any]] = None
    table: Optional[Dict[str, Any]] = None


def _sampled_source(rig: SampledRig, fps: float, carry: bool) -> SourceMotion:
    warns: List[str] = []
    entry = rig.marker if isinstance(rig.marker, dict) else None
    where = f"{rig.animation}: {MARKER_PROPERTY}"
    version = None if entry is None else table_version(rig.table, rig.path, where)
    if not (math.isfinite(rig.rate) and rig.rate > 0):
        raise MeteorError(f"{rig.path}: frame rate {rig.rate!r} is not a number of frames per second")
    if abs(rig.rate - fps) > 1e-6 * fps:
        warns.append(f"{rig.path}: the scene is at {rig.rate:g} fps, the game's clock at {fps:g}: "
                     f"resampled to {fps:g} fps (no frame dropped)")
    carried = _carried(entry, version, rig.table, fps, carry, rig.path, where, rig.duration, None, warns)
    if carried is not None:
        times = np.asarray(carried.key_times, np.float64)
    else:
        n = _frame_count(rig.duration, fps, True, rig.path, rig.rate, None)
        times = np.arange(n, dtype=np.float64) / fps
    j = len(rig.names)
    _check_work(len(times), j, rig.path)
    rot, pos = rig.sample(np.minimum(times, rig.duration))
    rot, pos = np.asarray(rot, np.float64), np.asarray(pos, np.float64)
    if rot.shape != (len(times), j, 4) or pos.shape != (len(times), j, 3):
        raise MeteorError(f"{rig.path}: sampled {rot.shape}/{pos.shape}, expected ({len(times)}, {j}, 4/3)")
    ok = np.isfinite(rot).all(axis=(1, 2)) & np.isfinite(pos).all(axis=(1, 2))
    if not ok.all():
        raise MeteorError(f"{rig.path}: the pose at {times[int(np.argmin(ok))]:.4f} s is not finite")
    return SourceMotion(rig.path, "blender", rig.animation, list(rig.names), np.asarray(rig.parents, np.int64),
                        np.asarray(rig.rest_rot, np.float64), np.asarray(rig.rest_pos, np.float64), np.ones(j),
                        times, rot, pos, np.ones((len(times), j)), np.ones(j, bool), np.ones(j, bool), False,
                        unit_scale=1.0, marker=entry, space="native", warnings=warns, table_version=version,
                        carried=carried, marker_file=rig.path, marker_where=where)


#: the custom property of a Blender action that holds its pose entry (JSON)
MARKER_PROPERTY = "meteor_anim_pose"


def read_source(path: Union[str, "os.PathLike[str]", SampledRig], fps: float,
                animation: Union[None, int, str] = None, carry: bool = True) -> SourceMotion:
    """The chosen animation of a ``.glb``/``.gltf``/``.bvh`` file sampled at ``j / fps``, or,
    when ``carry`` and the file is this project's export at that fps, at its pose's keys.
    A :class:`SampledRig` is sampled the same way."""
    if isinstance(path, SampledRig):
        return _sampled_source(path, fps, carry)
    from ..formats import read_bytes
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in ANIM_EXTENSIONS:
        raise MeteorError(f"{p}: unknown animation format {ext or '(none)'!r}; expected one of "
                          f"{', '.join(ANIM_EXTENSIONS)}")
    if ext == ".bvh":
        from .bvh import MAX_BVH_BYTES
        return _bvh_source(read_bytes(p, MAX_BVH_BYTES), p, fps, animation, carry)
    from .gltf import MAX_GLTF_BYTES
    return _gltf_source(read_bytes(p, MAX_GLTF_BYTES), p, fps, animation, carry)
