"""Export some poses of one character to BVH (30 fps, Y up, metres) for Blender.

    python examples/export_bvh.py [GAME_FOLDER] [N] [POSES] [OUT_DIR]

POSES is a list like ``0,3,10-20`` (default: every playable pose).  Writes OUT_DIR/pN.bvh
and OUT_DIR/pN.bvh.json (which frames belong to which pose).  In Blender: File > Import >
Motion Capture (.bvh) with the default Forward -Z / Up Y.  The same as
``meteor-anim export GAME_FOLDER -c N -o OUT_DIR --format bvh --poses POSES``.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from meteor_anim import MeteorError
from meteor_anim.outputs import ExportOptions, parse_pose_list
from meteor_anim.outputs.batch import export_character

from _data import DATA  # noqa: E402


def main(argv: list) -> int:
    folder = Path(argv[1]) if len(argv) > 1 else DATA
    number = int(argv[2]) if len(argv) > 2 else 0
    poses = parse_pose_list(argv[3]) if len(argv) > 3 and argv[3] != "all" else None
    out = Path(argv[4]) if len(argv) > 4 else Path("out")
    try:
        r = export_character(folder, number, out, ExportOptions(format="bvh", poses=poses, force=True))
    except MeteorError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    side = json.loads(Path(r.paths[1]).read_text(encoding="utf-8"))
    print(f"{r.paths[0]}: {side['frames']} frames at {side['fps']} fps, {len(side['clips'])} poses")
    for c in side["clips"][:10]:
        last = c["first_frame"] + c["frames"] - 1
        print(f"  pose {c['id']:>4} {c['name'] or '':<12} frames {c['first_frame']}..{last}")
    if len(side["clips"]) > 10:
        print(f"  ... and {len(side['clips']) - 10} more (see {Path(r.paths[1]).name})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
