#!/usr/bin/env python3
"""Coverage-guided fuzzing of one target with atheris (libFuzzer for Python):
``python -m fuzz.cover pos --seconds 60``.

The target's package is imported instrumented (its numba kernels are not: compiled code
has no Python lines to cover), libFuzzer starts from the target's seeds plus the working
corpus it grew before, and every input goes through the target's property
(:mod:`fuzz.targets`, :mod:`fuzz.harness`).  A failing input does not stop the run: it is
counted under its signature (the first of each kept, with the time it was found), and
with ``--save`` a reader target's failure is written to ``tests/fuzz/corpus/<target>/``
(bytes when it minimizes to 512 or fewer, else a recipe of edits over the closest seed).
The last line on stdout, and ``--report FILE``, is a JSON summary: inputs run, accepted,
rejected, failures, libFuzzer's coverage count (``cov``, edges) and features (``ft``).

Mutation: half of the mutants are libFuzzer's own (byte-level, guided by the comparisons
the instrumented code made), half the project's format-aware mutators
(:func:`fuzz.harness.mutate`: huge counts, nesting, long lines, keywords), a quarter of
them made from a seed rather than from the corpus entry (:data:`RESTART`);
``--mutator libfuzzer|project`` uses one kind only (to measure them apart; ``libfuzzer``
is atheris as it comes, no custom mutator at all).

The working corpus (inputs that reached new coverage) holds game bytes, so it lives outside
the repository: ``$METEOR_FUZZ_CACHE/<target>`` (default ``~/.cache/meteor-anim/fuzz``);
``--fresh`` starts from the seeds alone (what a measurement wants).
"""
from __future__ import annotations

import argparse
import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

NAMES = ("bnc", "skc", "amb", "pos", "gmb", "gmc", "des", "characteract", "read", "bvh", "gltf", "script", "scene",
         "world", "pipeline", "movie")
MUTATORS = ("both", "libfuzzer", "project")
#: the share of mutants made from a seed instead of the corpus entry libFuzzer picked: its
#: corpus fills with broken files (every new error path is new coverage), and a reader's
#: deeper paths start from files it accepts
RESTART = 0.25


def cache_dir() -> Path:
    return Path(os.environ.get("METEOR_FUZZ_CACHE", Path.home() / ".cache" / "meteor-anim" / "fuzz"))


def compiled_modules() -> List[str]:
    """The package's modules that hold numba kernels (left uninstrumented: numba compiles
    from the bytecode, which must not call atheris's counters)."""
    out = []
    for p in sorted((ROOT / "meteor_anim").rglob("*.py")):
        text = p.read_text("utf-8")
        if "numba" in text or "njit" in text or "llvmlite" in text:
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out.append(".".join(parts))
    return out


def _import_all(packages: List[str]) -> None:
    import importlib
    import pkgutil
    for name in packages:
        mod = importlib.import_module(name)
        for info in pkgutil.walk_packages(getattr(mod, "__path__", []), name + "."):
            if ".viewer" in info.name:
                continue
            importlib.import_module(info.name)


def line_counter(root: Path = ROOT):
    """Start coverage.py on ``root/meteor_anim``; the returned call stops it and gives
    {path under meteor_anim: lines executed} (how bench_fuzz compares two fuzzers)."""
    import coverage
    pkg = root / "meteor_anim"
    cov = coverage.Coverage(data_file=None, source=[str(pkg)])
    cov.start()

    def stop() -> Dict[str, int]:
        cov.stop()
        data = cov.get_data()
        return {str(Path(f).relative_to(pkg)): len(data.lines(f) or ()) for f in data.measured_files()
                if Path(f).is_relative_to(pkg)}
    return stop


class Run:
    """What one campaign saw (written as JSON when libFuzzer exits)."""

    def __init__(self, target: str, mutator: str) -> None:
        self.target, self.mutator = target, mutator
        self.t0 = time.monotonic()
        self.inputs = self.accepted = self.rejected = self.failing = 0
        self.failures: Dict[str, Dict[str, Any]] = {}
        self.saved: List[str] = []
        self.slowest = 0.0

    def summary(self) -> Dict[str, Any]:
        return {"target": self.target, "mutator": self.mutator, "inputs": self.inputs, "accepted": self.accepted,
                "rejected": self.rejected, "failing": self.failing, "failures": self.failures,
                "saved": self.saved, "slowest_cpu_s": round(self.slowest, 4),
                "wall_s": round(time.monotonic() - self.t0, 2)}


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("target", choices=NAMES)
    ap.add_argument("--seconds", type=float, default=60.0,
                    help="wall time of mutation, after the warm-up and the starting corpus (default 60)")
    ap.add_argument("--runs", type=int, default=-1, help="stop after this many inputs (default: no limit)")
    ap.add_argument("--seed", type=int, default=1, help="libFuzzer's -seed (default 1; printed for replay)")
    ap.add_argument("--mutator", choices=MUTATORS, default="both")
    ap.add_argument("--fresh", action="store_true", help="start from the seeds alone (no working corpus)")
    ap.add_argument("--save", action="store_true", help="keep reader failures in tests/fuzz/corpus/")
    ap.add_argument("--bug", default="", help="plant a bug from fuzz/bugs.py (to measure the fuzzer)")
    ap.add_argument("--corpus-out", type=Path, help="also copy the final working corpus here")
    ap.add_argument("--report", type=Path, help="write the JSON summary here too")
    ap.add_argument("--lines", action="store_true",
                    help="count the package's lines the run executed (coverage.py; slows every input)")
    args = ap.parse_args(argv)
    if not (0 < args.seconds <= 24 * 3600):
        ap.error("--seconds must be in (0, 86400]")
    lines = line_counter() if args.lines else None

    import atheris

    with atheris.instrument_imports(include=["meteor_anim"], exclude=compiled_modules()):
        from fuzz.targets import TARGETS       # (the harness imports the readers' package)
        target = TARGETS[args.target]
        _import_all(list(target.packages))
    from fuzz import harness
    from fuzz.targets import dialect_of, dump_seeds
    if args.bug:
        from fuzz import bugs
        bugs.plant(args.bug)

    work = Path(tempfile.mkdtemp(prefix=f"meteor-cover-{args.target}-"))
    seed_dir = work / "seeds"
    seeds = dump_seeds(target, seed_dir)
    if not seeds:
        print(f"error: no seeds for {args.target} (the readers need METEOR_DATA)", file=sys.stderr)
        return 2
    corpus = work / "corpus" if args.fresh else cache_dir() / args.target
    corpus.mkdir(parents=True, exist_ok=True)
    biggest = max(p.stat().st_size for p in seeds)
    max_len = min(harness.MAX_MUTANT_BYTES, max(4 * biggest, 1 << 16))

    for s in seeds:                      # warm up outside the limits (numba kernels, the sample)
        try:
            target.run(s.read_bytes(), 1)
        except Exception:
            pass
    run = Run(args.target, args.mutator)
    run.t0 = time.monotonic()

    def report() -> None:
        out = run.summary()
        if lines is not None:
            out["lines"] = lines()
        if args.corpus_out:
            import shutil
            shutil.copytree(corpus, args.corpus_out, dirs_exist_ok=True)
        text = json.dumps(out)
        if args.report:
            args.report.write_text(text + "\n")
        print(text, flush=True)

    # the budget counts from libFuzzer's first mutant: the pass over the starting corpus
    # (the seeds, and any grown corpus) is not fuzzing, and on a loaded machine a slow
    # target's seeds alone could use a short slice up
    clock = {"deadline": float("inf"), "started": False}

    def start() -> None:
        if not clock["started"]:
            clock["started"] = True
            run.t0 = time.monotonic()
            clock["deadline"] = run.t0 + args.seconds

    if args.mutator == "libfuzzer":          # no custom mutator to say when mutation starts
        start()

    def one(data: bytes) -> None:
        if time.monotonic() >= clock["deadline"] or run.inputs == args.runs:
            report()                        # libFuzzer's own exit skips Python's atexit
            sys.stdout.flush()
            os._exit(0)
        run.inputs += 1
        out = target.run(data, run.inputs)
        if out.kind == "slow":          # once more: a first call that compiled or loaded something
            again = target.run(data, run.inputs)          # is not the input's cost
            print(f"  slow input ran again: {again.status} {again.cpu:.2f} s CPU", file=sys.stderr, flush=True)
            if again.kind != "slow":
                out = again
        run.slowest = max(run.slowest, out.cpu)
        if out.status == "ok":
            run.accepted += 1
        elif out.status == "rejected":
            run.rejected += 1
        else:
            run.failing += 1
            if out.signature not in run.failures:
                run.failures[out.signature] = {"kind": out.kind, "detail": out.detail[:400], "bytes": len(data),
                                               "after_s": round(time.monotonic() - run.t0, 2),
                                               "after_inputs": run.inputs,
                                               "hex": data.hex() if len(data) <= 2048 else None}
                print(f"  FAIL {args.target}: {out.signature}: {out.detail[:200]}", file=sys.stderr, flush=True)
                keep_dir = work / "failures"          # every target's first input per signature
                keep_dir.mkdir(exist_ok=True)
                kept = keep_dir / f"{harness._slug(out.signature)}.bin"
                kept.write_bytes(data)
                run.failures[out.signature]["file"] = str(kept)
                if args.save and target.keep:
                    body, ext = data, None
                    if target.selector:
                        from fuzz.targets import split_read
                        body, ext = split_read(data)
                    p = harness.save_case(args.target, body, out, ext=ext)
                    if p:
                        run.saved.append(str(p.relative_to(ROOT)))

    seed_bytes = [p.read_bytes() for p in seeds]

    def mutator(data: bytes, max_size: int, seed: int) -> bytes:
        start()
        rng = random.Random(seed)
        if rng.random() < RESTART:
            data = rng.choice(seed_bytes)
        if args.mutator == "libfuzzer" or (args.mutator == "both" and rng.random() < 0.5):
            return atheris.Mutate(data, max_size)
        if target.selector and data:
            head = bytes([data[0]]) if rng.random() < 0.9 else bytes([rng.randrange(256)])
            return head + harness.mutate(rng, data[1:], dialect_of(target, data), max_size - 1)
        return harness.mutate(rng, data, dialect_of(target, data), max_size)

    flags = [sys.argv[0], f"-seed={args.seed}",
             f"-max_len={max_len}", "-mutate_depth=2", "-timeout=60", "-rss_limit_mb=4096", "-print_final_stats=1",
             f"-artifact_prefix={work}/", "-reload=0"]
    atheris.Setup(flags + [str(corpus), str(seed_dir)], one,
                  custom_mutator=None if args.mutator == "libfuzzer" else mutator)
    atheris.Fuzz()
    return 0


def run_slice(target: str, seconds: float, *, seed: int = 1, extra: Optional[List[str]] = None,
              timeout: Optional[float] = None) -> Dict[str, Any]:
    """Run :func:`main` in a child process (libFuzzer runs once per process and exits it);
    its JSON summary plus libFuzzer's final coverage (``cov``) and features (``ft``)."""
    import re
    import subprocess
    cmd = [sys.executable, "-m", "fuzz.cover", target, "--seconds", str(seconds), "--seed", str(seed)] + (extra or [])
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True,
                       timeout=timeout if timeout is not None else 120 + 4 * seconds)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if not lines and p.returncode == 2:         # no seeds (the readers without METEOR_DATA)
        return {"target": target, "exit": 2, "inputs": 0, "failures": {}, "log_tail": p.stderr[-1500:]}
    if not lines:
        raise RuntimeError(f"fuzz.cover {target} gave no summary (exit {p.returncode}):\n{p.stderr[-3000:]}")
    out: Dict[str, Any] = json.loads(lines[-1])
    stats = re.findall(r"cov: (\d+) ft: (\d+)", p.stderr)
    out["cov"], out["ft"] = (int(stats[-1][0]), int(stats[-1][1])) if stats else (0, 0)
    out["exit"] = p.returncode
    out["log_tail"] = p.stderr[-1500:]
    return out


if __name__ == "__main__":
    sys.exit(main())
