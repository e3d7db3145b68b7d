"""``meteor-anim combos``: the move list as players read it: from each pose, which key
sequence leads to which move (the game's combo table ``characteract`` and key map, see
:mod:`meteor_anim.model.combos`), and ``--svg``: one weapon's combo tree as a picture."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Dict, List

from ..errors import MeteorError
from ..model.controls import WEAPON_NAMES
from ._table import emit, render
from .args import POSE_ID, add_character, add_folder, add_json, number

__all__ = ["register", "combo_report"]


def register(sub: Any) -> None:
    p = sub.add_parser("combos", help="the move list: from each pose, which keys lead to which move",
                       description="From each pose of the game's combo table (characteract, found in the folder), "
                                   "every move that may follow, with the key sequences (W A S D directions, J attack) "
                                   "that pick it on the ground and in the air; names from the character's .pos. "
                                   "--svg draws one weapon's combo tree (needs Graphviz's dot).")
    add_folder(p)
    add_character(p)
    p.add_argument("--from", dest="from_pose", type=POSE_ID, metavar="POSE", help="only the moves from this pose")
    p.add_argument("--weapon", choices=WEAPON_NAMES,
                   help="only this weapon's moves, picked as it picks them (default: each move as its own weapon)")
    p.add_argument("--anger", type=number(float, 0.0, 1000.0, "--anger"),
                   help="anger the character has (0-1000; moves costing more are not picked; default: not counted)")
    p.add_argument("--svg", type=Path, metavar="OUT.svg",
                   help="draw the combo tree of --weapon (without it: every move of the table) to this SVG file")
    p.add_argument("--force", action="store_true", help="overwrite an existing --svg file")
    add_json(p)
    p.set_defaults(func=run_combos)


def _names(folder: Any, number_: int) -> Dict[int, str]:
    from .. import formats
    cf = folder.character(number_)
    if cf.pos is None:
        raise MeteorError(f"{folder.path}: character {number_} has no .pos (the move names)")
    return {p.id: p.name or "" for p in formats.read(cf.pos).poses}


def combo_report(path: Path, number_: int, *, from_pose: Any = None, weapon: Any = None,
                 anger: Any = None) -> Dict[str, Any]:
    """What ``combos --json`` prints (public JSON contract)."""
    from ..model.combos import load_combos, move_list
    from ..model.folder import GameFolder
    gf = GameFolder(path)
    if gf.characteract is None:
        raise MeteorError(f"{path}: no combo table (a file named characteract) in the folder")
    graph = load_combos(gf.characteract)
    names = _names(gf, number_)
    poses = move_list(graph, weapon=weapon, from_pose=from_pose, anger=anger)
    for entry in poses:
        entry["name"] = names.get(int(entry["pose"]), "")
        for m in entry["moves"]:
            m["name"] = names.get(m["pose"], "")
    return {"path": str(path), "characteract": str(gf.characteract), "character": number_, "weapon": weapon,
            "counts": {"poses": len(poses), "moves": sum(len(e["moves"]) for e in poses),
                       "links": len(list(graph.links()))},
            "problems": graph.problems, "poses": poses}


def _keys(m: Dict[str, Any]) -> str:
    picked = list(m["picked_by"]) + [f"air {k}" for k in m["picked_in_air_by"]]
    if picked:
        return " / ".join(picked)
    named = list(m["keys"]) + [f"air {k}" for k in m["air_keys"]]
    return f"({' / '.join(named)}: another move first)" if named else "-"


def run_combos(args: argparse.Namespace) -> int:
    if args.svg is not None:
        if args.svg.suffix.lower() != ".svg":
            raise MeteorError(f"--svg {args.svg}: the file name must end in .svg")
        if args.svg.exists() and not args.force:
            raise MeteorError(f"{args.svg}: exists; use --force to overwrite")
    rep = combo_report(args.folder, args.character, from_pose=args.from_pose, weapon=args.weapon, anger=args.anger)
    if args.svg is not None:
        from ..outputs.combo_svg import write_combo_svg  # graphviz: only when drawing
        write_combo_svg(rep, args.svg, overwrite=args.force)
    rows: List[Dict[str, Any]] = []
    for e in rep["poses"]:
        for m in e["moves"]:
            rows.append({"from": e["pose"], "from name": e["name"], "keys": _keys(m), "to": m["pose"],
                         "to name": m["name"], "row": "-" if m["row"] is None else m["row"]})
    c = rep["counts"]
    head = (f"{rep['characteract']}: {c['moves']} moves from {c['poses']} poses"
            + (f" ({rep['weapon']})" if rep["weapon"] else "") + (f"; drawn to {args.svg}" if args.svg else ""))
    human = head + "\n" + render(rows, ["from", "from name", "keys", "to", "to name", "row"])
    if rep["problems"]:
        human += "\n\n" + "\n".join(rep["problems"])
    emit(rep, args.json, human)
    return 0
