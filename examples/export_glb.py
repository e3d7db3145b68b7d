"""Export one character to a GLB (skinned mesh, skeleton, one animation per playable pose).

    python examples/export_glb.py [GAME_FOLDER] [N] [OUT_DIR]

Defaults: the game data folder ($METEOR_DATA, else the generated sample character), character 0,
./out.  Without the shared character.amb only the poses of the character's own .amb play;
pass a folder that has it (e.g. one made by meteor_anim.synthetic.make_game_folder) for
all of them.  The same as ``meteor-anim export GAME_FOLDER -c N -o OUT_DIR``.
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
    out = Path(argv[3]) if len(argv) > 3 else Path("out")
    try:
        r = export_character(folder, number, out, ExportOptions(format="glb", root_motion="keep", force=True))
    except MeteorError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    for w in r.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(f"{r.paths[0]}: {r.animations} animations, {r.stats['joints']} joints, "
          f"{r.stats['primitives']} primitives, {r.bytes / 1e6:.1f} MB in {r.seconds:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
