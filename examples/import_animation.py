"""Bring an animation back into the game: BVH (or glTF) -> new frames in p0.amb + a pose in P0.pos.

    python examples/import_animation.py [GAME_FOLDER] [OUT_DIR]

Exports the first playable pose of character 0 to BVH (standing in for a move made in
Blender), imports it back as a new pose appended to the character's own p0.amb, writes
OUT_DIR/p0.amb and OUT_DIR/P0.pos (the original table plus the new pose), and checks that
the new pose plays like the original.  The same as

    meteor-anim import-anim P0.bnc move.bvh -o OUT/p0.amb --append-to p0.amb --pos OUT/P0.pos --force
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

from meteor_anim import MeteorError, formats
from meteor_anim.inputs import import_files
from meteor_anim.model.character import load_character
from meteor_anim.model.clip import build_clip
from meteor_anim.outputs import ExportOptions
from meteor_anim.outputs.batch import export_character

from _data import DATA  # noqa: E402


def main(argv: list) -> int:
    folder = Path(argv[1]) if len(argv) > 1 else DATA
    out = Path(argv[2]) if len(argv) > 2 else Path("out")
    try:
        ch = load_character(folder, 0, with_mesh=False)
        pose = next(p for p in ch.playable_poses() if p.source == 1)     # frames in p0.amb
        bvh = export_character(folder, 0, out, ExportOptions(format="bvh", poses=[pose.id], force=True)).paths[0]
        files = ch.folder.character(0)                                     # p0.bnc, p0.amb, P0.pos found
        shutil.copyfile(files.pos, out / "P0.pos")                          # the table to add the pose to
        r = import_files(files.bnc, bvh, out / "p0.amb", pos=out / "P0.pos", append_to=files.amb,
                         name="imported move", force=True)
    except MeteorError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"{Path(bvh).name} -> {r['amb']}: frames {r['start']}..{r['end']} ({r['frames']} at {r['fps']} fps, "
          f"{r['mode']} rotations)")
    print(f"{r['pos']}: pose {r['pose']} #{r['name']}, loop {r['loop']}")
    # the new pose plays like the one it came from
    new = formats.read(out / "P0.pos").get(r["pose"])
    mine = build_clip(ch.skeleton, new, {1: formats.read(out / "p0.amb")})
    ref = ch.clip(pose.id)
    d = np.minimum(np.abs(mine.rotations - ref.rotations), np.abs(mine.rotations + ref.rotations)).max()
    print(f"pose {pose.id} vs imported pose {r['pose']}: {mine.num_keys} keys each, "
          f"largest rotation difference {d:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
