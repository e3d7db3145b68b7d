"""``meteor-anim poses``: every pose of a .pos file or a character, on the game's clock
(:mod:`meteor_anim.model.timing`), and whether it can play."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Optional

from ..errors import MeteorError
from ._table import emit, render
from .args import add_character, add_json

if TYPE_CHECKING:
    from ..model.timing import PoseTiming

__all__ = ["register", "pose_rows"]


def register(sub: Any) -> None:
    p = sub.add_parser("poses", help="list the poses of a .pos file or a character, with the game's timing",
                       description="Every pose: frames, duration in seconds on the game's clock, loop range, and "
                                   "whether it can play. PATH is a .pos file (timed at 30 fps, frames not checked) "
                                   "or a game folder with -c N (timed at the .amb's fps, frames checked).")
    p.add_argument("path", type=Path, metavar="PATH", help="a .pos file, or a game folder (then -c N)")
    add_character(p, required=False, help="character number (with a game folder)")
    add_json(p)
    p.add_argument("--timeline", action="store_true",
                   help="add key_times, loop_seconds, windows, entry_frame, entry_frame_after_attack and table "
                        "(the pose's fields in frames, as edit-pose and the viewer's editor take them)")
    p.set_defaults(func=run_poses)


def _row(p: Any, tm: Optional[PoseTiming], playable: Optional[bool], reason: Optional[str],
         timeline: bool) -> Dict[str, Any]:
    from ..outputs.pose_table import timeline_row
    return timeline_row(p, tm, playable, timeline, reason=reason)


def pose_rows(path: Path, number: Optional[int] = None, timeline: bool = False) -> List[Dict[str, Any]]:
    """The rows of `poses` (public JSON contract) for a .pos file or character ``number`` of a folder.

    ``playable`` is true or false with a folder (frames checked; ``reason`` says why not, the
    string every command uses); for a .pos file alone it is None (unknown: the frames are in
    .amb files it does not name) unless the pose cannot play whatever the frames (empty,
    End before Start, too long: false, with the reason)."""
    from ..model.clip import unplayable_reason
    from ..model.timing import DEFAULT_FPS, NotPlayableError, PoseTiming
    if not path.exists():
        raise MeteorError(f"{path}: no such file or folder")
    if not path.is_dir():
        from .. import formats
        if path.suffix.lower() != ".pos":
            raise MeteorError(f"{path}: poses needs a .pos file or a game folder")
        rows = []
        for p in formats.read(path).poses:
            try:
                tm: Optional[PoseTiming] = None if p.empty else PoseTiming.from_pose(p, DEFAULT_FPS)
            except NotPlayableError:
                tm = None
            why = unplayable_reason(p, {}) if tm is None else None
            rows.append(_row(p, tm, False if tm is None else None, why, timeline))
        return rows
    if number is None:
        raise MeteorError(f"{path} is a folder: say which character with -c N")
    from ..model.character import load_character
    ch = load_character(path, number, with_mesh=False)
    if ch.poses is None:
        raise MeteorError(f"character {number}: no pose table (.pos) in {path}")
    rows = []
    for p in ch.poses:
        why = ch.why_not_playable(p)
        rows.append(_row(p, ch.timing(p), why is None, why, timeline))
    return rows


def run_poses(args: argparse.Namespace) -> int:
    rows = pose_rows(args.path, args.character, args.timeline)
    n_play = sum(r["playable"] is True for r in rows)
    n_unknown = sum(r["playable"] is None for r in rows)
    cols = ["id", "name", "source", "start", "end", "duration", "loop", "playable", "reason"]
    if args.timeline:
        cols += ["loop_seconds", "entry_frame", "entry_frame_after_attack"]
    shown = [{**r, "playable": "?" if r["playable"] is None else r["playable"], "reason": r["reason"] or ""}
             for r in rows]
    human = render(shown, cols)
    if n_unknown:
        human += (f"\n\n{len(rows)} poses, {len(rows) - n_unknown} cannot play; playable ? for {n_unknown}: "
                  "a .pos file alone cannot say whether their frames exist (give the game folder and -c N)")
    else:
        human += f"\n\n{len(rows)} poses, {n_play} playable"
    emit(rows, args.json, human)
    return 0
