"""``meteor-anim edit-pose``: change one pose of a ``.pos`` from a script, by the same checked
edit the viewer's editor makes (:mod:`meteor_anim.formats.pos.edit`)."""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from ..errors import EditError, MeteorError, excerpt
from ._table import emit
from .args import POSE_ID, add_json

__all__ = ["register", "parse_sets"]

_PATH_RE = re.compile(r"[a-z_]+(?:\.[0-9]+(?:\.[a-z_]+)?)?\Z")


def register(sub: Any) -> None:
    p = sub.add_parser(
        "edit-pose", help="change a pose's timing, windows or link in a .pos (checked, with a backup)",
        description="Set fields of one pose of a .pos file. FIELD is a key of the pose's 'table' in "
                    "'meteor-anim poses FILE.pos --timeline --json' (start, end, loop_start, loop_end, "
                    "link, name, ...), or a block's field: segments.N.speed, attacks.N.start, "
                    "attacks.N.bones, next_poses.N.start, next_poses.N.time, drags.N.end. VALUE is "
                    "JSON (5752, 0.15, null, [\"weapon\"], a whole list of blocks) or plain text. "
                    "A block index one past the end adds a block; 'attacks=[]' removes all. Every value "
                    "is checked as the reader and the game's clock need it; frames and attack bones are "
                    "checked against the character when the file sits in its game folder. Without -o "
                    "the file is edited in place after a backup FILE.bak-<UTC time> is kept beside it.",
        epilog="example: meteor-anim edit-pose P0.pos --pose 295 --set next_poses.0.start=5752 "
               "--set link=296")
    p.add_argument("pos", type=Path, metavar="FILE.pos", help="the action table to edit")
    p.add_argument("--pose", type=POSE_ID, required=True, metavar="N", help="the pose to change")
    p.add_argument("--set", dest="sets", action="append", required=True, metavar="FIELD=VALUE",
                   help="a field and its new value (repeat for several)")
    p.add_argument("-o", "--output", type=Path, metavar="OUT.pos",
                   help="write here instead of editing FILE.pos in place (must not exist)")
    p.add_argument("--dry-run", action="store_true", help="check and show the change; write nothing")
    add_json(p)
    p.set_defaults(func=run_edit_pose)


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text


def parse_sets(sets: List[str], table: Dict[str, Any]) -> Dict[str, Any]:
    """``FIELD=VALUE`` strings into a patch of :func:`~meteor_anim.formats.pos.edit.apply_edit`
    (a block's field becomes its whole list, the other blocks unchanged)."""
    patch: Dict[str, Any] = {}
    for item in sets:
        field, sep, text = item.partition("=")
        field = field.strip()
        if not sep or not _PATH_RE.match(field):
            raise EditError(f"--set {excerpt(item)}: expected FIELD=VALUE with FIELD like 'link' or "
                            f"'next_poses.0.start'", field)
        parts = field.split(".")
        key = parts[0]
        value = _value(text)
        if len(parts) == 1:
            patch[key] = value
            continue
        if key not in ("segments", "attacks", "drags", "next_poses"):
            raise EditError(f"--set {field}: only segments, attacks, drags and next_poses have blocks", field)
        blocks = patch.get(key)
        if blocks is None:
            blocks = patch[key] = [dict(b) for b in table[key]]
        if not isinstance(blocks, list):
            raise EditError(f"--set {field}: {key} was set to a whole value already", field)
        i = int(parts[1])
        if i > len(blocks):
            raise EditError(f"--set {field}: {key} has {len(blocks)} blocks; the next new one is "
                            f"{key}.{len(blocks)}", field)
        if i == len(blocks):
            blocks.append({})
        if len(parts) == 2:
            if not isinstance(value, dict):
                raise EditError(f"--set {field}: a whole block must be a JSON object", field)
            blocks[i] = value
        else:
            blocks[i][parts[2]] = value
    return patch


def _limits(pos: Path) -> Tuple[Optional[Dict[int, Tuple[int, int]]], Optional[List[str]], str]:
    """Frame spans and bone names of the character the file belongs to, when its folder holds
    it (``P<N>.pos`` beside ``P<N>.bnc``), else nothing to check against."""
    m = re.fullmatch(r"p(\d{1,4})\.pos", pos.name.lower())
    if m is None:
        return None, None, "frames and bones not checked (the file is not named P<N>.pos)"
    try:
        from ..model.character import load_character
        ch = load_character(pos.parent, int(m.group(1)), with_mesh=False)
    except MeteorError as e:
        return None, None, f"frames and bones not checked ({e})"
    frames, bones = ch.edit_limits()
    unchecked = sorted({p.source for p in ch.poses or [] if p.source is not None} - set(frames))
    note = f"frames and bones checked against character {ch.number} of {pos.parent}"
    if unchecked:
        note += (f"; frames of source {', '.join(map(str, unchecked))} not checked (its .amb was not "
                 f"found: {'character.amb' if 0 in unchecked else 'p%d.amb' % ch.number})")
    return frames, bones, note


def run_edit_pose(args: argparse.Namespace) -> int:
    from ..formats.files import read_bytes
    from ..formats.pos import MAX_FILE_BYTES, parse
    from ..formats.pos.edit import apply_edit, pose_table, save_edits
    if not args.pos.is_file():
        raise MeteorError(f"{args.pos}: no such file" if not args.pos.exists() else f"{args.pos}: not a file")
    if args.output is not None:
        from .._atomic import check_output_dir
        check_output_dir(args.output.parent)
    if args.output is not None and args.output.exists():
        raise MeteorError(f"{args.output}: exists; edit-pose never overwrites another file "
                          f"(leave out -o to edit {args.pos} in place, with a backup)")
    loaded = read_bytes(args.pos, MAX_FILE_BYTES)
    pf = parse(loaded, args.pos)
    pose = pf.get(args.pose)
    if pose is None:
        raise MeteorError(f"{args.pos}: no pose {args.pose}")
    frames, bones, checked = _limits(args.pos)
    try:
        patch = parse_sets(args.sets, pose_table(pose))
        result = apply_edit(pf, args.pose, patch, frames=frames, bones=bones)
    except EditError as e:
        raise MeteorError(f"{args.pos}: pose {args.pose}: {e}") from None
    out: Dict[str, Any] = {**result.to_json(), "checked": checked}
    for w in result.warnings:
        print(f"note: {args.pos}: pose {args.pose}: {w}", file=sys.stderr)
    if args.dry_run or not result.changed:
        out.update({"written": None, "poses_changed": [], "backup": None})
    else:
        if args.output is not None:
            from .._atomic import make_output_dir
            make_output_dir(args.output.parent)
        try:
            saved = save_edits(pf, args.pos, loaded=loaded, out=args.output)
        except EditError as e:
            raise MeteorError(str(e)) from None
        out.update(saved.to_json())
    lines = [f"pose {args.pose}: " + (", ".join(result.changed) if result.changed else "nothing changed"),
             checked]
    if out["written"]:
        lines.append(f"wrote {out['written']}" + (f" (backup {out['backup']})" if out["backup"] else ""))
    elif args.dry_run:
        lines.append("dry run: nothing written")
    emit(out, args.json, "\n".join(lines))
    return 0
