"""The viewer's editor (``meteor-anim view --edit``): one character's ``.pos`` held in memory,
changed by the library's checked edit (:mod:`meteor_anim.formats.pos.edit`), previewed on the
game's clock, and saved the library's way (backup, atomic, refused when the file changed).

The page sends JSON requests (see :meth:`Editor.handle`); everything is decided here, so a
value the page lets through is still checked, and the page never writes anything itself.
The server writes only the ``.pos`` files of the folder it serves, found by the character's
number (never a path from a request).  Undo and redo keep the pose objects themselves, so an
undone edit writes the file's own bytes again.
"""
from __future__ import annotations

import hashlib
import json
import re
import secrets
import threading
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from ...errors import EditError, MeteorError
from ...formats.files import read_bytes
from ...formats.pos import MAX_FILE_BYTES, Pose, PosFile, parse
from ...formats.pos.edit import apply_edit, replace_pose, save_edits
from ...model.character import Character, load_character
from ...model.folder import GameFolder
from ..pose_table import _clean, timeline_row
from .server import Resource

__all__ = ["Editor", "EditSession", "MAX_EDIT_BODY", "MAX_UNDO", "CHAIN_MAX_SECONDS"]

#: Largest request body an edit may send (a whole pose's table is a few KB).
MAX_EDIT_BODY = 64 * 1024
#: Edits kept for undo per character.
MAX_UNDO = 500
#: The longest a chain preview is played (the first move, the next one, and what follows).
CHAIN_MAX_SECONDS = 20.0
_JSON = "application/json; charset=utf-8"
_ROUTE = re.compile(r"/api/edit/p(0|[1-9][0-9]{0,3})/(pose|set|undo|redo|save|chain|state)")


class EditSession:
    """One character's pose table being edited: the file, the bytes read, the edited table,
    undo/redo stacks, and a character (no mesh) whose poses are the edited table."""

    def __init__(self, folder: GameFolder, number: int) -> None:
        cf = folder.character(number)
        if cf.pos is None:
            raise MeteorError(f"character {number}: no .pos pose table in {folder.path} to edit")
        self.number = number
        self.path = Path(cf.pos)
        self.loaded = read_bytes(self.path, MAX_FILE_BYTES)
        self.pf: PosFile = parse(self.loaded, self.path)
        self._saved: Dict[int, Pose] = {p.id: p for p in parse(self.loaded, self.path).poses}
        self.character: Character = load_character(folder, number, with_mesh=False)
        self.character.poses = self.pf
        self.frames, self.bones = self.character.edit_limits()
        self.undo_stack: List[Tuple[Pose, Pose]] = []
        self.redo_stack: List[Tuple[Pose, Pose]] = []
        self.revision = 0
        self.lock = threading.Lock()

    # state -------------------------------------------------------------------------------
    def unsaved(self) -> List[int]:
        """Ids of the poses that differ from the file as last read or saved."""
        return [p.id for p in self.pf.poses if self._saved.get(p.id) != p]

    def state(self) -> Dict[str, Any]:
        return {"character": self.number, "file": self.path.name, "revision": self.revision,
                "dirty": bool(self.unsaved()), "unsaved": self.unsaved(),
                "undo": len(self.undo_stack), "redo": len(self.redo_stack)}

    def pose_json(self, pose_id: int) -> Dict[str, Any]:
        """The pose as ``poses --timeline --json`` gives it (with ``table``), on the edited
        table's clock."""
        p = self.pf.get(pose_id)
        if p is None:
            raise EditError(f"character {self.number}: no pose {pose_id}", "id")
        tm = self.character.timing(p)
        why = self.character.why_not_playable(p)
        row = timeline_row(p, tm, why is None, reason=why)
        return _clean(row)

    def viewer_row(self, pose_id: int) -> Dict[str, Any]:
        """The pose's row of the viewer's pose table (``/api/pN.json``) on the edited clock
        (``animation``, ``shown`` and ``why`` are the page's own: it keeps them)."""
        from ..pose_table import pose_entry
        from .models import transition_fields
        p = self.pf.get(pose_id)
        if p is None:
            raise EditError(f"character {self.number}: no pose {pose_id}", "id")
        ch = self.character
        e = pose_entry(ch, p, None)
        amb = ch.sources.get(p.source) if p.source is not None else None
        e.update(transition_fields(p, ch.timing(p), float(amb.fps) if amb is not None else 30.0))
        return _clean(e)

    def answer(self, pose_id: int) -> Dict[str, Any]:
        return {"pose": self.pose_json(pose_id), "row": self.viewer_row(pose_id), "state": self.state()}

    # edits -------------------------------------------------------------------------------
    def set(self, pose_id: int, patch: Any) -> Dict[str, Any]:
        before = self.pf.get(pose_id)
        result = apply_edit(self.pf, pose_id, patch, frames=self.frames, bones=self.bones)
        after = self.pf.get(pose_id)
        if result.changed and before is not None and after is not None and after is not before:
            self.undo_stack.append((before, after))
            del self.undo_stack[:-MAX_UNDO]
            self.redo_stack.clear()
            self._changed(pose_id)
        return {"result": result.to_json(), **self.answer(pose_id)}

    def undo(self) -> Dict[str, Any]:
        if not self.undo_stack:
            raise EditError("nothing to undo", "")
        before, after = self.undo_stack.pop()
        replace_pose(self.pf, before)
        self.redo_stack.append((before, after))
        self._changed(before.id)
        return self.answer(before.id)

    def redo(self) -> Dict[str, Any]:
        if not self.redo_stack:
            raise EditError("nothing to redo", "")
        before, after = self.redo_stack.pop()
        replace_pose(self.pf, after)
        self.undo_stack.append((before, after))
        self._changed(after.id)
        return self.answer(after.id)

    def _changed(self, pose_id: int) -> None:
        self.revision += 1
        self.character.forget(pose_id)

    def save(self) -> Dict[str, Any]:
        res = save_edits(self.pf, self.path, loaded=self.loaded)
        if res.written:
            self.loaded = read_bytes(self.path, MAX_FILE_BYTES)
            self._saved = {p.id: p for p in parse(self.loaded, self.path).poses}
        return {**res.to_json(), "state": self.state()}

    # previews ----------------------------------------------------------------------------
    def chain(self, pose_id: int, next_id: int, at: Optional[float], dt: float) -> Dict[str, Any]:
        """Play ``pose_id`` and queue ``next_id`` at ``at`` seconds (default: the middle of
        the pose's NextPose window) through the action player, on the edited table; the
        ticks and events it gives (the game's rules decide when the next move starts)."""
        from ...play import ActionPlayer
        from ...play.table import PoseTable
        ch = self.character
        for pid in (pose_id, next_id):
            p = ch.poses.get(pid) if ch.poses is not None else None
            if p is None:
                raise EditError(f"no pose {pid}", "pose")
            if not ch.is_playable(p):
                raise EditError(f"pose {pid} cannot play: its frames are not in the files found", "pose")
        ids = _closure(ch, [pose_id, next_id])
        table = PoseTable.build(ch, ids)
        idle = 0 if 0 in ids else ids[0]
        player = ActionPlayer(ch, table=table, idle=idle)
        first = ch.poses.get(pose_id) if ch.poses is not None else None
        tm = ch.timing(first) if first is not None else None
        if at is None:
            win = tm.windows().get("next_pose") if tm is not None else None
            at = 0.5 * (win[0] + win[1]) if win else (tm.duration * 0.5 if tm is not None else 0.0)
        player.play(pose_id, blend=0.0)
        ticks: List[Dict[str, Any]] = []
        events: List[Dict[str, Any]] = []
        queued: Optional[bool] = None
        n = int(CHAIN_MAX_SECONDS / dt)
        left_next = False
        seen_next = False
        for i in range(n):
            t = (i + 1) * dt
            if queued is None and t - dt >= at - 1e-9:
                queued = player.queue(next_id)
            for e in player.update(dt):
                events.append(e.to_dict())
            ticks.append({"t": round(player.time, 6), "pose": player.pose, "clock": round(player.clock, 6),
                          "frame": player.frame, "blending": player.blending})
            if player.pose == next_id:
                seen_next = True
            elif seen_next:
                left_next = True
            if left_next or (queued is False and player.pose != pose_id):
                break
        return {"pose": pose_id, "next": next_id, "at": round(at, 6), "dt": dt, "queued": queued,
                "ticks": ticks, "events": events}

    def pose_glb(self, pose_id: int, *, scale: float, root_motion: str, alpha: str) -> bytes:
        """A GLB with the skeleton and the edited pose's animation only (no mesh), for the
        page to play the pose on its new clock on the model it has."""
        from ...play.root_motion import apply_root_motion
        from ..gltf import build_gltf, gltf_bytes
        from ..prepare import ExportClip
        ch = self.character
        p = ch.poses.get(pose_id) if ch.poses is not None else None
        if p is None:
            raise EditError(f"no pose {pose_id}", "pose")
        if not ch.is_playable(p):
            raise EditError(f"pose {pose_id} cannot play: its frames are not in the files found", "pose")
        clip = ch.clip(pose_id)
        rot, trans = apply_root_motion(ch.skeleton, clip.rotations, clip.translations, root_motion)
        build = build_gltf(ch, [ExportClip(p, clip, rot, trans)], scale=scale, root_motion=root_motion,
                           alpha=alpha)
        return gltf_bytes(build, binary=True)


def _closure(ch: Character, start: Sequence[int]) -> List[int]:
    """The playable poses a chain from ``start`` can reach by link, plus idle 0."""
    out: List[int] = []
    todo = list(start) + [0]
    while todo and len(out) < 64:
        pid = todo.pop(0)
        if pid in out or ch.poses is None:
            continue
        p = ch.poses.get(pid)
        if p is None or not ch.is_playable(p):
            continue
        out.append(pid)
        if p.link:
            todo.append(p.link)
    return out


class Editor:
    """Every character's edit session (opened on first use), the per-run token, and the
    request handler the server calls for ``/api/edit/...``."""

    def __init__(self, folder: GameFolder, *, scale: float, root_motion: str, alpha: str) -> None:
        self.folder = folder
        self.token = secrets.token_urlsafe(24)
        self._sessions: Dict[int, EditSession] = {}
        self._lock = threading.Lock()
        self.scale, self.root_motion, self.alpha = scale, root_motion, alpha

    def session(self, number: int) -> EditSession:
        with self._lock:
            s = self._sessions.get(number)
            if s is None:
                if number not in self.folder.characters:
                    raise EditError(f"no character {number} in this folder", "character")
                s = self._sessions[number] = EditSession(self.folder, number)
            return s

    def token_ok(self, value: Optional[str]) -> bool:
        return value is not None and secrets.compare_digest(
            hashlib.sha256(value.encode("utf-8", "replace")).digest(),
            hashlib.sha256(self.token.encode("ascii")).digest())

    def handle(self, path: str, body: bytes) -> Tuple[int, Resource]:
        """Answer ``POST /api/edit/p{N}/{pose|set|undo|redo|save|chain|state}`` with a JSON
        body; (status, JSON resource).  A refused edit is answered 200 with ``{"error",
        "field"}`` (``"conflict": true`` when the file changed on disk), and nothing is
        written; only a malformed request is a 4xx."""
        m = _ROUTE.fullmatch(path)
        if m is None:
            return 404, _json({"error": "no such edit request", "field": ""})
        try:
            req = json.loads(body.decode("utf-8")) if body.strip() else {}
        except (UnicodeDecodeError, ValueError):
            return 400, _json({"error": "the request body is not JSON", "field": ""})
        if not isinstance(req, dict):
            return 400, _json({"error": "the request body must be a JSON object", "field": ""})
        number, verb = int(m.group(1)), m.group(2)
        try:
            s = self.session(number)
            with s.lock:
                return 200, _json(self._do(s, verb, req))
        except EditError as e:      # a refused edit is an answer, not a failed request
            return 200, _json({"error": str(e), "field": e.field,
                               "conflict": "changed on disk" in str(e)})
        except MeteorError as e:
            return 200, _json({"error": str(e), "field": ""})

    def _do(self, s: EditSession, verb: str, req: Dict[str, Any]) -> Dict[str, Any]:
        if verb == "state":
            return {"state": s.state()}
        if verb == "undo":
            return s.undo()
        if verb == "redo":
            return s.redo()
        if verb == "save":
            return s.save()
        pose = _int(req.get("pose"), "pose")
        if verb == "pose":
            return s.answer(pose)
        if verb == "set":
            return s.set(pose, req.get("patch"))
        # chain
        nxt = _int(req.get("next"), "next")
        at = req.get("at")
        if at is not None and (isinstance(at, bool) or not isinstance(at, (int, float))
                               or not 0 <= float(at) <= CHAIN_MAX_SECONDS):
            raise EditError(f"at must be a number of seconds in 0..{CHAIN_MAX_SECONDS:g}", "at")
        dt = req.get("dt", 1 / 30)
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not 1 / 240 <= float(dt) <= 0.1:
            raise EditError("dt must be a number of seconds in 1/240..0.1", "dt")
        return s.chain(pose, nxt, None if at is None else float(at), float(dt))

    def resolve_glb(self, path: str) -> Optional[Resource]:
        """``GET /api/edit/p{N}/pose/{id}.glb``: the edited pose alone (see ``pose_glb``)."""
        m = re.fullmatch(r"/api/edit/p(0|[1-9][0-9]{0,3})/pose/(0|[1-9][0-9]{0,9})\.glb", path)
        if m is None:
            return None
        number, pose = int(m.group(1)), int(m.group(2))
        if number not in self.folder.characters:
            return None
        s = self.session(number)
        with s.lock:
            if s.pf.get(pose) is None:
                return None
            data = s.pose_glb(pose, scale=self.scale, root_motion=self.root_motion, alpha=self.alpha)
        return Resource(data, "model/gltf-binary")


def _int(v: Any, field: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < (1 << 31):
        raise EditError(f"{field} must be a pose id (a whole number >= 0), not {v!r}", field)
    return v


def _json(obj: Any) -> Resource:
    return Resource(json.dumps(_clean(obj), ensure_ascii=False, allow_nan=False).encode("utf-8"), _JSON)
