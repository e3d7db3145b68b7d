"""``meteor-anim import-anim``: an animation from glTF/GLB or BVH into the game's .amb and .pos."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ._table import emit
from .args import POSE_ID, number

def _fps(text: str) -> int:
    from ..formats.amb import MAX_FPS
    return int(number(int, 1, MAX_FPS, "--fps")(text))


def register(sub: Any) -> None:
    p = sub.add_parser(
        "import-anim", help="import a glTF/GLB or BVH animation into .amb frames and a .pos pose",
        description="Read one animation of ANIM (glTF/GLB or BVH), move the skeleton of SKELETON.bnc with it "
                    "(joints matched by name, or by --bone-map), sample it at the .amb's frame rate and write "
                    "the frames to OUT.amb, and with --pos a pose that plays them.",
        epilog="A file exported by meteor-anim carries its pose's timing table (loop, Blend/Action speeds, "
               "Attack, NextPose and Drag windows, link, effect) into the new pose, every frame number moved by "
               "the same offset; --name and --fps override the file. Conventions (axes, scale, rest poses, "
               "root motion) are in docs/authoring.md.")
    p.add_argument("skeleton", type=Path, metavar="SKELETON.bnc", help="the character's skeleton")
    p.add_argument("animation_file", type=Path, metavar="ANIM", help="a .glb, .gltf or .bvh file")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="OUT.amb",
                   help="the .amb to write (with --append-to: the existing frames, then the new ones)")
    p.add_argument("--pos", type=Path, default=None, metavar="OUT.pos",
                   help="also write a pose table holding the new pose (an existing table, with --force, gets "
                        "the pose added and keeps every other pose byte for byte)")
    p.add_argument("--pose-id", type=POSE_ID, default=None, metavar="N",
                   help="id of the new pose (default: one past the highest in OUT.pos, else 0)")
    p.add_argument("--name", default=None, metavar="NAME",
                   help="pose name, written in the table's codec (Big5 unless the table uses GBK)")
    p.add_argument("--animation", default=None, metavar="NAME_OR_INDEX",
                   help="which animation of ANIM: its name, else its index (default: the first)")
    p.add_argument("--append-to", type=Path, default=None, metavar="EXISTING.amb",
                   help="keep every frame of this .amb and number the new ones after its last")
    p.add_argument("--bone-map", type=Path, default=None, metavar="MAP.json",
                   help='JSON object {"source joint": "skeleton node" or null} for rigs with other names')
    p.add_argument("--fps", type=_fps, default=None, metavar="30",
                   help="frame rate of a new .amb (default 30; with --append-to, the file's own)")
    p.add_argument("--force", action="store_true", help="replace OUT.amb / OUT.pos if they exist")
    p.set_defaults(func=run_import_anim)


def run_import_anim(args: argparse.Namespace) -> int:
    from ..inputs import import_files
    r = import_files(args.skeleton, args.animation_file, args.out, pos=args.pos, pose_id=args.pose_id,
                     name=args.name, animation=args.animation, append_to=args.append_to, bone_map=args.bone_map,
                     fps=args.fps, force=args.force)
    for w in r["warnings"]:
        print(f"meteor-anim: warning: {w}", file=sys.stderr)
    loop = f", loop {r['loop'][0]}..{r['loop'][1]}" if r["loop"] else ""
    lines = [f"{args.animation_file.name} [{r['animation']}] -> {r['frames']} frames at {r['fps']} fps "
             f"({r['format']}, {'rest-relative' if r['mode'] == 'rest' else 'local'} rotations, "
             f"{r['scale']:g} file units per game unit"
             f"{', root motion on d_base' if r['root_motion'] else ''})",
             f"{r['amb']}: frames {r['start']}..{r['end']}" + (f" appended to {r['appended_to']}" if r["appended_to"]
                                                              else "")]
    if r["pos"]:
        name = f" #{r['name']}" if r["name"] else ""
        lines.append(f"{r['pos']}: pose {r['pose']}{name}, source {r['source']}, frames {r['start']}..{r['end']}"
                     f"{loop}" + (" (replaced)" if r["replaced_pose"] else ""))
    if r["frame_offset"] is not None:
        lines.append(f"carried from the pose table (version {r['table_version']}): {', '.join(r['carried'])}; "
                     f"frames moved by {r['frame_offset']:+d}")
    elif r["carried"]:
        lines.append(f"from the file's markers: {', '.join(r['carried'])}")
    lines.append(f"{r['mapped']} nodes moved; " + (f"{len(r['unmapped'])} keep their rest pose: "
                                                  f"{', '.join(r['unmapped'])}" if r["unmapped"] else "none at rest"))
    if r["unused"]:
        lines.append(f"joints of {args.animation_file.name} not used: {', '.join(r['unused'])}")
    emit(r, False, "\n".join(lines))
    return 0
