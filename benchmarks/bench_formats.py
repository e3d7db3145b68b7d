"""How fast the format readers are.

    python benchmarks/bench_formats.py          # a small table
    python benchmarks/bench_formats.py --json   # one JSON line

The .amb figures use a synthetic 17,071-frame file (30 bones, 6 dummies: the size of the
game's shared ``character.amb``, 11.9 MB) written by the project's writer into a temporary
folder, so they need no game data:

- ``copy_ms``: read the file's bytes and copy them once (``read_bytes()`` + ``bytearray``):
  the floor any reader that hands back its own memory has to pay.
- ``amb_ms``: ``meteor_anim.read(path)`` (reads the bytes, checks the header, one
  ``np.frombuffer``) and then takes the ``rotations`` view, so the timed object is usable
  as the runtime uses it.  Nothing is summed: that would time numpy arithmetic, not parsing.
- ``struct_ms``: a straightforward reader written here the way the seed article reads the
  format, one ``struct.unpack_from`` per field group (flag, frame, root position, each
  bone's quaternion, each dummy's tag/position/rotation) into Python lists.

``amb_vs_copy = amb_ms / copy_ms`` (target <= 2) and ``amb_vs_struct = struct_ms / amb_ms``
(target >= 50).  Each figure is the best of several runs in this process (the file is in the
page cache after the first run, for every contender alike).

``skc_ms`` / ``pos_ms``: median parse time of the real ``p0.skc`` / ``P0.pos`` (bytes already in
memory), or null when the reader module or the file is not available.  ``skc_parse_mb_per_s`` /
``pos_parse_mb_per_s``: megabytes (10^6 bytes) of file parsed per second of this thread's CPU
time (best run), the per-MB figure issue 16's parser goal is stated in;
``*_parse_previous_mb_per_s`` the same for the parsers before issue 16: those of revision
:data:`PARSE_BASELINE` (``--baseline REV`` picks another), extracted into a scratch folder and
timed in a child process on the same bytes (``benchmarks/baseline.py``), between two rounds
of the new parser here; ``*_parse_vs_previous`` new / previous (target >= 3, in
``targets_met``); ``*_parse_same_as_previous`` whether both wrote the same bytes back from
what they read.  ``gmb_parse_mb_per_s`` / ``gmc_parse_mb_per_s``: the same rate for the biggest
shared weapon or object mesh of each kind (issue 23; null without the data).  ``parse_data`` says
which files were parsed: the real ones, or the sample character written by the project's
writers when there is no game data (:func:`parse_rates`).  The data folder is
``$METEOR_DATA``, default ``../shared/meteor-data`` beside the repository.

The script always exits 0: it is a report, not a test.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import struct
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))      # baseline

import meteor_anim  # noqa: E402
from meteor_anim.formats import amb  # noqa: E402

FRAMES, BONES, DUMMIES = 17071, 30, 6


def data_dir() -> Path:
    return Path(os.environ.get("METEOR_DATA", ROOT / ".." / "shared" / "meteor-data")).resolve()


def timeit(fn, runs: int) -> list:
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t) * 1e3)
    return out


def make_synthetic(path: Path) -> None:
    rng = np.random.default_rng(1)
    q = rng.normal(size=(FRAMES, BONES, 4)).astype(np.float32)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    dq = rng.normal(size=(FRAMES, DUMMIES, 4)).astype(np.float32)
    dq /= np.linalg.norm(dq, axis=-1, keepdims=True)
    a = amb.AmbFile.from_arrays(
        fps=30, frame_numbers=np.arange(1, FRAMES + 1),  # character.amb numbers from 1
        root_positions=rng.normal(size=(FRAMES, 3)) * 10,
        rotations=q, dummy_parents=["NULL", "b13", "d3", "b17", "d5", "b25"],
        dummy_positions=rng.normal(size=(FRAMES, DUMMIES, 3)), dummy_rotations=dq)
    meteor_anim.write(a, path)


def naive_struct_read(path: Path):
    """The baseline: per-field struct.unpack_from, as a direct port of the article would do."""
    data = path.read_bytes()
    magic, bones, dummies, frames, fps = struct.unpack_from("<5s4i", data, 0)
    off = 21
    out = []
    for _ in range(frames):
        flag, = struct.unpack_from("<i", data, off); off += 4
        number, = struct.unpack_from("<i", data, off); off += 4
        root = struct.unpack_from("<3f", data, off); off += 12
        rots = []
        for _b in range(bones):
            rots.append(struct.unpack_from("<4f", data, off)); off += 16
        dms = []
        for _d in range(dummies):
            tag, = struct.unpack_from("5s", data, off); off += 5
            pos = struct.unpack_from("<3f", data, off); off += 12
            rot = struct.unpack_from("<4f", data, off); off += 16
            dms.append((tag.rstrip(b"\0"), pos, rot))
        out.append((flag, number, root, rots, dms))
    return out


def bench_text(module: str, path: Path, runs: int):
    """Median parse time (ms) of a real text file, or None if unavailable."""
    try:
        mod = importlib.import_module(f"meteor_anim.formats.{module}")
        parse = mod.parse
    except Exception:
        return None, f"meteor_anim.formats.{module} not importable"
    if not path.exists():
        return None, f"{path} not found"
    data = path.read_bytes()
    try:
        parse(data, path)
    except Exception as e:  # a reader still being written must not stop the report
        return None, f"{module}.parse failed: {type(e).__name__}: {e}"
    return statistics.median(timeit(lambda: parse(data, path), runs)), None


def parse_rate(module: str, path: Path, runs: int) -> float:
    """MB of ``path`` parsed per second of this thread's CPU time (best of ``runs``)."""
    parse = importlib.import_module(f"meteor_anim.formats.{module}").parse
    data = path.read_bytes()
    best = float("inf")
    for _ in range(runs):
        t0 = time.thread_time()
        parse(data, path)
        best = min(best, time.thread_time() - t0)
    return len(data) / 1e6 / max(best, 1e-9)


#: Issue 16: the text parsers at least this many times the previous ones, per MB.
PARSE_TARGET = 3.0


def _parse_inputs() -> tuple:
    """{"pos": bytes, "skc": bytes} of P0.pos and p0.skc from the data folder, or (when it is
    absent) of the sample character written by the project's own writers; and which."""
    chars = data_dir() / "characters"
    if (chars / "P0.pos").is_file() and (chars / "p0.skc").is_file():
        return {"pos": (chars / "P0.pos").read_bytes(), "skc": (chars / "p0.skc").read_bytes()}, "real P0.pos, p0.skc"
    from meteor_anim.synthetic import build_sample
    files = build_sample(0).files()
    return {"pos": files["P0.pos"], "skc": files["p0.skc"]}, "synthetic sample P0.pos, p0.skc (no game data)"


#: the revision before issue 16 changed the .pos and .skc readers: their baseline
PARSE_BASELINE = "55a78e5"

#: the child that times the baseline's readers (ARGS: paths, runs)
_OLD_PARSE = """
import hashlib, time
from meteor_anim.formats import pos, skc
out = {}
for fmt, mod in (("pos", pos), ("skc", skc)):
    data = open(ARGS[fmt], "rb").read()
    out[fmt + "_sha"] = hashlib.sha256(mod.serialize(mod.parse(data))).hexdigest()
    best = float("inf")
    for _ in range(ARGS["runs"]):
        t0 = time.thread_time()
        mod.parse(data)
        best = min(best, time.thread_time() - t0)
    out[fmt] = best
emit(out)
"""


def parse_rates(runs: int = 9, rev: str = PARSE_BASELINE) -> dict:
    """The ``.pos`` and ``.skc`` parsers against those of revision ``rev`` (before issue 16),
    as MB (10^6 bytes) per second of one thread's CPU time, best of ``runs`` (the new ones
    best of two rounds of ``runs``, before and after the child that times the old):
    ``{fmt}_parse_mb_per_s``, ``{fmt}_parse_previous_mb_per_s``, ``{fmt}_parse_vs_previous``
    (new rate / previous rate), ``{fmt}_parse_same_as_previous`` (both parsers' files written
    back are the same bytes), ``parse_baseline`` (the revision), ``parse_data`` (which files)
    and ``parse_targets_met`` ({fmt}_parse_vs_previous >= PARSE_TARGET)."""
    import hashlib

    import baseline
    from meteor_anim.formats import pos, skc
    inputs, which = _parse_inputs()
    out: dict = {"parse_data": which, "parse_baseline": baseline.commit(rev)[:12]}
    met = {}
    mods = {"pos": pos, "skc": skc}
    best = {fmt: float("inf") for fmt in mods}

    def new_round() -> None:
        for fmt, mod in mods.items():
            for _ in range(runs):
                t0 = time.thread_time()
                mod.parse(inputs[fmt])
                best[fmt] = min(best[fmt], time.thread_time() - t0)

    new_round()
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for fmt in mods:
            paths[fmt] = str(Path(tmp) / f"input.{fmt}")
            Path(paths[fmt]).write_bytes(inputs[fmt])
        old = baseline.run(rev, _OLD_PARSE, {**paths, "runs": runs})
    new_round()
    for fmt, mod in mods.items():
        mb = len(inputs[fmt]) / 1e6
        out[f"{fmt}_parse_mb_per_s"] = mb / max(best[fmt], 1e-9)
        out[f"{fmt}_parse_previous_mb_per_s"] = mb / max(old[fmt], 1e-9)
        out[f"{fmt}_parse_vs_previous"] = old[fmt] / max(best[fmt], 1e-9)
        out[f"{fmt}_parse_same_as_previous"] = \
            hashlib.sha256(mod.serialize(mod.parse(inputs[fmt]))).hexdigest() == old[f"{fmt}_sha"]
        met[f"{fmt}_parse_vs_previous"] = out[f"{fmt}_parse_vs_previous"] >= PARSE_TARGET
    out["parse_targets_met"] = met
    return out


def model_rates(runs: int = 9) -> dict:
    """``gmb_parse_mb_per_s`` / ``gmc_parse_mb_per_s`` (issue 23): MB of the biggest shared
    ``.gmb`` and ``.gmc`` (weapons/ and objects/ of the data folder) parsed per second of CPU,
    best of ``runs``; null without the data."""
    out: dict = {}
    for fmt in ("gmb", "gmc"):
        files = [p for sub in ("weapons", "objects") if (data_dir() / sub).is_dir()
                 for p in (data_dir() / sub).iterdir() if p.suffix.lower() == "." + fmt]
        if not files:
            out[f"{fmt}_parse_mb_per_s"] = None
            continue
        biggest = max(files, key=lambda p: p.stat().st_size)
        out[f"{fmt}_parse_mb_per_s"] = parse_rate(fmt, biggest, runs)
        out[f"{fmt}_parse_file"] = biggest.name
    return out


def run(quick: bool = False, baseline_rev: str = PARSE_BASELINE) -> dict:
    runs, naive_runs = (5, 1) if quick else (25, 3)
    res: dict = {"frames": FRAMES, "bones": BONES, "dummies": DUMMIES}
    notes = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "character.amb"
        make_synthetic(path)
        res["file_bytes"] = path.stat().st_size

        def copy():
            return bytearray(path.read_bytes())

        def parse():
            a = meteor_anim.read(path)
            return a.rotations

        def mmap():
            return amb.open_mmap(path).rotations

        copy(); parse()  # warm the page cache for everyone
        res["copy_ms"] = min(timeit(copy, runs))
        res["amb_ms"] = min(timeit(parse, runs))
        res["amb_mmap_ms"] = min(timeit(mmap, runs))
        res["struct_ms"] = min(timeit(lambda: naive_struct_read(path), naive_runs))
        # the baseline must agree with the reader, or the comparison means nothing
        check = naive_struct_read(path)
        a = meteor_anim.read(path)
        assert np.array_equal(np.array(check[-1][3], np.float32), a.rotations[-1])
        assert check[-1][1] == a.last_frame
    res["amb_vs_copy"] = res["amb_ms"] / res["copy_ms"]
    res["amb_vs_struct"] = res["struct_ms"] / res["amb_ms"]
    chars = data_dir() / "characters"
    for key, module, name in (("skc_ms", "skc", "p0.skc"), ("pos_ms", "pos", "P0.pos")):
        ms, why = bench_text(module, chars / name, max(3, runs // 3))
        res[key] = ms
        if why:
            notes.append(why)
    rates = parse_rates(5 if quick else 15, baseline_rev)
    met = rates.pop("parse_targets_met")
    res.update(rates)
    res.update(model_rates(5 if quick else 15))
    res["targets_met"] = {"amb_vs_copy": res["amb_vs_copy"] <= 2, "amb_vs_struct": res["amb_vs_struct"] >= 50,
                          **met}
    res["notes"] = notes
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument("--quick", action="store_true", help="fewer runs (smoke test)")
    ap.add_argument("--baseline", default=PARSE_BASELINE, metavar="REV",
                    help=f"the revision whose .pos/.skc readers to compare with (default {PARSE_BASELINE})")
    args = ap.parse_args(argv)
    try:
        res = run(quick=args.quick, baseline_rev=args.baseline)
    except Exception as e:  # a report, not a test: say what broke and exit 0
        res = {"error": f"{type(e).__name__}: {e}"}
    if args.json:
        print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in res.items()}))
        return 0
    if "error" in res:
        print("benchmark failed:", res["error"])
        return 0

    def fmt(v):
        return "n/a" if v is None else f"{v:10.3f}"
    print(f"synthetic .amb: {res['frames']} frames, {res['bones']} bones, {res['dummies']} dummies, "
          f"{res['file_bytes'] / 1e6:.1f} MB")
    rows = [("read + copy bytes (ms)", res["copy_ms"]), ("meteor_anim.read .amb (ms)", res["amb_ms"]),
            ("open_mmap .amb (ms)", res["amb_mmap_ms"]), ("naive struct reader (ms)", res["struct_ms"]),
            ("amb / copy  (target <= 2)", res["amb_vs_copy"]),
            ("struct / amb (target >= 50)", res["amb_vs_struct"]),
            ("parse p0.skc, median (ms)", res["skc_ms"]), ("parse P0.pos, median (ms)", res["pos_ms"]),
            ("parse p0.skc (MB/s, CPU)", res.get("skc_parse_mb_per_s")),
            ("  previous parser (MB/s)", res.get("skc_parse_previous_mb_per_s")),
            ("  new / previous (target >= 3)", res.get("skc_parse_vs_previous")),
            ("parse P0.pos (MB/s, CPU)", res.get("pos_parse_mb_per_s")),
            ("  previous parser (MB/s)", res.get("pos_parse_previous_mb_per_s")),
            ("  new / previous (target >= 3)", res.get("pos_parse_vs_previous")),
            ("parse biggest .gmb (MB/s, CPU)", res.get("gmb_parse_mb_per_s")),
            ("parse biggest .gmc (MB/s, CPU)", res.get("gmc_parse_mb_per_s"))]
    for label, v in rows:
        print(f"  {label:<30}{fmt(v)}")
    for n in res["notes"]:
        print("  note:", n)
    return 0


if __name__ == "__main__":
    sys.exit(main())
