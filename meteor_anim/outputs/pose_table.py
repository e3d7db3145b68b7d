"""The pose table written into a glTF's ``extras`` or beside a BVH (schema in docs/export.md):
every pose of the ``.pos`` with its frames, seconds on the game's clock, loop, link and
every timed window (attacks, trails, combo windows), and the animation that plays it.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, Mapping, Optional, Sequence

if TYPE_CHECKING:   # the module stays light: the package root binds ``pose_table`` eagerly
    from ..formats.pos import Pose
    from ..model.character import Character
    from ..model.timing import PoseTiming
    from .prepare import ExportClip

__all__ = ["EXTRAS_VERSION", "pose_entry", "pose_table", "clips_table", "timeline_row"]

#: version of the ``extras["meteor_anim"]`` schema written into the files
EXTRAS_VERSION = 2


def _clean(x: Any) -> Any:
    """JSON-safe plain values (numpy scalars, tuples, non-finite floats)."""
    import numpy as np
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


def _window(timing: Optional["PoseTiming"], first: Optional[int], last: Optional[int]) -> Dict[str, Any]:
    """A block's frames -> seconds on the game's clock: the key times of its start and end
    frames, clamped into the pose; None when it lies wholly outside it."""
    out: Dict[str, Any] = {"start_time": None, "end_time": None}
    if timing is None or first is None:
        return out
    lo, hi = int(first), int(last) if last is not None else int(first)
    if hi < timing.start or lo > timing.end or hi < lo:
        return out
    out["start_time"] = round(timing.key_time(max(lo, timing.start)), 6)
    out["end_time"] = round(timing.key_time(min(hi, timing.end)), 6)
    return out


def timeline_row(pose: "Pose", tm: Optional["PoseTiming"], playable: Optional[bool],
                 timeline: bool = True, *, reason: Optional[str] = None) -> Dict[str, Any]:
    """One row of ``meteor-anim poses`` (public JSON contract), ``timeline`` adding the
    clock's key times, loop seconds, windows, entry frames and the pose's editable ``table``
    (:func:`meteor_anim.formats.pos.edit.pose_table`); the viewer's editor answers with it.
    ``playable`` None means unknown (a .pos file alone); ``reason`` says why a pose cannot
    play (:meth:`meteor_anim.model.character.Character.why_not_playable`), None when it can."""
    row: Dict[str, Any] = {"id": pose.id, "name": pose.name, "source": pose.source, "start": pose.start,
                           "end": pose.end, "duration": None if tm is None else round(tm.duration, 6),
                           "loop": None if tm is None or tm.loop is None else list(tm.loop),
                           "playable": playable, "reason": reason}
    if timeline:
        from ..formats.pos.edit import pose_table as editable
        ls = None if tm is None else tm.loop_seconds
        row.update({"key_times": None if tm is None else [round(float(t), 6) for t in tm.key_times],
                    "loop_seconds": None if ls is None else [round(ls[0], 6), round(ls[1], 6)],
                    "windows": None if tm is None else tm.windows(),
                    "entry_frame": None if tm is None else tm.entry_frame,
                    "entry_frame_after_attack": None if tm is None else tm.entry_frame_after_attack,
                    "table": editable(pose)})
    return row


def pose_entry(character: "Character", pose: "Pose", animation: Optional[int] = None,
               displacement: Optional[Sequence[float]] = None) -> Dict[str, Any]:
    """The extras record of one pose (schema in docs/export.md): frames, seconds on the
    game's clock, loop, link, every timed block, the windows in force and entry frames."""
    tm = character.timing(pose)
    loop = None
    if tm is not None and tm.loop is not None and tm.loop_seconds is not None:
        (a, b), (ta, tb) = tm.loop, tm.loop_seconds
        loop = {"start_frame": a, "end_frame": b, "start_time": round(ta, 6), "end_time": round(tb, 6)}
    entry: Dict[str, Any] = {
        "id": pose.id, "name": pose.name, "source": pose.source, "start": pose.start, "end": pose.end,
        "frames": None if tm is None else tm.num_keys,
        "duration": None if tm is None else round(tm.duration, 6),
        "animation": animation, "playable": bool(character.is_playable(pose)),
        "loop": loop, "link": pose.link, "effect_type": pose.effect_type, "effect_id": pose.effect_id,
        "segments": [{"kind": s.kind, "start": s.start, "end": s.end, "speed": s.speed,
                      **_window(tm, s.start, s.end)} for s in pose.segments],
        "attacks": [{"bones": list(a.bones), "start": a.start, "end": a.end,
                     **_window(tm, a.start, a.end),
                     "attack_type": a.attack_type, "check_friend": a.check_friend,
                     "defense_value": a.defense_value, "defense_move": a.defense_move,
                     "target_value": a.target_value, "target_move": a.target_move,
                     "target_pose": a.target_pose, "target_pose_front": a.target_pose_front,
                     "target_pose_back": a.target_pose_back, "target_pose_left": a.target_pose_left,
                     "target_pose_right": a.target_pose_right, **({"extra": dict(a.extra)} if a.extra else {})}
                    for a in pose.attacks],
        "next_poses": [{"start": n.start, "end": n.end, "time": n.time, **_window(tm, n.start, n.end),
                        **({"extra": dict(n.extra)} if n.extra else {})} for n in pose.next_poses],
        "drags": [{"start": d.start, "end": d.end, "time": d.time,
                   "color": None if d.color is None else list(d.color), **_window(tm, d.start, d.end),
                   **({"extra": dict(d.extra)} if d.extra else {})} for d in pose.drags],
        "windows": None if tm is None else tm.windows(),
        "entry_frame": None if tm is None else tm.entry_frame,
        "entry_frame_after_attack": None if tm is None else tm.entry_frame_after_attack,
    }
    if pose.extra:
        entry["extra"] = dict(pose.extra)
    if displacement is not None:
        entry["root_displacement"] = [round(float(v), 6) for v in displacement]
    return entry   # plain values already (the .pos reader gives ints, floats, strings)


def pose_table(character: "Character", animations: Mapping[int, int], *, fmt: str, scale: float, root_motion: str,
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


def clips_table(character: "Character", clips: Sequence["ExportClip"], *, fmt: str, scale: float,
                root_motion: str) -> Dict[str, Any]:
    """:func:`pose_table` of an export: animation ``i`` plays ``clips[i]``, with each clip's
    root displacement."""
    from ..play.root_motion import root_displacements
    disp = root_displacements([c.clip for c in clips], character.skeleton, scale)
    return pose_table(character, {c.pose.id: i for i, c in enumerate(clips)}, fmt=fmt, scale=scale,
                      root_motion=root_motion, displacements=disp)
