"""Bounded atheris slices of the targets that need no game data (scripts, scenes, world
meshes in every format, the pipeline, the picture and MP4 writers), and the target table."""
from __future__ import annotations

import zlib

import pytest

from fuzz.cover import NAMES, run_slice
from fuzz.targets import TARGETS, dialect_of
from tests.fuzz.test_fuzz_readers import READERS, SLICE


#: failures the slices found in code another branch is fixing: signature -> who
KNOWN: dict = {
    # (the four the slices found first are fixed: a tiny fps is refused by outputs/movie.encode
    # (MIN_FPS), a mesh whose faces are not triangles by motion/scene.read_mesh, and a GLB that
    # made trimesh allocate 808 MB is bounded by the world budget of issue 27)
}


@pytest.mark.parametrize("target", ["script", "scene", "world", "pipeline", "movie"])
def test_fuzz_target(target: str) -> None:
    pytest.importorskip("atheris", reason="the fuzz slice runs on atheris (the test extra; CPython on Linux)")
    st = run_slice(target, SLICE, seed=zlib.crc32(target.encode()) & 0x7FFFFFFF, extra=["--fresh"])
    print(f"\n{target}: {st['inputs']} inputs, {st['accepted']} accepted, {st['rejected']} rejected, cov {st['cov']}")
    assert st["inputs"] > len(TARGETS[target].seeds()) and st["cov"] > 0
    assert st["accepted"] and st["rejected"]          # the mutators reach both sides
    unknown = {k: v for k, v in st["failures"].items() if k not in KNOWN}
    assert not unknown, "\n".join(f"{k}: {v['detail']} (input {v['hex']})" for k, v in unknown.items())
    if st["failures"]:
        pytest.xfail("known failures only: " + "; ".join(f"{k} ({KNOWN[k]})" for k in st["failures"]))


def test_every_target_is_in_the_table_and_the_suite() -> None:
    assert set(NAMES) == set(TARGETS)
    assert set(READERS) | {"script", "scene", "world", "pipeline", "movie"} == set(TARGETS)


def test_seeds_pass_the_property() -> None:
    """Every seed of a target without game data is accepted (the slices start from them)."""
    for name, t in TARGETS.items():
        if t.needs_data:
            continue
        for i, s in enumerate(t.seeds()):
            out = t.run(s.data, 1)
            assert out.status == "ok", f"{name} seed {s.name}: {out}"
            assert dialect_of(t, s.data)


def test_movie_and_world_properties_are_not_vacuous(tmp_path) -> None:
    from fuzz import movie, world
    png, gif = movie.seeds()[0].data, movie.seeds()[1].data
    assert movie.check_movie(png).status == "ok"
    two_frame_png = bytes([0, 1]) + png[2:]
    assert movie.check_movie(two_frame_png).status == "rejected"       # a PNG holds one picture
    nan_fps = gif[:5] + movie.struct.pack("<d", float("nan")) + gif[13:]
    assert movie.check_movie(nan_fps).status == "rejected"
    assert world.check_world(world.room_file(".obj"), ".obj", tmp_path).status == "ok"
    assert world.check_world(b"v 0 0 0\nf 1 2 3\n", ".obj", tmp_path).status == "rejected"
    assert world.check_world(b"\x00" * 84, ".stl", tmp_path).status == "rejected"
