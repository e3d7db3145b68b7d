"""Subcommands. Each ``add_*`` registers one on the parser; each ``run_*`` does the work."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Callable, Dict, List

from ..errors import MeteorError
from ._table import emit as _emit
from ._table import render

REGISTRY: List[Callable[[Any], None]] = []


def command(fn: Callable[[Any], None]) -> Callable[[Any], None]:
    REGISTRY.append(fn)
    return fn


# info ----------------------------------------------------------------------------------
@command
def add_info(sub: Any) -> None:
    p = sub.add_parser("info", help="describe a game file or a game folder",
                       description="Counts of a .bnc/.skc/.amb/.pos file, or the characters of a game folder "
                                   "with the files found, what is missing and how many poses can play.")
    p.add_argument("path", type=Path, help="a .bnc, .skc, .amb or .pos file, or a game folder")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(func=run_info)


def file_info(path: Path) -> Dict[str, Any]:
    """The counts `info` reports for one file (public JSON contract)."""
    from .. import formats
    obj = formats.read(path)
    ext = path.suffix.lower()[1:]
    out: Dict[str, Any] = {"format": ext, "path": str(path)}
    if ext == "bnc":
        out.update(bones=obj.num_bones, dummies=obj.num_dummies)
    elif ext == "skc":
        out.update(vertices=sum(s.num_vertices for s in obj.skins),
                   triangles=sum(s.num_triangles for s in obj.skins),
                   materials=sum(len(s.materials) for s in obj.skins),
                   max_influences=max([s.max_influences for s in obj.skins] or [0]),
                   skins=len(obj.skins))
    elif ext == "amb":
        out.update(bones=obj.num_bones, dummies=obj.num_dummies, frames=obj.num_frames, fps=obj.fps,
                   first_frame=obj.first_frame if obj.num_frames else None,
                   last_frame=obj.last_frame if obj.num_frames else None)
    elif ext == "pos":
        out["poses"] = [{"id": p.id, "name": p.name, "source": p.source, "start": p.start, "end": p.end}
                        for p in obj.poses]
    return out


def folder_info(path: Path) -> Dict[str, Any]:
    from ..model.character import load_character
    from ..model.folder import GameFolder
    gf = GameFolder(path)
    chars = []
    for num, cf in gf.characters.items():
        entry: Dict[str, Any] = {"number": num, "files": cf.files(), "missing": gf.missing(num),
                                 "poses": None, "playable_poses": None, "notes": []}
        try:
            ch = load_character(gf, num, with_mesh=False)
            s = ch.summary()
            entry.update(poses=s["poses"], playable_poses=s["playable_poses"], notes=s["notes"])
        except MeteorError as e:
            entry["notes"] = [str(e)]
        chars.append(entry)
    return {"format": "folder", "path": str(path), "shared_amb": None if gf.shared_amb is None else str(gf.shared_amb),
            "textures": sorted({p.name for p in gf.textures.values()}), "characters": chars}


def run_info(args: argparse.Namespace) -> int:
    path: Path = args.path
    if path.is_dir():
        info = folder_info(path)
        rows = [{"character": c["number"], "poses": c["poses"], "playable": c["playable_poses"],
                 "missing": ", ".join(c["missing"]) or "-"} for c in info["characters"]]
        notes = [n for c in info["characters"] for n in c["notes"]]
        human = f"{path}: {len(rows)} character(s)\n" + render(rows, ["character", "poses", "playable", "missing"])
        if notes:
            human += "\n\n" + "\n".join(notes)
        _emit(info, args.json, human)
        return 0
    if not path.exists():
        raise MeteorError(f"{path}: no such file or folder")
    info = file_info(path)
    if info["format"] == "pos":
        human = f"{path}: {len(info['poses'])} poses\n" + render(info["poses"], ["id", "name", "source", "start", "end"])
    else:
        human = "\n".join(f"{k:15} {v}" for k, v in info.items())
    _emit(info, args.json, human)
    return 0


# poses ----------------------------------------------------------------------------------
@command
def add_poses(sub: Any) -> None:
    p = sub.add_parser("poses", help="list a character's poses with timing and whether they can play",
                       description="Every pose of character N: frames, duration in seconds (segment speeds "
                                   "applied), loop range, and whether its frames were found.")
    p.add_argument("folder", type=Path, help="game folder")
    p.add_argument("-c", "--character", type=int, required=True, metavar="N", help="character number")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(func=run_poses)


def pose_rows(folder: Path, number: int) -> List[Dict[str, Any]]:
    from ..model.character import load_character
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
    _emit(rows, args.json, human)
    return 0


# sample ---------------------------------------------------------------------------------
@command
def add_sample(sub: Any) -> None:
    from ..spaces import SPACES
    p = sub.add_parser("sample", help="world transform of every bone and dummy at a pose time or frame",
                       description="Sample character N at its rest pose, at time T of pose P, or at raw frame F "
                                   "of a source, and print the world (model-space) transform of every node.")
    p.add_argument("folder", type=Path, help="game folder")
    p.add_argument("-c", "--character", type=int, required=True, metavar="N")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--rest", action="store_true", help="the T-pose of the .bnc")
    g.add_argument("--pose", type=int, metavar="P", help="pose id (use with --time)")
    g.add_argument("--frame", type=int, metavar="F", help="raw frame number in a source (use with --source)")
    p.add_argument("--time", type=float, default=0.0, metavar="T", help="seconds into the pose (default 0)")
    p.add_argument("--source", type=int, choices=(0, 1), default=1,
                   help="frame source for --frame: 0 = character.amb, 1 = own .amb (default 1)")
    p.add_argument("--space", choices=SPACES, default="native", help="output space (default native)")
    p.add_argument("--scale", type=float, default=None, help="units per game unit for gltf/unity (default per space)")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(func=run_sample)


def run_sample(args: argparse.Namespace) -> int:
    from ..model.character import load_character
    from ..play.character import sample_world
    ch = load_character(args.folder, args.character, with_mesh=False)
    if args.rest:
        mode: Dict[str, Any] = {"rest": True}
    elif args.pose is not None:
        mode = {"pose": args.pose, "time": args.time}
    else:
        mode = {"frame": args.frame, "source": args.source}
    rot, pos = sample_world(ch, space=args.space, scale=args.scale, **mode)
    sk = ch.skeleton
    nodes: List[Dict[str, Any]] = [{"name": sk.names[i], "kind": sk.kinds[i],
              "parent": None if sk.parents[i] < 0 else sk.names[sk.parents[i]],
              "position": [float(x) for x in pos[i]], "rotation": [float(x) for x in rot[i]]}
             for i in range(sk.num_nodes)]
    out = {"space": args.space, "character": args.character, **mode, "nodes": nodes}
    rows = [{"name": n["name"], "kind": n["kind"], "parent": n["parent"],
             "position": " ".join(f"{v:9.3f}" for v in n["position"]),
             "rotation": " ".join(f"{v:8.5f}" for v in n["rotation"])} for n in nodes]
    _emit(out, args.json, render(rows, ["name", "kind", "parent", "position", "rotation"]))
    return 0
