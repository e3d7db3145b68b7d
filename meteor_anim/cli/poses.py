"""``meteor-anim poses``: every pose of a character with its timing and whether it can play."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Dict, List

from ..errors import MeteorError
from ..model.character import load_character
from ._table import emit, render
from .args import add_character, add_folder, add_json

__all__ = ["register", "pose_rows"]


def register(sub: Any) -> None:
    p = sub.add_parser("poses", help="list a character's poses with timing and whether they can play",
                       description="Every pose of character N: frames, duration in seconds (segment speeds "
                                   "applied), loop range, and whether its frames were found.")
    add_folder(p)
    add_character(p)
    add_json(p)
    p.set_defaults(func=run_poses)


def pose_rows(folder: Path, number: int) -> List[Dict[str, Any]]:
    ch = load_character(folder, number, with_mesh=False)
    if ch.poses is None:
        raise MeteorError(f"character {number}: no pose table (.pos) in {folder}")
    rows = []
    for p in ch.poses:
        tl = ch.timeline(p) if p.source is not None else None
        loop = None
        if tl is not None and tl.loop is not None and p.start is not None:   # a timeline implies a start
            loop = [p.start + tl.loop[0], p.start + tl.loop[1]]
        rows.append({"id": p.id, "name": p.name, "source": p.source, "start": p.start, "end": p.end,
                     "duration": None if tl is None else round(tl.duration, 6), "loop": loop,
                     "playable": ch.is_playable(p)})
    return rows


def run_poses(args: argparse.Namespace) -> int:
    rows = pose_rows(args.folder, args.character)
    n_play = sum(r["playable"] for r in rows)
    human = render(rows, ["id", "name", "source", "start", "end", "duration", "loop", "playable"])
    human += f"\n\n{len(rows)} poses, {n_play} playable"
    emit(rows, args.json, human)
    return 0
