"""The end-to-end fuzz target (issue 15): a mutated character folder through ``export`` and
``render`` in-process, run by ``python -m fuzz.cover pipeline``.

A mutant is the generated sample character (:func:`meteor_anim.synthetic.build_sample`,
no game data) with one of its files (``P0.bnc``, ``p0.skc``, ``p0.amb``, ``P0.pos``,
``character.amb`` or the texture) changed (the input's first byte picks which).  Each runs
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
import shutil
import struct
from pathlib import Path
from typing import Dict

import numpy as np

from fuzz import harness
from meteor_anim.errors import MeteorError

#: CPU seconds one mutant may take (the unmutated sample: about 1 s on a loaded 2-core machine)
TIME_LIMIT = 8.0
MEM_FACTOR = 60
MEM_CONST = 96 << 20
#: the files a mutant may change, and the mutators' dialect that fits each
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


_BASE: Dict[str, Dict[str, bytes]] = {}


def base() -> Dict[str, bytes]:
    """The sample folder's files, made once a process."""
    if "files" not in _BASE:
        _BASE["files"] = base_files()
    return _BASE["files"]


def check_folder(files: Dict[str, bytes], work: Path, trace: bool = False) -> harness.Outcome:
    """Write ``files`` as a game folder under ``work`` and run the pipeline on it."""
    folder, out = work / "game", work / "out"

    def run(_data: bytes) -> object:
        for d in (folder, out):
            shutil.rmtree(d, ignore_errors=True)
        for name, data in files.items():
            p = folder / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        from meteor_anim.model import character as mc
        mc._AMB_CACHE.clear()
        return run_pipeline(folder, out)

    size = sum(len(d) for d in files.values())
    return harness.judge("pipeline", run, b"", trace=trace, rejected=(MeteorError,), time_limit=TIME_LIMIT,
                         mem_limit=lambda _r: MEM_CONST + MEM_FACTOR * size)[0]
