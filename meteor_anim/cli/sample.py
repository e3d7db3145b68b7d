"""``meteor-anim sample``: the world transform of every node at a pose time, a raw frame or rest."""
from __future__ import annotations

import argparse
from typing import Any, Dict, List

from ._table import emit, render
from .args import FRAME, POSE_ID, SPACE_CHOICES, add_character, add_folder, add_json, needs, number, positive

__all__ = ["register"]


def register(sub: Any) -> None:
    p = sub.add_parser("sample", help="world transform of every bone and dummy at a pose time or frame",
                       description="Sample character N at its rest pose, at time T of pose P, or at raw frame F "
                                   "of a source, and print the world (model-space) transform of every node.")
    add_folder(p)
    add_character(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--rest", action="store_true", help="the T-pose of the .bnc")
    g.add_argument("--pose", type=POSE_ID, metavar="P", help="pose id (use with --time)")
    g.add_argument("--frame", type=FRAME, metavar="F", help="raw frame number in a source (use with --source)")
    p.add_argument("--time", type=number(float, 0.0, 3600.0, "--time"), default=None, metavar="T",
                   help="seconds into the pose (default 0; loops wrap at the game's loop)")
    p.add_argument("--source", type=int, choices=(0, 1), default=None,
                   help="frame source for --frame: 0 = character.amb, 1 = own .amb (default 1)")
    p.add_argument("--space", choices=SPACE_CHOICES, default="native", metavar="SPACE",
                   help="output space: %(choices)s (default native)")
    p.add_argument("--scale", type=positive, default=None,
                   help="units per game unit for --space gltf/unity (default per space)")
    add_json(p)
    p.set_defaults(func=run_sample, rules=[needs("--time", "--pose"), needs("--source", "--frame"),
                                           needs("--scale", "--space=gltf", "--space=unity")])


def run_sample(args: argparse.Namespace) -> int:
    from ..model.character import load_character
    from ..play.character import sample_world
    ch = load_character(args.folder, args.character, with_mesh=False)
    if args.rest:
        mode: Dict[str, Any] = {"rest": True}
    elif args.pose is not None:
        from ._time import note_time
        t = 0.0 if args.time is None else args.time
        mode = {"pose": args.pose, "time": t, "time_used": round(note_time(ch, args.pose, t), 9)}
    else:
        mode = {"frame": args.frame, "source": 1 if args.source is None else args.source}
    rot, pos = sample_world(ch, space=args.space, scale=args.scale, **{k: v for k, v in mode.items() if k != "time_used"})
    sk = ch.skeleton
    nodes: List[Dict[str, Any]] = [{"name": sk.names[i], "kind": sk.kinds[i],
              "parent": None if sk.parents[i] < 0 else sk.names[sk.parents[i]],
              "position": [float(x) for x in pos[i]], "rotation": [float(x) for x in rot[i]]}
             for i in range(sk.num_nodes)]
    out = {"space": args.space, "character": args.character, **mode, "nodes": nodes}
    rows = [{"name": n["name"], "kind": n["kind"], "parent": n["parent"],
             "position": " ".join(f"{v:9.3f}" for v in n["position"]),
             "rotation": " ".join(f"{v:8.5f}" for v in n["rotation"])} for n in nodes]
    emit(out, args.json, render(rows, ["name", "kind", "parent", "position", "rotation"]))
    return 0
