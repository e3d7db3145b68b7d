"""How fast the exporters are.

    python benchmarks/bench_export.py          # a small table
    python benchmarks/bench_export.py --json   # one JSON line

Everything runs on a game folder built in a temporary directory with the project's
writers: the real P0/P1 files from ``$METEOR_DATA`` (default ``../shared/meteor-data``)
plus a synthetic 17,071-frame ``character.amb``, so every source-0 pose of P0 can play.

- ``export_p0_s``: ``export_character`` of P0 to GLB with every playable pose (~480
  animations): load the character, build the clips, build the document, write the file
  (atomically, fsync included).  Median of 5 runs after one warm-up run in this process
  (the warm-up pays for imports, the texture conversion cache and the page cache of
  ``character.amb``, as a second export in the same session would).  Target <= 1 s.
- ``export_p0_bvh_s``: the same with ``--format bvh`` (30 fps resampling), for reference.
- ``all_jobs1_s`` / ``all_jobs2_s``: ``export_folder`` (what ``--all`` runs) on a
  20-character folder (copies of P0/P1 as p0..p19 written by our writers, all poses),
  with one worker (in-process) and with a pool of two.  One run each, wall time.
- ``p0_animations``, ``p0_glb_bytes``, ``cpus``: context for the figures.

The script always exits 0: it is a report, not a test.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from meteor_anim import formats  # noqa: E402
from meteor_anim.model.folder import GameFolder  # noqa: E402
from meteor_anim.outputs import ExportOptions  # noqa: E402
from meteor_anim.outputs.batch import export_character, export_folder  # noqa: E402
from meteor_anim.synthetic import make_game_folder  # noqa: E402

CHARACTERS = 20


def data_dir() -> Path:
    return Path(os.environ.get("METEOR_DATA", ROOT / ".." / "shared" / "meteor-data")).resolve()


def twenty(src: Path, dst: Path) -> Path:
    """A folder of CHARACTERS characters: p{k} is a copy of P0 (k even) or P1 (k odd)."""
    dst.mkdir(parents=True)
    gf = GameFolder(src)
    for k in range(CHARACTERS):
        n = k % 2
        cf = gf.character(n)
        for p in [cf.bnc, cf.pos, cf.amb, *cf.skc.values()]:
            name = p.name.lower().replace(f"p{n}", f"p{k}", 1)
            formats.write(formats.read(p), dst / name)
    shutil.copytree(src / "textures", dst / "textures")
    os.link(src / "character.amb", dst / "character.amb")
    return dst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    src = data_dir()
    result = {"export_p0_s": None, "export_p0_bvh_s": None, "all_jobs1_s": None, "all_jobs2_s": None,
              "p0_animations": None, "p0_glb_bytes": None, "cpus": os.cpu_count()}
    if not (src / "characters").is_dir():
        result["error"] = f"no game data at {src} (set METEOR_DATA)"
    else:
        with tempfile.TemporaryDirectory(prefix="bench_export_") as tmp:
            tmp = Path(tmp)
            game = make_game_folder(src, tmp / "game")
            out = tmp / "out"
            for fmt, key in (("glb", "export_p0_s"), ("bvh", "export_p0_bvh_s")):
                opts = ExportOptions(format=fmt, force=True)
                r = export_character(game, 0, out, opts)   # warm-up
                times = []
                for _ in range(args.runs):
                    t0 = time.perf_counter()
                    r = export_character(game, 0, out, opts)
                    times.append(time.perf_counter() - t0)
                result[key] = round(statistics.median(times), 3)
                if fmt == "glb":
                    result["p0_animations"] = r.animations
                    result["p0_glb_bytes"] = r.bytes
            folder = twenty(game, tmp / "twenty")
            for jobs, key in ((1, "all_jobs1_s"), (2, "all_jobs2_s")):
                dest = tmp / f"all{jobs}"
                t0 = time.perf_counter()
                res = export_folder(folder, dest, ExportOptions(force=True), jobs=jobs)
                result[key] = round(time.perf_counter() - t0, 3)
                if res.failures:
                    result.setdefault("failures", []).extend(f"p{f.number}: {f.error}" for f in res.failures)
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:18} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
