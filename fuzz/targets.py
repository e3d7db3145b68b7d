"""Every fuzz target, in one table: its seeds, what one input runs through, and which part
of the package atheris instruments for it (:mod:`fuzz.cover` drives them all the same way).

An input is bytes.  Where a target reads more than one kind of file, its first byte picks
the kind (``read``: the extension ``meteor_anim.read`` is given; ``pipeline``: which file
of the sample folder is replaced; ``world``: the mesh format), so libFuzzer can mutate the
choice as well as the file, and every seed carries the right byte.
"""
from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Tuple

from fuzz import harness
from fuzz.harness import Outcome, Seed

#: the extensions the ``read`` target's first byte chooses from (wrong ones on purpose)
READ_EXTS = (".bnc", ".skc", ".amb", ".pos", ".BNC", ".Pos", ".txt", "")
#: the mesh formats of the ``world`` target (``motion.scene.MESH_EXTENSIONS``)
WORLD_EXTS = (".obj", ".stl", ".glb", ".gltf")


@dataclass(frozen=True)
class Target:
    name: str
    #: the seed inputs (first byte included where the target has one)
    seeds: Callable[[], List[Seed]]
    #: one input through the property; the int counts inputs (one in eight is traced)
    run: Callable[[bytes, int], Outcome]
    #: the harness mutators' dialect for the bytes after the selector byte
    dialect: str
    #: meteor_anim packages to import instrumented (coverage is read there)
    packages: Tuple[str, ...]
    #: True where the inputs hold a selector byte
    selector: bool = False
    #: True where the seeds come from METEOR_DATA
    needs_data: bool = False
    #: True where a failure can be kept in tests/fuzz/corpus/ (replayed by the suite)
    keep: bool = False


_TMP: Dict[str, Path] = {}


def _tmp() -> Path:
    if "d" not in _TMP:
        _TMP["d"] = Path(tempfile.mkdtemp(prefix="meteor-fuzz-"))
    return _TMP["d"]


def split_read(data: bytes) -> Tuple[bytes, str]:
    """(file bytes, extension) of a ``read`` input."""
    return data[1:], READ_EXTS[data[0] % len(READ_EXTS)] if data else ".bnc"


def _reader_target(name: str) -> Target:
    def run(data: bytes, n: int) -> Outcome:
        rt = len(data) < harness.ROUNDTRIP_ALWAYS_BYTES or n % 4 == 0
        return harness.check(name, data, tmp=_tmp(), trace=n % 8 == 0, roundtrip=rt)
    pk = ("meteor_anim.inputs", "meteor_anim.formats") if name in ("bvh", "gltf") else ("meteor_anim.formats",)
    return Target(name, lambda: harness.load_seeds(name), run, name, pk, needs_data=True, keep=True)


def _read_seeds() -> List[Seed]:
    return [Seed(s.name, bytes([READ_EXTS.index(s.ext)]) + s.data) for s in harness.load_seeds("read")]


def _read_run(data: bytes, n: int) -> Outcome:
    body, ext = split_read(data)
    rt = len(body) < harness.ROUNDTRIP_ALWAYS_BYTES or n % 4 == 0
    return harness.check("read", body, ext=ext, tmp=_tmp(), trace=n % 8 == 0, roundtrip=rt)


def _script_run(data: bytes, n: int) -> Outcome:
    from fuzz import script
    return script.check_script_bytes(data)


def _script_seeds() -> List[Seed]:
    from fuzz import script
    return script.seeds()


def _scene_run(data: bytes, n: int) -> Outcome:
    from fuzz import scene
    return scene.check_scene(data, trace=n % 8 == 0)


def _scene_seeds() -> List[Seed]:
    from fuzz import scene
    return scene.seeds()


def _pipeline_seeds() -> List[Seed]:
    from fuzz import pipeline
    base = pipeline.base_files()
    return [Seed(name, bytes([i]) + base[name]) for i, name in enumerate(sorted(pipeline.FILES))]


def _pipeline_run(data: bytes, n: int) -> Outcome:
    from fuzz import pipeline
    names = sorted(pipeline.FILES)
    files = dict(pipeline.base())
    files[names[data[0] % len(names)] if data else names[0]] = data[1:]
    return pipeline.check_folder(files, _tmp() / "pipeline", trace=n % 8 == 0)


def _world_seeds() -> List[Seed]:
    from fuzz import world
    return [Seed("room" + ext, bytes([i]) + world.room_file(ext)) for i, ext in enumerate(WORLD_EXTS)]


def _world_run(data: bytes, n: int) -> Outcome:
    from fuzz import world
    ext = WORLD_EXTS[data[0] % len(WORLD_EXTS)] if data else WORLD_EXTS[0]
    return world.check_world(data[1:], ext, _tmp(), trace=n % 8 == 0)


def _movie_seeds() -> List[Seed]:
    from fuzz import movie
    return movie.seeds()


def _movie_run(data: bytes, n: int) -> Outcome:
    from fuzz import movie
    return movie.check_movie(data)


TARGETS: Dict[str, Target] = {name: _reader_target(name)
                               for name in ("bnc", "skc", "amb", "pos", "gmb", "gmc", "des", "characteract", "bvh",
                                            "gltf")}
TARGETS["read"] = Target("read", _read_seeds, _read_run, "read", ("meteor_anim.formats",), selector=True,
                         needs_data=True, keep=True)
TARGETS["script"] = Target("script", _script_seeds, _script_run, "script", ("meteor_anim.play", "meteor_anim.motion"))
TARGETS["scene"] = Target("scene", _scene_seeds, _scene_run, "scene", ("meteor_anim.motion",))
TARGETS["world"] = Target("world", _world_seeds, _world_run, "world", ("meteor_anim.motion",), selector=True)
TARGETS["pipeline"] = Target("pipeline", _pipeline_seeds, _pipeline_run, "pipeline",
                             ("meteor_anim.formats", "meteor_anim.model", "meteor_anim.outputs"), selector=True)
TARGETS["movie"] = Target("movie", _movie_seeds, _movie_run, "amb", ("meteor_anim.outputs",))


def dialect_of(target: Target, data: bytes) -> str:
    """The mutators' dialect for one input (the ``read`` and ``pipeline`` inputs say theirs
    by their first byte: the extension, or the file replaced)."""
    if target.name == "read":
        return split_read(data)[1].lower().lstrip(".") or "bnc"
    if target.name == "pipeline":
        from fuzz import pipeline
        names = sorted(pipeline.FILES)
        return pipeline.FILES[names[data[0] % len(names)]] if data else "bnc"
    if target.name == "world":
        return "amb" if data[:1] and WORLD_EXTS[data[0] % len(WORLD_EXTS)] in (".glb", ".stl") else "gltf"
    return target.dialect


def dump_seeds(target: Target, folder: Path) -> List[Path]:
    """Write the seeds as files (libFuzzer reads its starting corpus from a folder)."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i, s in enumerate(target.seeds()):
        p = folder / f"{i:02d}-{s.name.replace('/', '_')}"
        p.write_bytes(s.data)
        out.append(p)
    return out


def describe() -> str:
    return json.dumps({n: {"packages": t.packages, "needs_data": t.needs_data} for n, t in TARGETS.items()})
