"""Export files meant for editing, and resume an export: a .gltf with its .bin and PNG
textures beside it, one BVH per pose, and ``skip_existing`` keeping what is already done.

    python examples/export_for_editing.py [GAME_FOLDER] [N] [OUT_DIR]

The same as ``meteor-anim export GAME_FOLDER -c N -o OUT_DIR --format gltf --separate``,
``... --format bvh --split`` and ``... --skip-existing`` (docs/export.md).
"""
from __future__ import annotations

import sys
from pathlib import Path

from meteor_anim import MeteorError
from meteor_anim.outputs import ExportOptions
from meteor_anim.outputs.batch import export_character

from _data import DATA  # noqa: E402


def main(argv: list) -> int:
    folder = Path(argv[1]) if len(argv) > 1 else DATA
    number = int(argv[2]) if len(argv) > 2 else 0
    out = Path(argv[3]) if len(argv) > 3 else Path("out") / "edit"
    try:
        sep = export_character(folder, number, out, ExportOptions(format="gltf", separate=True, force=True))
        print(f"{sep.animations} animations in {len(sep.paths)} files you can edit:")
        for p in sep.paths:
            print(f"  {Path(p).name}  {Path(p).stat().st_size} bytes")
        split = export_character(folder, number, out, ExportOptions(format="bvh", split=True, force=True))
        print(f"{split.animations} poses, one BVH each: {', '.join(Path(p).name for p in split.paths[:4])} ...")
        # run again with skip_existing: every file is complete, nothing is written
        again = export_character(folder, number, out, ExportOptions(format="bvh", split=True, skip_existing=True))
        print(f"again with skip_existing: skipped={again.skipped}, {len(again.kept)} complete files kept")
    except MeteorError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
