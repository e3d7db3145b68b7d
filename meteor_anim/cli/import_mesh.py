"""``meteor-anim import-mesh``: a skinned glTF/GLB mesh into the game's .skc."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ._table import emit
from .args import number


def register(sub: Any) -> None:
    p = sub.add_parser(
        "import-mesh", help="import a skinned glTF/GLB mesh into a .skc for a character's skeleton",
        description="Read the first skinned mesh of MODEL (glTF/GLB), pose it at the file's rest, bind its weights "
                    "to the bones of SKELETON.bnc by name and write OUT.skc in the game's layout.",
        epilog="A mesh exported by meteor-anim comes back as the same .skc (its material table, skins, header and "
               "triangle order are kept in the GLB's mesh extras). A vertex keeps at most --max-influences "
               "weights (the game's meshes use up to 5): the smallest are dropped and the rest renormalised, with "
               "a note. The .skc stores no normals (they are computed from the triangles). See docs/blender.md.")
    p.add_argument("skeleton", type=Path, metavar="SKELETON.bnc", help="the character's skeleton")
    p.add_argument("model", type=Path, metavar="MODEL.glb", help="a .glb or .gltf holding a skinned mesh")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="OUT.skc", help="the .skc to write")
    p.add_argument("--max-influences", type=number(int, 1, 32, "--max-influences"), default=5, metavar="5",
                   help="most bone weights a vertex keeps (1..32; default 5, the game's)")
    p.add_argument("--force", action="store_true", help="replace OUT.skc if it exists")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run_import_mesh)


def run_import_mesh(args: argparse.Namespace) -> int:
    from ..inputs.gltf_mesh import import_mesh_files
    r = import_mesh_files(args.skeleton, args.model, args.out, force=args.force, max_influences=args.max_influences)
    for n in r["notes"]:
        print(f"meteor-anim: note: {n}", file=sys.stderr)
    text = (f"{args.model.name} -> {r['skc']}: {r['skins']} skin(s), {r['vertices']} vertices, {r['triangles']} "
            f"triangles, {r['materials']} materials, up to {r['max_influences']} influences"
            + (f"; textures {', '.join(r['textures'])}" if r["textures"] else ""))
    emit(r, args.json, text)
    return 0
