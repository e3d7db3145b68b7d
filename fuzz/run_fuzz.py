#!/usr/bin/env python3
"""Long fuzzing run on demand: ``python fuzz/run_fuzz.py --minutes 30``.

Cycles through the targets (``fuzz/targets.py``: the four readers, ``meteor_anim.read``,
the importers' bvh and gltf readers, scripts, scenes, world meshes, the pipeline and the
picture/MP4 writers) in slices of atheris (``fuzz/cover.py``), each slice in its own process
with a new libFuzzer seed and the working corpus it grew before (under
``$METEOR_FUZZ_CACHE``, outside the repository: it holds game bytes).  Every new failure of a
reader is minimized and written to ``tests/fuzz/corpus/<target>/`` -- as bytes when it shrinks
to at most 512 bytes, else as a JSON recipe of edits over the named game file, so no game
data lands in the repository -- where ``pytest tests/fuzz`` replays it from then on; the
other targets' failures are printed with their input.  Failures that cannot be fixed yet go
into corpus/xfail.txt by hand.  Exit status: 0 when nothing failed, 1 otherwise, 2 when
a target has no seeds (METEOR_DATA unset).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Dict

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fuzz.cover import NAMES, run_slice  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="total wall time (default 10)")
    ap.add_argument("--targets", default=",".join(NAMES), help=f"comma-separated subset of {','.join(NAMES)}")
    ap.add_argument("--seed", type=int, default=int(time.time()) & 0xFFFF,
                    help="first libFuzzer seed (default: from the clock; printed for replay)")
    ap.add_argument("--slice", type=float, default=60.0, help="seconds per target before switching")
    ap.add_argument("--no-save", action="store_true", help="report failures, write nothing")
    ap.add_argument("--json", type=Path, help="write the per-target numbers here")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.minutes) and 0 < args.minutes <= 24 * 60):
        ap.error("--minutes must be in (0, 1440]")
    if not (math.isfinite(args.slice) and 1 <= args.slice <= 3600):
        ap.error("--slice must be in 1..3600")
    targets = [t for t in args.targets.split(",") if t]
    bad = [t for t in targets if t not in NAMES]
    if bad:
        ap.error(f"unknown target(s): {', '.join(bad)}")
    print(f"seed: {args.seed}  minutes: {args.minutes:g}", flush=True)

    totals: Dict[str, Dict[str, Any]] = {t: {"inputs": 0, "accepted": 0, "rejected": 0, "failing": 0,
                                             "failures": {}, "saved": [], "cov": 0} for t in targets}
    deadline = time.monotonic() + args.minutes * 60
    rnd = 0
    while time.monotonic() < deadline:
        for t in targets:
            left = deadline - time.monotonic()
            if left <= 1:
                break
            r = run_slice(t, min(args.slice, left), seed=args.seed * 1000 + rnd,
                          extra=[] if args.no_save else ["--save"])
            if r["exit"] == 2:
                print(f"error: no seeds for {t} (set METEOR_DATA)", file=sys.stderr)
                return 2
            tot = totals[t]
            for key in ("inputs", "accepted", "rejected", "failing"):
                tot[key] += r[key]
            tot["cov"] = max(tot["cov"], r["cov"])
            tot["saved"] += r["saved"]
            for sig, f in r["failures"].items():
                tot["failures"].setdefault(sig, f)
            print(f"{t}: {r['inputs']} inputs ({r['accepted']} accepted, {r['rejected']} rejected), "
                  f"cov {r['cov']}, {len(r['failures'])} distinct failures", flush=True)
            for sig, f in r["failures"].items():
                print(f"  FAIL {t}: {sig}: {f['detail'][:200]}" + (f" input {f['hex']}" if f.get("hex") else ""))
        rnd += 1
    print("\n== totals ==")
    for t, tot in totals.items():
        print(f"{t}: {tot['inputs']} inputs, cov {tot['cov']}, {len(tot['failures'])} distinct failures")
    saved = [p for tot in totals.values() for p in tot["saved"]]
    if saved:
        print("\nnew regression cases:\n" + "\n".join(f"  {p}" for p in saved))
    if args.json:
        args.json.write_text(json.dumps({"seed": args.seed, "targets": totals}, indent=1) + "\n")
    return 1 if any(tot["failures"] for tot in totals.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
