"""Import an animation from glTF/GLB or BVH into the game's ``.amb`` frames and a ``.pos`` pose.

:func:`import_animation` does the work in memory (frames and a Pose);
:func:`import_files` is what ``meteor-anim import-anim`` runs: it reads the inputs,
numbers the frames after an existing ``.amb`` when asked, and writes the ``.amb`` and the
``.pos`` atomically, both or neither, after every check has passed.

``--append-to`` keeps every byte of the existing file: the output is the existing file
with its header's frame count (bytes 13-16, little-endian int32) raised by the number
of new frames, and the new records after its last byte.  Those four bytes are the only
ones that change; they must, or the game would stop reading at the old count.
"""
from __future__ import annotations

import math
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Union

import numpy as np

from ..formats import amb as amb_mod
from ..formats.amb import AmbFile
from ..formats.bnc import BncFile
from ..errors import FormatError, MeteorError, OutputError
from ..formats.pos import Pose, PosFile
from ..model.clip import SOURCE_OWN, SOURCE_SHARED
from ..model.skeleton import Skeleton
from .retarget import BoneMapArg, map_joints, retarget
from .source import SampledRig, read_source
from .table import carry as carry_table

__all__ = ["ImportedAnimation", "import_animation", "import_files", "dummy_tags", "DEFAULT_FPS",
           "FRAME_COUNT_OFFSET"]

DEFAULT_FPS = 30
#: where the .amb header keeps the frame count (int32 little-endian, bytes 13..16)
FRAME_COUNT_OFFSET = 13
SHARED_NAME = "character.amb"

SkeletonArg = Union[Skeleton, BncFile, str, "os.PathLike[str]"]


@dataclass(eq=False)
class ImportedAnimation:
    """The new frames (an AmbFile holding only them, numbered from ``pose.start``), the
    pose that plays them, and what the import did."""

    frames: AmbFile
    pose: Pose
    animation: str
    format: str
    mode: str                     # "local" | "rest" (see meteor_anim.inputs.retarget)
    unit_scale: float             # source length units per game unit
    root_motion: bool
    mapped: Dict[str, str]        # skeleton node -> source joint
    unmapped: List[str]           # skeleton nodes left at their rest pose
    unused: List[str]             # source joints that move nothing
    warnings: List[str] = field(default_factory=list)
    #: fields of the pose taken from the file's pose table (export markers), e.g. "loop", "attacks"
    carried: List[str] = field(default_factory=list)
    #: new frame number - the file's frame number, when the table's frames were carried
    frame_offset: Optional[int] = None
    #: version of the export's pose table read (None: the file has no markers)
    table_version: Optional[int] = None

    @property
    def num_frames(self) -> int:
        return self.frames.num_frames

    def summary(self) -> Dict[str, Any]:
        p = self.pose
        return {"pose": p.id, "name": p.name, "source": p.source, "start": p.start, "end": p.end,
                "loop": None if p.loop_start is None else [p.loop_start, p.loop_end],
                "frames": self.num_frames, "fps": self.frames.fps, "animation": self.animation,
                "format": self.format, "mode": self.mode, "scale": self.unit_scale,
                "root_motion": self.root_motion, "mapped": len(self.mapped), "unmapped": list(self.unmapped),
                "unused": list(self.unused), "warnings": list(self.warnings), "carried": list(self.carried),
                "frame_offset": self.frame_offset, "table_version": self.table_version}


def _skeleton(arg: SkeletonArg) -> Skeleton:
    if isinstance(arg, Skeleton):
        return arg
    if isinstance(arg, BncFile):
        return Skeleton.from_bnc(arg)
    from .. import formats
    p = Path(arg)
    if p.suffix.lower() != ".bnc":
        raise MeteorError(f"{p}: the skeleton must be a .bnc file")
    return Skeleton.from_bnc(formats.read(p))


def dummy_tags(skeleton: Skeleton) -> np.ndarray:
    """(D,) ``S5`` parent tags of the dummies as the ``.amb`` records hold them: ``b13``
    (bone 13 of the .bnc), ``d3`` (dummy 3) or ``NULL``."""
    b = skeleton.num_bones
    out = []
    for node in skeleton.dummy_nodes.tolist():
        p = int(skeleton.parents[node])
        if p < 0:
            out.append(b"NULL")
        else:
            fi = int(skeleton.file_index[p])
            out.append((f"b{fi}" if fi < b else f"d{fi - b}").encode("ascii"))
    return np.array(out, dtype="S5") if out else np.zeros(0, "S5")


def _records(skeleton: Skeleton, rot: np.ndarray, pos: np.ndarray, fps: int, first: int,
             tags: Optional[np.ndarray] = None) -> AmbFile:
    f = len(rot)
    bn, dn = skeleton.bone_nodes, skeleton.dummy_nodes
    root = pos[:, bn[0]] if len(bn) else np.zeros((f, 3))
    return AmbFile.from_arrays(fps=fps, frame_numbers=np.arange(first, first + f), root_positions=root,
                               rotations=rot[:, bn], dummy_parents=dummy_tags(skeleton) if tags is None else tags,
                               dummy_positions=pos[:, dn], dummy_rotations=rot[:, dn])


#: longest pose name written, bytes in its codec (the game's are under 70; the .pos
#: reader's line limit is 64 KB, and a 70,000-character name was refused by the read-back
#: check with an error naming the user's table)
MAX_NAME_BYTES = 255


def _check_name(name: Optional[str], codec: str) -> Optional[str]:
    from ..errors import excerpt
    if name is None:
        return None
    name = str(name).strip()
    if not name:
        return None
    if any(ord(c) < 32 or c in "{}" for c in name):
        raise MeteorError(f"pose name {excerpt(name)}: no control characters or braces")
    probe = Pose(0, name=name, name_codec=codec)
    try:
        written = probe.written_name()
    except ValueError as e:
        raise MeteorError(str(e)) from None
    if written is not None and len(written) > MAX_NAME_BYTES:
        raise MeteorError(f"pose name {excerpt(name)}: {len(written)} bytes in {codec}; a name may have at most "
                          f"{MAX_NAME_BYTES}")
    return name


def _fps(fps: Any) -> int:
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not 1 <= int(fps) <= amb_mod.MAX_FPS:
        raise MeteorError(f"fps must be a whole number in 1..{amb_mod.MAX_FPS}, not {fps!r}")
    return int(fps)


AnimationArg = Union[str, "os.PathLike[str]", SampledRig]


def import_animation(skeleton: SkeletonArg, animation_file: AnimationArg, *,
                     animation: Union[None, int, str] = None, bone_map: BoneMapArg = None,
                     fps: int = DEFAULT_FPS, first_frame: int = 1, pose_id: int = 0, name: Optional[str] = None,
                     source: int = SOURCE_OWN, name_codec: str = "big5",
                     dummy_parents: Optional[np.ndarray] = None, carry: bool = True) -> ImportedAnimation:
    """Frames for ``skeleton`` from one animation of a ``.glb``/``.gltf``/``.bvh`` file,
    sampled every ``1/fps`` s and numbered from ``first_frame``, and the Pose ``pose_id``
    (``source``, Start/End on those numbers, the loop when the file's markers have one).

    When the file is this project's export (its markers are present) at this fps and
    ``carry`` is set, the pose's timing table is carried instead: the frames are sampled at
    the pose's own keys (one per frame of the original) and the loop, segments, attack,
    NextPose and Drag windows, link and effect are the original's moved by the same frame
    offset (:mod:`meteor_anim.inputs.table`); :attr:`ImportedAnimation.carried` lists them.

    ``animation``: a name, or an index (default the first); ``bone_map``: JSON path or
    mapping ``{source joint: skeleton node or None}``; ``name``: the pose name (default:
    the export's pose name when the file is one, else the animation's name);
    ``dummy_parents``: the (D,) tags to write (default: from the skeleton)."""
    sk = _skeleton(skeleton)
    fps = _fps(fps)
    if not 0 <= int(first_frame) <= (1 << 31) - 1 - amb_mod.MAX_FPS * 600:
        raise MeteorError(f"first frame {first_frame} is out of range")
    src = read_source(animation_file, fps, animation, carry=carry)
    jm = map_joints(sk, src, bone_map)
    rt = retarget(sk, src, jm)
    frames = _records(sk, rt.rotations, rt.translations, fps, int(first_frame), dummy_parents)
    amb_mod.check_values(frames, str(animation_file))
    n = frames.num_frames
    start, end = int(first_frame), int(first_frame) + n - 1
    entry = src.marker if isinstance(src.marker, dict) else None
    carried: List[str] = []
    if name is None:
        name = (entry.get("name") if isinstance(entry.get("name"), str) else None) if entry is not None \
            else src.animation
        if entry is not None and name is not None:
            carried.append("name")
    try:
        pname = _check_name(name, name_codec)
    except MeteorError as e:
        if "name" not in carried:
            raise
        raise FormatError(f"{src.marker_where}.name: {e}", src.marker_file) from None
    codec = name_codec if pname is not None else None
    warns = src.warnings + jm.warnings + rt.warnings
    offset = None
    if src.carried is not None:
        pose, offset, more = carry_table(src.carried, pose_id=int(pose_id), first_frame=start, name=pname,
                                         name_codec=codec, source=int(source))
        assert pose.end == end, (pose.end, end)
        carried += src.carried.fields
        warns += more
    else:
        loop = _loop(entry, fps, start, end, src.table_version)
        if loop is not None:
            carried.append("loop")
        pose = Pose(int(pose_id), name=pname, name_codec=codec, source=int(source), start=start, end=end,
                    loop_start=None if loop is None else loop[0], loop_end=None if loop is None else loop[1])
    return ImportedAnimation(frames, pose, src.animation, src.format, rt.mode, rt.unit_scale, rt.root_motion,
                             jm.pairs(sk, src), jm.unmapped, jm.unused, warns, carried, offset, src.table_version)


def _loop(entry: Optional[Dict[str, Any]], fps: int, start: int, end: int,
          version: Optional[int] = None) -> Optional[tuple]:
    """The pose's loop from the export's entry (seconds -> the new frame numbers).  Its
    ``end_time`` is t(LoopEnd) in pose tables of version 2, the end of frame LoopEnd (one
    frame later) in version 1."""
    lp = entry.get("loop") if entry is not None else None
    if not isinstance(lp, dict):
        return None
    a, b = lp.get("start_time"), lp.get("end_time")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (a, b)):
        return None
    held = 1 if version == 1 else 0
    ls = min(max(start + int(round(float(a) * fps)), start), end)          # type: ignore[arg-type]
    le = min(max(start + int(round(float(b) * fps)) - held, ls), end)      # type: ignore[arg-type]
    return ls, le


# ---------------------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------------------
def _table_codec(table: PosFile) -> str:
    """The codec most of the table's names use (Big5 when none says)."""
    big5 = sum(1 for p in table.poses if p.name_codec == "big5")
    gbk = sum(1 for p in table.poses if p.name_codec == "gbk")
    return "gbk" if gbk > big5 else "big5"


def import_files(skeleton_path: Union[str, "os.PathLike[str]"], animation_file: AnimationArg,
                 out_amb: Union[str, "os.PathLike[str]"], *, pos: Optional[Union[str, "os.PathLike[str]"]] = None,
                 pose_id: Optional[int] = None, name: Optional[str] = None,
                 animation: Union[None, int, str] = None, append_to: Optional[Union[str, "os.PathLike[str]"]] = None,
                 bone_map: BoneMapArg = None, fps: Optional[int] = None, force: bool = False,
                 carry: bool = True) -> Dict[str, Any]:
    """Import and write ``out_amb`` (and the pose table ``pos``); returns the summary.

    - The export's pose table is carried into the new pose when the file has one
      (:func:`import_animation`); ``name`` and ``fps`` given here override the file's name
      and frame rate (a rate other than the table's leaves its frame numbers behind).

    - ``append_to``: an existing ``.amb``; the output is that file, byte for byte, with the
      frame count raised and the new frames (numbered after its last) appended.  Without
      it a new file is written: frame 0 the rest pose, then the animation from frame 1 (as
      a character's own ``p{N}.amb``), or from frame 1 without a rest frame when the output
      is named ``character.amb`` (the shared file's numbering).
    - ``pos``: a new table holding the pose, or, when the file exists and ``force`` is
      set, that table with the pose added (every other pose's bytes kept) or replaced.
    - Nothing is written unless every check passes; existing outputs need ``force``.
    - The files read and written (``append_to``, ``out_amb``, ``pos``) are locked for the
      whole read-modify-write (:class:`meteor_anim._atomic.locked`, a ``.NAME.lock`` beside
      each): a second import on the same files waits, then reads the first one's result.
    """
    from .._atomic import locked
    with locked([out_amb, pos, append_to]):
        return _import_files(skeleton_path, animation_file, out_amb, pos=pos, pose_id=pose_id, name=name,
                             animation=animation, append_to=append_to, bone_map=bone_map, fps=fps, force=force,
                             carry=carry)


def _import_files(skeleton_path: Union[str, "os.PathLike[str]"], animation_file: AnimationArg,
                  out_amb: Union[str, "os.PathLike[str]"], *, pos: Optional[Union[str, "os.PathLike[str]"]],
                  pose_id: Optional[int], name: Optional[str], animation: Union[None, int, str],
                  append_to: Optional[Union[str, "os.PathLike[str]"]], bone_map: BoneMapArg, fps: Optional[int],
                  force: bool, carry: bool) -> Dict[str, Any]:
    """:func:`import_files` under its locks: every file is read here, after they were taken."""
    from .. import formats
    out_amb = Path(out_amb)
    if out_amb.suffix.lower() != ".amb":
        raise MeteorError(f"{out_amb}: the output must be an .amb file")
    pos_path = Path(pos) if pos is not None else None
    if pos_path is not None and pos_path.suffix.lower() != ".pos":
        raise MeteorError(f"{pos_path}: --pos must name a .pos file")
    for p in (out_amb, pos_path):
        if p is not None and p.exists() and not force:
            raise OutputError(f"{p} exists; pass --force to replace it" +
                              (" (the pose is added to its table)" if p is pos_path else ""))
    sk = _skeleton(skeleton_path)
    shared = out_amb.name.lower() == SHARED_NAME
    source = SOURCE_SHARED if shared else SOURCE_OWN
    base: Optional[bytes] = None
    tags = None
    if append_to is not None:
        ap = Path(append_to)
        base = formats.read_bytes(ap, formats.MAX_FILE_BYTES["amb"])
        old = amb_mod.parse(base, ap)
        if (old.num_bones, old.num_dummies) != (sk.num_bones, sk.num_dummies):
            raise FormatError(f"holds {old.num_bones} bones and {old.num_dummies} dummies; the skeleton "
                              f"{Path(skeleton_path).name} has {sk.num_bones} and {sk.num_dummies}", ap, offset=5)
        if fps is not None and int(fps) != old.fps:
            raise MeteorError(f"--fps {fps} differs from {ap.name}'s {old.fps} fps (one .amb has one rate)")
        use_fps = old.fps
        first = int(old.frame_numbers.max()) + 1 if old.num_frames else (1 if shared else 0)
        if old.num_frames:
            tags = np.asarray(old.dummy_parents[-1])
    else:
        use_fps = DEFAULT_FPS if fps is None else fps
        first = 1
    table: Optional[PosFile] = None
    replaced = False
    if pos_path is not None and pos_path.exists():
        table = formats.read(pos_path)
    codec = _table_codec(table) if table is not None else "big5"
    if pose_id is None:
        pose_id = (max((p.id for p in table.poses), default=-1) + 1) if table is not None else 0
    if not 0 <= int(pose_id) <= (1 << 31) - 1:
        raise MeteorError(f"pose id {pose_id} is outside 0..{(1 << 31) - 1}")
    imp = import_animation(sk, animation_file, animation=animation, bone_map=bone_map, fps=use_fps,
                           first_frame=first, pose_id=int(pose_id), name=name, source=source, name_codec=codec,
                           dummy_parents=tags, carry=carry)
    # bytes -------------------------------------------------------------------------
    new = imp.frames.records.tobytes()
    if base is not None:
        total = (len(base) - amb_mod.HEADER_SIZE) // imp.frames.record_size + imp.num_frames
        if total > (1 << 31) - 1:
            raise MeteorError(f"{append_to}: too many frames for one .amb")
        amb_bytes = base[:FRAME_COUNT_OFFSET] + struct.pack("<i", total) + base[FRAME_COUNT_OFFSET + 4:] + new
    else:
        rest = [] if shared else [_rest_frame(sk, use_fps)]
        body = b"".join(r.records.tobytes() for r in rest) + new
        count = imp.num_frames + len(rest)
        amb_bytes = struct.pack("<5s4i", amb_mod.MAGIC, sk.num_bones, sk.num_dummies, count, use_fps) + body
    amb_mod.parse(amb_bytes, out_amb)           # what is written reads back
    pos_bytes = None
    if pos_path is not None:
        from ..formats import pos as pos_mod
        if table is None:
            table = PosFile(poses=[imp.pose])
        else:
            at = [i for i, p in enumerate(table.poses) if p.id == imp.pose.id]
            if at:
                table.poses[at[0]] = imp.pose
                replaced = True
            else:
                k = next((i for i, p in enumerate(table.poses) if p.id > imp.pose.id), len(table.poses))
                table.poses.insert(k, imp.pose)
        pos_bytes = pos_mod.serialize(table)
        # the table as it would be written (not the user's file, which is untouched)
        back = pos_mod.parse(pos_bytes, f"{pos_path} (as it would be written)").get(imp.pose.id)
        if back != imp.pose:       # what the file carried must read back as it was carried
            raise FormatError(f"pose {imp.pose.id} does not read back as imported from {animation_file}", pos_path)
        imp.warnings.extend(_dangling(imp.pose, table, pos_path))
    _write_both(out_amb, amb_bytes, pos_path, pos_bytes, force)
    out = {"amb": str(out_amb), "pos": None if pos_path is None else str(pos_path),
           "appended_to": None if append_to is None else str(append_to), **imp.summary(),
           "replaced_pose": replaced}
    return out


def _dangling(pose: Pose, table: PosFile, pos_path: Path) -> List[str]:
    """A warning when the new pose links to a pose the written table does not hold (the
    link was carried from the file's own table; an attack's target poses are the hit
    character's and are not looked up)."""
    if pose.link is None or table.get(pose.link) is not None:
        return []
    return [f"{pos_path}: pose {pose.id} links to pose {pose.link}, which this table does not have"]


def _rest_frame(sk: Skeleton, fps: int) -> AmbFile:
    """Frame 0 of a character's own file: the rest (T-) pose."""
    r = sk.rest_rotations.astype(np.float64)[None]
    p = sk.rest_translations.astype(np.float64)[None]
    return _records(sk, r, p, fps, 0)


def _write_both(amb_path: Path, amb_bytes: bytes, pos_path: Optional[Path], pos_bytes: Optional[bytes],
                force: bool) -> None:
    """The .amb and the .pos as one write (:func:`meteor_anim._atomic.atomic_write_files`):
    both new or both as before, also on a full disk or a failed rename."""
    from .. import _atomic
    for p in (amb_path, pos_path):
        if p is not None and not (p.parent if str(p.parent) else Path(".")).is_dir():
            raise OutputError(f"{p}: cannot write: folder {p.parent} does not exist")
    files = [(amb_path, amb_bytes)]
    if pos_path is not None and pos_bytes is not None:
        files.append((pos_path, pos_bytes))
    _atomic.atomic_write_files(files, overwrite=force)
