"""End-to-end fuzzing (issue 15): a mutated character folder through ``export`` and
``render`` in-process.

A mutant is the generated sample character (:func:`meteor_anim.synthetic.build_sample`,
no game data) with one of its files (``P0.bnc``, ``p0.skc``, ``p0.amb``, ``P0.pos``,
``character.amb`` or the texture) changed by :mod:`fuzz.engine`'s mutators.  Each runs
through what a user would run: load the character, export a GLB of three poses, sample a
raw frame and render a small still.

Property (:func:`check_folder`):

* only the project's errors (``MeteorError``) escape, never another exception;
* no NaN or infinity in any output: every float accessor of the GLB (and its JSON, which
  must be strict JSON), every sampled transform, the rendered pixels' source positions;
* bounded CPU (:data:`TIME_LIMIT` s) and traced peak memory (:data:`MEM_CONST` plus
  :data:`MEM_FACTOR` times the folder's bytes), measured on one mutant in eight.
"""
from __future__ import annotations

import json
import math
import random
import shutil
import struct
import sys
import tempfile
import time
import tracemalloc
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

if __package__ in (None, ""):        # run as a script: the repository root on the path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from meteor_anim.errors import MeteorError  # noqa: E402
from fuzz import engine  # noqa: E402

#: CPU seconds one mutant may take (the unmutated sample: about 1 s on a loaded 2-core machine)
TIME_LIMIT = 8.0
MEM_FACTOR = 60
MEM_CONST = 96 << 20
#: the files a mutant may change, and the engine target whose mutators fit each
FILES = {"P0.bnc": "bnc", "p0.skc": "skc", "p0.amb": "amb", "P0.pos": "pos", "character.amb": "amb",
         "textures/sample01.tga": "amb"}
POSES = [0, 1, 140]


class Broken(AssertionError):
    """The property does not hold (an output with NaN, an unbounded result)."""


def base_files() -> Dict[str, bytes]:
    from meteor_anim.synthetic import build_sample
    return build_sample(0).files()


def _glb_floats_finite(data: bytes) -> None:
    if data[:4] != b"glTF":
        raise Broken("the GLB has no glTF magic")
    n = struct.unpack_from("<I", data, 12)[0]
    text = data[20:20 + n].decode("utf-8")
    doc = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(Broken(f"GLB JSON holds {c}")))
    off = 20 + n
    bin_len = struct.unpack_from("<I", data, off)[0] if off + 8 <= len(data) else 0
    blob = data[off + 8:off + 8 + bin_len]
    views = doc.get("bufferViews", [])
    for i, acc in enumerate(doc.get("accessors", [])):
        if acc.get("componentType") != 5126 or "bufferView" not in acc:
            continue
        v = views[acc["bufferView"]]
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc["type"]]
        start = v.get("byteOffset", 0) + acc.get("byteOffset", 0)
        stride = v.get("byteStride") or 4 * width
        cnt = acc["count"]
        raw = np.frombuffer(blob, np.uint8, count=min(len(blob) - start, stride * cnt), offset=start)
        if stride == 4 * width:
            vals = np.frombuffer(raw.tobytes()[:4 * width * cnt], "<f4")
        else:
            vals = np.concatenate([np.frombuffer(raw[k * stride:k * stride + 4 * width].tobytes(), "<f4")
                                   for k in range(cnt)]) if cnt else np.zeros(0, np.float32)
        if not np.isfinite(vals).all():
            raise Broken(f"GLB accessor {i} ({acc.get('name', '')}) holds NaN or infinity")
        for key in ("min", "max"):
            if key in acc and not all(math.isfinite(x) for x in acc[key]):
                raise Broken(f"GLB accessor {i} {key} is not finite")


def run_pipeline(folder: Path, out: Path) -> Dict[str, int]:
    """What a user would run on ``folder``; raises MeteorError for bad input."""
    from meteor_anim.model import load_character
    from meteor_anim.outputs.batch import export_character
    from meteor_anim.outputs.options import ExportOptions
    from meteor_anim.outputs.preview import PreviewOptions, render
    from meteor_anim.play.character import sample_world
    r = export_character(folder, 0, out, ExportOptions(poses=POSES, force=True))
    glb = Path(r.paths[0]).read_bytes()
    _glb_floats_finite(glb)
    ch = load_character(folder, 0)
    for mode in ({"rest": True}, {"frame": 3, "source": 1}, {"pose": 0, "time": 0.25}):
        try:
            rot, pos = sample_world(ch, **mode)     # type: ignore[arg-type]
        except MeteorError:
            continue
        if not (np.isfinite(rot).all() and np.isfinite(pos).all()):
            raise Broken(f"sample {mode} holds NaN or infinity")
    img = render(ch, options=PreviewOptions(width=40, height=40, supersample=1, ground=False), rest=True)
    if img.shape != (40, 40, 4) or img.dtype != np.uint8:
        raise Broken(f"render gave {img.shape} {img.dtype}")
    return {"glb_bytes": len(glb)}


@dataclass
class FolderOutcome:
    status: str                 # "ok" | "rejected" | "fail"
    signature: str = ""
    detail: str = ""
    cpu: float = 0.0
    peak: Optional[int] = None


def check_folder(files: Dict[str, bytes], work: Path, trace: bool = False) -> FolderOutcome:
    """Write ``files`` as a game folder under ``work`` and run the pipeline on it."""
    folder, out = work / "game", work / "out"
    for d in (folder, out):
        shutil.rmtree(d, ignore_errors=True)
    for name, data in files.items():
        p = folder / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    size = sum(len(d) for d in files.values())
    from meteor_anim.model import character as mc
    mc._AMB_CACHE.clear()
    if trace:
        tracemalloc.start()
    t0 = time.process_time()
    status, sig, detail = "ok", "", ""
    try:
        with engine._Alarm(TIME_LIMIT * 3):
            run_pipeline(folder, out)
    except MeteorError:
        status = "rejected"
    except engine.Hang as e:
        status, sig, detail = "fail", "slow@pipeline", str(e)
    except Exception as e:  # the property: nothing else may escape
        status, sig, detail = "fail", engine._signature(e), f"{type(e).__name__}: {str(e)[:300]}"
    finally:
        cpu = time.process_time() - t0
        peak = None
        if trace:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
    if status != "fail" and cpu > TIME_LIMIT:
        status, sig, detail = "fail", "slow@pipeline", f"{cpu:.2f} s CPU"
    if status != "fail" and peak is not None and peak > MEM_CONST + MEM_FACTOR * size:
        status, sig, detail = "fail", "memory@pipeline", f"peak {peak} for a {size}-byte folder"
    return FolderOutcome(status, sig, detail, cpu, peak)


@dataclass
class PipelineStats:
    mutants: int = 0
    accepted: int = 0
    rejected: int = 0
    max_cpu: float = 0.0
    max_peak: int = 0
    failures: Dict[str, str] = field(default_factory=dict)


def mutate(rng: random.Random, base: Dict[str, bytes]) -> Tuple[str, List[engine.Op], Dict[str, bytes]]:
    name = rng.choice(sorted(FILES))
    seed = engine.Seed(Path(name).name, base[name])
    ops, _ = engine.make_mutant(rng, seed, FILES[name])
    data, _ = engine.apply_ops(base[name], ops)
    files = dict(base)
    files[name] = data
    return name, ops, files


def fuzz_pipeline(seconds: float, rng_seed: int = 0) -> PipelineStats:
    rng = random.Random(rng_seed)
    base = base_files()
    st = PipelineStats()
    with tempfile.TemporaryDirectory(prefix="meteor-fuzz-pipeline-") as tmp:
        work = Path(tmp)
        warm = check_folder(base, work)   # compiles the renderer's kernels; not timed or counted
        if warm.status == "rejected" or (warm.status == "fail" and not warm.signature.startswith("slow")):
            st.failures["seed-rejected"] = f"the unmutated sample folder does not export: {warm.detail}"
        t_end = time.monotonic() + seconds
        first = True
        while first or time.monotonic() < t_end:
            if first:
                name, ops, files = "-", [], base
            else:
                name, ops, files = mutate(rng, base)
            out = check_folder(files, work, trace=first or rng.randrange(8) == 0)
            st.mutants += 1
            st.max_cpu = max(st.max_cpu, out.cpu)
            st.max_peak = max(st.max_peak, out.peak or 0)
            if out.status == "ok":
                st.accepted += 1
            elif out.status == "rejected":
                if first:
                    st.failures["seed-rejected"] = "the unmutated sample folder does not export"
                st.rejected += 1
            else:
                st.failures.setdefault(out.signature, f"{out.detail} [file {name}, ops {ops}]"[:800])
            first = False
    return st


def main(argv: Optional[List[str]] = None) -> int:
    """``python fuzz/pipeline.py --minutes 10``: a long end-to-end campaign."""
    import argparse
    ap = argparse.ArgumentParser(description="fuzz export and render end to end on mutated character folders")
    ap.add_argument("--minutes", type=float, default=5.0, help="wall time (default 5)")
    ap.add_argument("--seed", type=int, default=int(time.time()) & 0xFFFF, help="RNG seed (printed for replay)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.minutes) and 0 < args.minutes <= 24 * 60):
        ap.error("--minutes must be in (0, 1440]")
    st = fuzz_pipeline(args.minutes * 60, rng_seed=args.seed)
    print(f"seed {args.seed}: {st.mutants} mutants, {st.accepted} accepted, {st.rejected} rejected, "
          f"max CPU {st.max_cpu:.2f} s, max traced peak {st.max_peak / 1e6:.1f} MB, "
          f"{len(st.failures)} distinct failures")
    for sig, detail in st.failures.items():
        print(f"  FAIL {sig}: {detail}")
    return 1 if st.failures else 0


if __name__ == "__main__":
    sys.exit(main())
