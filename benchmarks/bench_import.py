"""How fast the importer is.

    python benchmarks/bench_import.py          # a small table
    python benchmarks/bench_import.py --json   # one JSON line

Runs on a game folder built in a temporary directory (the real P0 files from
``$METEOR_DATA``, default ``../shared/meteor-data``, plus a synthetic ``character.amb``),
exported to GLB (every playable pose, ~480 animations, ~13 MB) and to BVH.

- ``import_glb_pose_s``: ``import_animation`` of one pose (295) from that GLB: read, decode
  what the import needs, sample, retarget, build the frames.  Median of 5 runs.
- ``pygltflib_load_s``: the baseline, measured in the same run: ``pygltflib.GLTF2().load``
  of the same file (what a reader decoding the whole document costs); one run.
- ``ratio_glb``: ``import_glb_pose_s / pygltflib_load_s`` (below 1: the import reads less
  than the whole document).
- ``import_bvh_pose_s``: one clip (pose 295) of the exported BVH with its sidecar; median of 5.
- ``bvh_parse_s`` and ``ratio_bvh``: parsing the whole BVH (baseline) and the import's
  share of it.

The script always exits 0: it is a report, not a test.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from meteor_anim import formats  # noqa: E402
from meteor_anim.inputs import bvh, import_animation  # noqa: E402
from meteor_anim.outputs import ExportOptions  # noqa: E402
from meteor_anim.outputs.batch import export_character  # noqa: E402
from meteor_anim.synthetic import make_game_folder  # noqa: E402

POSE = "295"


def data_dir() -> Path:
    return Path(os.environ.get("METEOR_DATA", ROOT / ".." / "shared" / "meteor-data")).resolve()


def _median(fn, runs: int = 5) -> float:
    fn()
    ts = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    src = data_dir()
    with tempfile.TemporaryDirectory(prefix="meteor-bench-import-") as td:
        game = make_game_folder(src, Path(td) / "game", characters=(0,))
        out = Path(td) / "out"
        glb = Path(export_character(game, 0, out, ExportOptions()).paths[0])
        bvh_path = Path(export_character(game, 0, out, ExportOptions(format="bvh")).paths[0])
        bnc = formats.read(game / "P0.bnc")
        t_glb = _median(lambda: import_animation(bnc, glb, animation=POSE))
        import pygltflib
        t = time.perf_counter()
        pygltflib.GLTF2().load(str(glb))
        t_load = time.perf_counter() - t
        t_bvh = _median(lambda: import_animation(bnc, bvh_path, animation=POSE))
        data = bvh_path.read_bytes()
        t_parse = _median(lambda: bvh.parse(data, "p0.bvh"))
        res = {"import_glb_pose_s": round(t_glb, 4), "pygltflib_load_s": round(t_load, 4),
               "ratio_glb": round(t_glb / t_load, 4), "import_bvh_pose_s": round(t_bvh, 4),
               "bvh_parse_s": round(t_parse, 4), "ratio_bvh": round(t_bvh / t_parse, 4),
               "glb_bytes": glb.stat().st_size, "bvh_bytes": len(data), "cpus": os.cpu_count()}
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:<20} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
