"""How long ``meteor-anim demo`` takes on a fresh install, on one core.

    python benchmarks/bench_demo.py          # a small table
    python benchmarks/bench_demo.py --json   # one JSON line

Each run is a new process (``python -m meteor_anim demo --out TMP``) with an empty numba
cache (``NUMBA_CACHE_DIR`` in a temporary folder, as after ``pip install``), one numba
thread and, where ``taskset`` exists, pinned to one core.

- ``demo_s`` / ``demo_cpu_s``: the command as shipped (wall / CPU seconds); goal <= 30 s.
- ``numba_cold_s``: the same steps on the compiled-kernel backend (the baseline, measured
  in this run): what the demo would cost if it did not choose the numpy backend.
- ``ratio_vs_numba_cold``: ``demo_s / numba_cold_s`` (below 1: the choice pays).

The script always exits 0: it is a report, not a test.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 30.0


def _run(code: str) -> tuple:
    tmp = Path(tempfile.mkdtemp(prefix="bench-demo-"))
    try:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp / "numba"), "NUMBA_NUM_THREADS": "1",
               "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
        cmd = [sys.executable, "-c", code, str(tmp / "out")]
        if shutil.which("taskset"):
            cmd = ["taskset", "-c", "0"] + cmd
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        r = subprocess.run(cmd, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if r.returncode != 0:
            raise RuntimeError(r.stderr[-2000:])
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return wall, cpu
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


SHIPPED = "import sys; from meteor_anim.cli.main import main; sys.exit(main(['demo', '--out', sys.argv[1]]))"
NUMBA = ("import sys; from meteor_anim.cli.demo import run_demo; "
         "run_demo(sys.argv[1], progress=lambda s: None, backend='numba')")


def main(argv: list) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    demo_s, demo_cpu = _run(SHIPPED)
    numba_s, numba_cpu = _run(NUMBA)
    res = {"demo_s": round(demo_s, 2), "demo_cpu_s": round(demo_cpu, 2), "numba_cold_s": round(numba_s, 2),
           "numba_cold_cpu_s": round(numba_cpu, 2), "ratio_vs_numba_cold": round(demo_s / numba_s, 3),
           "goal_s": GOAL_S, "within_goal": demo_s <= GOAL_S, "cpus": os.cpu_count()}
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:22} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
