#!/usr/bin/env python3
"""atheris (coverage-guided, ``fuzz/cover.py``) against the project's former blind mutation
engine on the same budget: ``python benchmarks/bench_fuzz.py --seconds 90 --json out.json``.

The blind engine is no longer in the tree (issue 29): it runs from a pinned earlier revision
(``--baseline REV``, default :data:`BLIND_REV`, the last with ``fuzz/engine.py``), extracted
into a scratch folder and imported from there in a child process (``benchmarks/baseline.py``).
Both fuzz the same reader with the same seeds (the real game files), the same property and
the same wall-clock budget per run, on the same machine, one after the other:

* ``bugs``: for each bug of ``fuzz/bugs.py`` (planted in the reader of both), seconds until
  the first failing input (``first_s``; ``null``: not found within the budget) and failing
  inputs per minute (``per_min``);
* ``lines``: lines of the reader's modules (``formats/<target>.py`` or ``formats/<target>/``,
  and ``formats/_text.py``)
  executed by all the inputs of one run, both measured by coverage.py in the run (the same
  tracer slows both alike).

Needs METEOR_DATA, atheris and coverage (the ``fuzz`` extra).  Keys: ``blind_rev``,
``seconds``, ``bugs`` {bug: {engine: {first_s, per_min, inputs}}}, ``lines``
{target: {engine: lines}}, ``inputs`` {target: {engine: inputs run}}.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Dict, List

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

import baseline  # noqa: E402

#: the last revision with the blind engine (fuzz/engine.py), before issue 29
BLIND_REV = "c84036d"
ENGINES = ("blind", "atheris")
LINE_FILES = ("formats/_text.py",)

#: the child that runs the pinned revision's blind engine (ARGS: target, seconds, bug, bugs, lines)
_BLIND = """
import importlib.util, time
from fuzz import engine
if ARGS["lines"]:
    import coverage
    cov = coverage.Coverage(data_file=None, source=[str(__import__("pathlib").Path(meteor_anim.__file__).parent)])
    cov.start()
if ARGS["bug"]:
    spec = importlib.util.spec_from_file_location("planted", ARGS["bugs"])
    planted = importlib.util.module_from_spec(spec); spec.loader.exec_module(planted)
    planted.plant(ARGS["bug"])
t0 = time.monotonic()
first = {}
def seen(f):
    first.setdefault(f.outcome.signature, round(time.monotonic() - t0, 2))
st = engine.fuzz(ARGS["target"], ARGS["seconds"], rng_seed=1, on_failure=seen)
out = {"inputs": st.mutants, "failing": st.failure_count, "first": first, "wall_s": st.wall}
if ARGS["lines"]:
    cov.stop()
    data = cov.get_data()
    from pathlib import Path
    pkg = Path(meteor_anim.__file__).parent
    out["lines"] = {str(Path(f).relative_to(pkg)): len(data.lines(f) or ()) for f in data.measured_files()}
emit(out)
"""


def blind(rev: str, target: str, seconds: float, bug: str = "", lines: bool = False) -> Dict[str, Any]:
    return baseline.run(rev, _BLIND, {"target": target, "seconds": seconds, "bug": bug, "lines": lines,
                                      "bugs": str(ROOT / "fuzz" / "bugs.py")}, timeout=600 + 4 * seconds)


def atheris_run(target: str, seconds: float, bug: str = "", lines: bool = False) -> Dict[str, Any]:
    from fuzz import cover
    extra = ["--fresh"] + (["--bug", bug] if bug else []) + (["--lines"] if lines else [])
    r = cover.run_slice(target, seconds, extra=extra)
    r["first"] = {sig: f["after_s"] for sig, f in r["failures"].items()}
    return r


def _count(lines: Dict[str, int], target: str) -> int:
    return sum(n for f, n in lines.items()
               if f in LINE_FILES or f == f"formats/{target}.py" or f.startswith(f"formats/{target}/"))


def main(argv: List[str] = None) -> int:  # type: ignore[assignment]
    from fuzz import bugs
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=90.0, help="budget of each run (default 90)")
    ap.add_argument("--baseline", default=BLIND_REV, help=f"revision of the blind engine (default {BLIND_REV})")
    ap.add_argument("--bugs", default=",".join(bugs.BUGS), help="planted bugs to time (comma-separated)")
    ap.add_argument("--lines", default="bnc,pos", help="targets whose coverage to compare")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    if not (math.isfinite(args.seconds) and 5 <= args.seconds <= 3600):
        ap.error("--seconds must be in 5..3600")
    res: Dict[str, Any] = {"blind_rev": baseline.commit(args.baseline)[:12], "seconds": args.seconds,
                           "bugs": {}, "lines": {}, "inputs": {}}
    for bug in [b for b in args.bugs.split(",") if b]:
        target = bugs.BUGS[bug][0].rsplit(".", 1)[1]
        row = res["bugs"][bug] = {}
        for eng in ENGINES:
            r = blind(args.baseline, target, args.seconds, bug) if eng == "blind" else atheris_run(target, args.seconds, bug)
            planted = [t for sig, t in r["first"].items() if "bugs.parse" in sig or "planted" in sig]
            row[eng] = {"first_s": min(planted) if planted else None,
                        "per_min": round(r["failing"] * 60 / args.seconds, 1), "inputs": r["inputs"]}
            print(f"{bug:14s} {eng:8s} first {row[eng]['first_s']} s, {row[eng]['per_min']} failing/min, "
                  f"{r['inputs']} inputs", flush=True)
    for target in [t for t in args.lines.split(",") if t]:
        res["lines"][target], res["inputs"][target] = {}, {}
        for eng in ENGINES:
            r = blind(args.baseline, target, args.seconds, lines=True) if eng == "blind" \
                else atheris_run(target, args.seconds, lines=True)
            res["lines"][target][eng] = _count(r["lines"], target)
            res["inputs"][target][eng] = r["inputs"]
            print(f"{target:6s} {eng:8s} {res['lines'][target][eng]} lines, {r['inputs']} inputs", flush=True)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1) + "\n")
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
