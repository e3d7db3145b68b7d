"""Editing a pose table in place: one pose's fields as plain JSON (``pose_table``), a checked
patch (``apply_edit``) and a safe save (``save_edits``).

This is the one edit path: ``meteor-anim edit-pose`` and the viewer's editor both call it, so
a value refused in the browser is refused on the command line with the same words.  Edits
change the :mod:`.data` objects in place and leave the rest to the writer, which writes every
pose that still equals its bytes as those bytes: after an edit only the edited poses' blocks
differ from the file read (docs/formats.md section 4, "The writer").

Checks follow the reader and the game's clock (docs/timing.md): integers in the reader's
range, ``start <= end`` for the pose and every block, finite speeds and times in range, a
loop inside the pose, a link to a pose of the same file, a name Big5 or GBK can hold, and,
when the frame counts of the ``.amb`` sources are given, frames inside the source.  A window
that reaches outside the pose is allowed with a warning: the game's own files have 21 such
windows (P0/P1 poses 80-82, 206, 224, 368, 369, 375, 424, 446, 471, 485, 486, 516, 540, 562)
and plays them.
"""
from __future__ import annotations

import copy
import hashlib
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from ..._atomic import atomic_write_bytes
from .._limits import MAX_INT
from ...errors import EditError, OutputError
from .data import Attack, Drag, NextPose, Pose, PosFile, Segment

__all__ = ["pose_table", "apply_edit", "check_pose", "snapshot_pose", "replace_pose", "EditResult", "SaveResult", "save_edits",
           "backup_name", "ATTACK_PARTS", "MAX_SPEED", "MAX_BLEND_SECONDS", "POSE_KEYS", "LIST_KEYS"]

#: The fastest segment speed an edit accepts (real files use 0.1 .. 10).
MAX_SPEED = 100.0
#: The longest NextPose / Drag time in seconds an edit accepts (real files: 0 .. 0.6).
MAX_BLEND_SECONDS = 10.0

#: Scalar keys of a pose's table, as ``poses --timeline --json`` gives them under ``table``.
POSE_KEYS = ("name", "source", "start", "end", "loop_start", "loop_end", "link",
             "effect_type", "effect_id")
#: Keys holding lists of blocks; a patch gives the whole list (element ``i`` updates block ``i``).
LIST_KEYS = ("segments", "attacks", "drags", "next_poses")

_SEG_KEYS = ("kind", "start", "end", "speed")
_ATTACK_KEYS = ("start", "end", "bones", "attack_type", "check_friend", "defense_value",
                "defense_move", "target_value", "target_move", "target_pose", "target_pose_front",
                "target_pose_back", "target_pose_left", "target_pose_right")
_DRAG_KEYS = ("start", "end", "time", "color")
_NEXT_KEYS = ("start", "end", "time")
_INT_FIELDS = {"source", "start", "end", "loop_start", "loop_end", "link", "effect_type",
               "attack_type", "check_friend", "target_pose", "target_pose_front",
               "target_pose_back", "target_pose_left", "target_pose_right"}
_FLOAT_FIELDS = {"speed", "time", "defense_value", "defense_move", "target_value", "target_move"}
_BLOCK_KEYS: Dict[str, Tuple[str, ...]] = {"segments": _SEG_KEYS, "attacks": _ATTACK_KEYS,
                                           "drags": _DRAG_KEYS, "next_poses": _NEXT_KEYS}
_BLOCK_NAMES = {"segments": "segment", "attacks": "attack", "drags": "drag", "next_poses": "NextPose"}
#: Names an Attack block may list besides the skeleton's bones: the weapons and an effect
#: (every such name in the game's P0.pos / P1.pos; the hit volume is the weapon's mesh).
ATTACK_PARTS = ("weapon", "weaponL", "effect")


def pose_table(pose: Pose) -> Dict[str, Any]:
    """The editable fields of ``pose`` as JSON values (frames, not seconds); the keys a patch
    takes.  Unknown keys of the file are not listed and are kept by every edit."""
    def seg(s: Segment) -> Dict[str, Any]:
        return {"kind": s.kind, "start": s.start, "end": s.end, "speed": s.speed}

    def att(a: Attack) -> Dict[str, Any]:
        d: Dict[str, Any] = {k: getattr(a, k) for k in _ATTACK_KEYS if k != "bones"}
        d["bones"] = list(a.bones)
        return d

    def drag(d: Drag) -> Dict[str, Any]:
        return {"start": d.start, "end": d.end, "time": d.time,
                "color": None if d.color is None else list(d.color)}

    return {"id": pose.id, **{k: getattr(pose, k) for k in POSE_KEYS},
            "segments": [seg(s) for s in pose.segments],
            "attacks": [att(a) for a in pose.attacks],
            "drags": [drag(d) for d in pose.drags],
            "next_poses": [{k: getattr(n, k) for k in _NEXT_KEYS} for n in pose.next_poses]}


@dataclass
class EditResult:
    """What :func:`apply_edit` did: the pose's new table, the fields changed, and warnings
    (values the game plays but a modder may not mean, e.g. a window outside the pose)."""

    pose: int
    table: Dict[str, Any]
    changed: List[str]
    warnings: List[str] = field(default_factory=list)

    def to_json(self) -> Dict[str, Any]:
        return {"pose": self.pose, "table": self.table, "changed": self.changed,
                "warnings": self.warnings}


def _int_value(v: Any, where: str, lo: int = 0, hi: int = MAX_INT) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        if isinstance(v, float) and v.is_integer() and math.isfinite(v):
            v = int(v)
        else:
            raise EditError(f"{where} must be an integer, not {v!r}", where)
    if not lo <= v <= hi:
        raise EditError(f"{where} = {v} is out of range [{lo}, {hi}]", where)
    return v


def _float_value(v: Any, where: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise EditError(f"{where} must be a number, not {v!r}", where)
    x = float(v)
    if not math.isfinite(x) or not lo <= x <= hi:
        raise EditError(f"{where} = {v!r} must be a finite number in [{lo:g}, {hi:g}]", where)
    return x


def _scalar(key: str, v: Any, where: str) -> Any:
    """One patched value converted and range-checked (None clears an optional field)."""
    if v is None:
        return None
    if key == "name":
        if not isinstance(v, str) or not v.strip() or "\n" in v or "\r" in v or len(v) > 200:
            raise EditError(f"{where} must be one line of text (1-200 characters)", where)
        return v.strip()
    if key == "effect_id":
        if not isinstance(v, str) or not v or len(v) > 64 or any(
                ord(c) > 255 or c.isspace() or c in '#{}"' for c in v):
            raise EditError(f"{where} must be one Latin-1 word without # {{ }} or quotes", where)
        return v
    if key == "kind":
        if v not in ("blend", "action"):
            raise EditError(f"{where} must be 'blend' or 'action', not {v!r}", where)
        return v
    if key == "speed":
        return _float_value(v, where, 0.0, MAX_SPEED)
    if key == "time":
        return _float_value(v, where, 0.0, MAX_BLEND_SECONDS)
    if key in _FLOAT_FIELDS:
        return _float_value(v, where, -1e6, 1e6)
    if key == "color":
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            raise EditError(f"{where} must be three integers [r, g, b]", where)
        return tuple(_int_value(c, f"{where}[{i}]", 0, 255) for i, c in enumerate(v))
    if key == "bones":
        if not isinstance(v, (list, tuple)) or len(v) > 64:
            raise EditError(f"{where} must be a list of at most 64 bone names", where)
        out = []
        for i, b in enumerate(v):
            if not isinstance(b, str) or not b.strip() or len(b) > 64 or any(
                    c in '"\n\r' or ord(c) > 255 for c in b):
                raise EditError(f"{where}[{i}] = {b!r} is not a bone name the file can hold", where)
            out.append(b.strip().replace(" ", "_"))
        return out
    if key in _INT_FIELDS:
        return _int_value(v, where)
    raise EditError(f"{where}: unknown field", where)


def _new_block(key: str, item: Mapping[str, Any], where: str) -> Any:
    if key == "segments":
        kind = item.get("kind")
        if kind is None:
            raise EditError(f"{where}.kind: a new segment needs 'blend' or 'action'", f"{where}.kind")
        return Segment(kind=_scalar("kind", kind, f"{where}.kind"), start=0, end=0)
    return {"attacks": Attack, "drags": Drag, "next_poses": NextPose}[key]()


def _patch_blocks(pose: Pose, key: str, items: Any, changed: List[str]) -> None:
    where = key
    if not isinstance(items, (list, tuple)) or len(items) > 256:
        raise EditError(f"{where} must be a list of at most 256 blocks", where)
    old = getattr(pose, key)
    new = []
    allowed = _BLOCK_KEYS[key]
    for i, item in enumerate(items):
        w = f"{key}[{i}]"
        if not isinstance(item, Mapping):
            raise EditError(f"{w} must be an object with keys {', '.join(allowed)}", w)
        unknown = sorted(set(item) - set(allowed))
        if unknown:
            raise EditError(f"{w}.{unknown[0]}: unknown field (known: {', '.join(allowed)})",
                            f"{w}.{unknown[0]}")
        obj = old[i] if i < len(old) else _new_block(key, item, w)
        if key == "segments" and "kind" in item and item["kind"] != obj.kind:
            obj.kind = _scalar("kind", item["kind"], f"{w}.kind")
        for k, v in item.items():
            if k == "kind":
                continue
            attr = k
            value = _scalar(k, v, f"{w}.{k}")
            if getattr(obj, attr) != value and not (k == "color" and value is not None
                                                     and getattr(obj, attr) is not None
                                                     and tuple(getattr(obj, attr)) == value):
                setattr(obj, attr, value)
                changed.append(f"{w}.{k}")
        new.append(obj)
    if len(new) != len(old):
        changed.append(f"{key} ({len(old)} -> {len(new)} blocks)")
    setattr(pose, key, new)


def check_pose(pose: Pose, pf: PosFile, *, frames: Optional[Mapping[int, Tuple[int, int]]] = None,
               bones: Optional[Sequence[str]] = None) -> List[str]:
    """Check ``pose`` as the reader and the clock need it; raise :class:`EditError` naming
    the field, or return warnings.  ``frames``: source -> (first, last) frame number of that
    ``.amb`` (sources not given are not checked); ``bones``: the skeleton's bone and dummy names
    (attack bones are then checked against them and :data:`ATTACK_PARTS`)."""
    warnings: List[str] = []
    if pose.empty:
        return warnings
    if pose.start is None or pose.end is None:
        raise EditError(f"a pose with a source needs start and end", "start")
    if pose.start > pose.end:
        raise EditError(f"start {pose.start} is after end {pose.end}", "start")
    span = None if frames is None or pose.source is None else frames.get(pose.source)
    if span is not None:
        first, last = span
        if pose.start < first:
            raise EditError(f"start frame {pose.start} is before the first frame "
                            f"{first} of source {pose.source}", "start")
        if pose.end > last:
            raise EditError(f"end frame {pose.end} is past the last frame {last} of "
                            f"source {pose.source}", "end")
    ls, le = pose.loop_start, pose.loop_end
    if ls and le:
        if not (pose.start <= ls <= le <= pose.end):
            raise EditError(f"the loop {ls}..{le} must lie inside the pose "
                            f"{pose.start}..{pose.end} (loop_start <= loop_end)", "loop_start")
    elif bool(ls) != bool(le):
        warnings.append(f"only one of loop_start / loop_end is set; the game loops "
                        f"only when both are non-zero")
    if pose.link:
        if pf.get(pose.link) is None:
            raise EditError(f"link {pose.link} names no pose of this file", "link")
    if pose.name is not None:
        try:
            pose.written_name()
        except ValueError as e:
            raise EditError(f"{e}", "name") from None
    known = None if bones is None else set(bones)
    for key in LIST_KEYS:
        for i, b in enumerate(getattr(pose, key)):
            w = f"{key}[{i}]"
            if b.start is None or b.end is None:
                raise EditError(f"{w} needs start and end", f"{w}.start")
            if b.start > b.end:
                raise EditError(f"{w} starts at {b.start}, after its end {b.end}",
                                f"{w}.start")
            if b.start < pose.start or b.end > pose.end:
                warnings.append(f"{_BLOCK_NAMES[key]} {i} ({b.start}..{b.end}) reaches "
                                f"outside the pose ({pose.start}..{pose.end})")
            if key == "attacks" and known is not None:
                for name in b.bones:
                    if name not in known and name not in ATTACK_PARTS:
                        raise EditError(f"{w}.bones: {name!r} is not a bone of the "
                                        f"skeleton", f"{w}.bones")
    if len(pose.next_poses) > 1:
        warnings.append(f"only the last of {len(pose.next_poses)} NextPose blocks counts")
    return warnings


def apply_edit(pf: PosFile, pose_id: int, patch: Mapping[str, Any], *,
               frames: Optional[Mapping[int, Tuple[int, int]]] = None,
               bones: Optional[Sequence[str]] = None) -> EditResult:
    """Apply ``patch`` (keys of :func:`pose_table`) to pose ``pose_id`` of ``pf``.

    ``pf`` is changed in place: the edited pose is a new :class:`Pose` object put in the old
    one's place (so caches keyed by the object, such as a Character's clocks, see the change;
    the old object is left as it was and can be put back with :func:`replace_pose`).  All or
    nothing: on any refused value an :class:`EditError` naming the field is raised and the
    file is as it was."""
    if not isinstance(patch, Mapping):
        raise EditError("an edit must be an object of fields", "")
    pose = pf.get(pose_id) if isinstance(pose_id, int) and not isinstance(pose_id, bool) else None
    if pose is None:
        raise EditError(f"no pose {pose_id!r} in this file", "id")
    unknown = sorted(set(patch) - set(POSE_KEYS) - set(LIST_KEYS) - {"id"})
    if unknown:
        raise EditError(f"{unknown[0]}: unknown field (known: {', '.join(POSE_KEYS + LIST_KEYS)})",
                        unknown[0])
    if "id" in patch and patch["id"] != pose_id:
        raise EditError("id: a pose's number cannot be changed by an edit", "id")
    work = snapshot_pose(pose)
    changed: List[str] = []
    for key in POSE_KEYS:
        if key in patch:
            value = _scalar(key, patch[key], key)
            if key in ("source", "start", "end") and value is None and not pose.empty:
                raise EditError(f"{key}: a playable pose needs a {key}", key)
            if getattr(work, key) != value:
                setattr(work, key, value)
                changed.append(key)
    for key in LIST_KEYS:
        if key in patch:
            _patch_blocks(work, key, patch[key], changed)
    # check against a file in which the pose is replaced (links to itself resolve)
    idx = pf.poses.index(pose)
    pf.poses[idx] = work
    try:
        warnings = check_pose(work, pf, frames=frames, bones=bones)
    except EditError:
        pf.poses[idx] = pose
        raise
    if not changed:
        pf.poses[idx] = pose
    return EditResult(pose_id, pose_table(pf.poses[idx]), changed, warnings)


def snapshot_pose(pose: Pose) -> Pose:
    """A copy of ``pose`` that edits of either do not reach (its blocks copied; the link to
    the bytes it was read from shared, so the writer still writes an unchanged copy as
    those bytes).  Undo keeps these."""
    work = copy.copy(pose)
    for key in LIST_KEYS:
        setattr(work, key, [copy.copy(b) for b in getattr(pose, key)])
    for b in work.attacks:
        b.bones = list(b.bones)
        b.bones_raw = list(b.bones_raw)
    blocks: List[Any] = [work, *work.segments, *work.attacks, *work.drags, *work.next_poses]
    for obj in blocks:
        obj.extra = dict(obj.extra)
    return work


def replace_pose(pf: PosFile, pose: Pose) -> Pose:
    """Put ``pose`` (e.g. a :func:`snapshot_pose` kept for undo) in place of the pose with its
    id; returns the pose it replaced."""
    for i, p in enumerate(pf.poses):
        if p.id == pose.id:
            pf.poses[i] = pose
            return p
    raise EditError(f"no pose {pose.id} in this file", "id")


@dataclass
class SaveResult:
    """What :func:`save_edits` wrote: the file, the poses whose bytes changed, the backup."""

    written: str
    poses_changed: List[int]
    backup: Optional[str]

    def to_json(self) -> Dict[str, Any]:
        return {"written": self.written, "poses_changed": self.poses_changed, "backup": self.backup}


def backup_name(path: Path, when: Optional[float] = None) -> Path:
    """``P0.pos.bak-<UTC timestamp>`` beside ``path`` (a later save never reuses a name)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(time.time() if when is None else when))
    return path.with_name(f"{path.name}.bak-{stamp}")


def _changed_ids(before: bytes, pf: PosFile, data: bytes) -> List[int]:
    from .parser import parse
    old = {p.id: p for p in parse(before).poses}
    out = []
    for p in parse(data).poses:
        o = old.pop(p.id, None)
        if o is None or o._raw != p._raw:
            out.append(p.id)
    return sorted(out + list(old))


def save_edits(pf: PosFile, path: Union[str, os.PathLike], *, loaded: bytes,
               out: Union[str, os.PathLike, None] = None, backup: bool = True) -> SaveResult:
    """Write ``pf`` (read from ``loaded``, the bytes of ``path`` at load time) back.

    In place (``out`` None or the same file): refused with :class:`EditError` when ``path``
    changed on disk since it was loaded; the previous bytes are first kept as a backup
    beside it (``backup_name``, created exclusively, never overwritten); then the new bytes
    replace the file atomically.  To another file ``out``: an existing file is refused (no
    backup is needed).  The written bytes are read back before anything is replaced."""
    from . import serialize
    from .parser import parse
    src = Path(path)
    dst = src if out is None else Path(out)
    data = serialize(pf)
    try:
        if parse(data) != pf:
            raise EditError("the edited table would not read back as edited (not written)", "")
    except EditError:
        raise
    except Exception as e:  # a FormatError from our own bytes: never write them
        raise EditError(f"the edited table would not read back ({e}); not written", "") from None
    changed = _changed_ids(loaded, pf, data)
    in_place = dst.resolve() == src.resolve() if dst.exists() else False
    kept: Optional[Path] = None
    if in_place:
        try:
            now = src.read_bytes()
        except OSError as e:
            raise OutputError(f"{src}: cannot read it back before saving ({e.strerror})") from None
        if hashlib.sha256(now).digest() != hashlib.sha256(loaded).digest():
            raise EditError(f"{src} changed on disk since it was loaded; reload it before saving "
                            f"(nothing written)", "")
        if data == loaded:
            return SaveResult(str(dst), [], None)
        if backup:
            stamp = time.time()
            for k in range(1000):
                cand = backup_name(src, stamp)
                if k:
                    cand = cand.with_name(f"{cand.name}-{k}")
                try:
                    atomic_write_bytes(cand, loaded, overwrite=False)
                except OutputError:
                    if cand.exists():
                        continue
                    raise
                kept = cand
                break
            else:
                raise OutputError(f"{src}: no free backup name beside it")
        atomic_write_bytes(dst, data, overwrite=True)
    else:
        atomic_write_bytes(dst, data, overwrite=False)
    return SaveResult(str(dst), changed, None if kept is None else str(kept))
