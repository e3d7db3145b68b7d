#!/usr/bin/env python3
"""Long fuzzing run on demand: ``python fuzz/run_fuzz.py --minutes 30``.

Cycles through the readers (bnc, skc, amb, pos, the ``meteor_anim.read`` dispatch, and the
importers' bvh and gltf readers) in slices, each slice with a new RNG seed, mutating the
real game files (or exports made from them) found through
METEOR_DATA (see fuzz/engine.py for the mutators and the property).  Every new
failure is minimized and written to ``tests/fuzz/corpus/<target>/`` -- as bytes when it
shrinks to at most 512 bytes, else as a JSON recipe of edits over the named game file,
so no game data lands in the repository -- where ``pytest tests/fuzz`` replays it from
then on.  Failures in readers that cannot be fixed yet go into corpus/xfail.txt by hand.

This is the project's own mutation engine (atheris is not a dependency; see
docs/robustness.md).  Exit status: 0 when nothing failed, 1 otherwise.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fuzz import engine  # noqa: E402


def _existing_slugs() -> set:
    return {p.name.rsplit("-", 1)[0] for p in engine.corpus_cases()}


def _merge(total: engine.Stats, st: engine.Stats) -> None:
    total.mutants += st.mutants
    total.accepted += st.accepted
    total.rejected += st.rejected
    total.traced += st.traced
    total.failure_count += st.failure_count
    total.wall += st.wall
    total.seeds = st.seeds
    for sig, f in st.failures.items():
        total.failures.setdefault(sig, f)
    if st.slowest > total.slowest:
        total.slowest, total.slowest_desc = st.slowest, st.slowest_desc
    if st.max_peak > total.max_peak:
        total.max_peak, total.max_peak_size = st.max_peak, st.max_peak_size
    total.max_ratio = max(total.max_ratio, st.max_ratio)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="total wall time (default 10)")
    ap.add_argument("--targets", default=",".join(engine.TARGETS),
                    help=f"comma-separated subset of {','.join(engine.TARGETS)}")
    ap.add_argument("--seed", type=int, default=int(time.time()) & 0xFFFF,
                    help="first RNG seed (default: from the clock; printed for replay)")
    ap.add_argument("--slice", type=float, default=60.0, help="seconds per target before switching")
    ap.add_argument("--minimize-seconds", type=float, default=60.0)
    ap.add_argument("--no-save", action="store_true", help="report failures, write nothing")
    ap.add_argument("--json", type=Path, help="write the per-target numbers here")
    args = ap.parse_args(argv)

    targets = [t for t in args.targets.split(",") if t]
    bad = [t for t in targets if t not in engine.TARGETS]
    if bad:
        ap.error(f"unknown target(s): {', '.join(bad)}")
    print(f"data: {engine.data_dir()}  seed: {args.seed}  minutes: {args.minutes:g}", flush=True)
    for t in targets:
        if not engine.load_seeds(t):
            print(f"error: no seed files for {t} under {engine.data_dir()}/characters "
                  "(set METEOR_DATA)", file=sys.stderr)
            return 2

    totals = {t: engine.Stats(t) for t in targets}
    saved = []
    slugs = _existing_slugs()

    def keep(f: engine.Failure) -> None:
        print(f"  FAIL {f.target}: {f.outcome.signature}: {f.outcome.detail[:200]} "
              f"[seed {f.seed}, {'+'.join(f.mutators)}]", flush=True)
        if args.no_save or engine._slug(f.outcome.signature) in slugs:
            return
        p = engine.save_failure(f, minimize_seconds=args.minimize_seconds)
        slugs.add(engine._slug(f.outcome.signature))
        saved.append(p)
        print(f"       kept as {p.relative_to(ROOT)}", flush=True)

    deadline = time.monotonic() + args.minutes * 60
    rnd = 0
    while time.monotonic() < deadline:
        for t in targets:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            st = engine.fuzz(t, min(args.slice, left), rng_seed=args.seed * 1000 + rnd, on_failure=keep)
            _merge(totals[t], st)
            print(st.summary(), flush=True)
        rnd += 1

    print("\n== totals ==")
    out = {}
    for t, st in totals.items():
        print(st.summary())
        out[t] = {"mutants": st.mutants, "accepted": st.accepted, "rejected": st.rejected,
                  "failures": st.failure_count, "distinct_failures": sorted(st.failures),
                  "slowest_cpu_s": round(st.slowest, 4), "slowest_input": st.slowest_desc,
                  "max_peak_bytes": st.max_peak, "max_peak_input_bytes": st.max_peak_size,
                  "max_peak_ratio_64k": round(st.max_ratio, 2), "traced": st.traced,
                  "wall_s": round(st.wall, 1)}
    if saved:
        print("\nnew regression cases:\n" + "\n".join(f"  {p.relative_to(ROOT)}" for p in saved))
    if args.json:
        args.json.write_text(json.dumps({"seed": args.seed, "targets": out}, indent=1) + "\n")
    return 1 if any(st.failures for st in totals.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
