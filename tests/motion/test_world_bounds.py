"""Worlds an attacker writes (issue 27): files a mesh names (FIFOs, a 1 GiB "buffer"), a
triangle budget for JSON scenes, the memory budget, and the collision library's NaN
contacts -- each a one-line FormatError or a finite answer, in bounded time and memory."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from meteor_anim import _budget
from meteor_anim.errors import FormatError
from meteor_anim.motion import scene
from meteor_anim.motion.world import World, capsule_shape

pytest.importorskip("coal")
pytest.importorskip("trimesh")


def _triangle_gltf(folder: Path, name: str, buffer_uri: str) -> Path:
    """A one-triangle .gltf whose 44-byte buffer lives in ``buffer_uri`` (written when it is
    to be a regular file)."""
    v = np.array([[0, 0, 0], [100, 0, 0], [0, 100, 0]], np.float32).tobytes()
    data = v + np.array([0, 1, 2, 0], np.uint16).tobytes()
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": buffer_uri, "byteLength": len(data)}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                           {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [100, 100, 0]},
                         {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0}
    (folder / name).write_text(json.dumps(doc))
    return folder / name, data


def _load_in_child(path: Path) -> subprocess.CompletedProcess:
    """World.load in a child process (a FIFO read would block it forever: the timeout fails the test)."""
    code = ("import sys\nfrom meteor_anim.motion.world import World\nfrom meteor_anim.errors import FormatError\n"
            "try:\n    World.load(sys.argv[1])\nexcept FormatError as e:\n    print(e); sys.exit(2)\n")
    return subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=60)


def test_gltf_buffer_naming_a_fifo_is_refused(tmp_path: Path) -> None:
    path, _ = _triangle_gltf(tmp_path, "w.gltf", "pipe.bin")
    os.mkfifo(tmp_path / "pipe.bin")
    r = _load_in_child(path)
    assert r.returncode == 2, r.stderr
    assert "pipe.bin" in r.stdout and "FIFO" in r.stdout


def test_obj_mtllib_naming_a_fifo_is_refused(tmp_path: Path) -> None:
    (tmp_path / "w.obj").write_text("mtllib walls.mtl\nv 0 0 0\nv 100 0 0\nv 0 100 0\nf 1 2 3\n")
    os.mkfifo(tmp_path / "walls.mtl")
    r = _load_in_child(tmp_path / "w.obj")
    assert r.returncode == 2, r.stderr
    assert "walls.mtl" in r.stdout and "FIFO" in r.stdout


def test_gltf_buffer_is_read_only_to_its_byte_length(tmp_path: Path) -> None:
    """A 44-byte buffer naming a 1 GiB file read all of it (1.08 GB)."""
    path, data = _triangle_gltf(tmp_path, "w.gltf", "huge.bin")
    with open(tmp_path / "huge.bin", "wb") as f:
        f.write(data)
        f.truncate(1 << 30)                 # sparse: no disk used
    tracemalloc.start()
    try:
        v, f = scene.read_mesh(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(f) == 1 and peak < 32 << 20, f"peak {peak / 1e6:.0f} MB"


def test_a_file_a_mesh_names_is_size_limited(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "w.obj").write_text("mtllib walls.mtl\nv 0 0 0\nv 100 0 0\nv 0 100 0\nf 1 2 3\n")
    with open(tmp_path / "walls.mtl", "wb") as f:
        f.truncate(4096)
    monkeypatch.setattr(scene, "MAX_ASSET_BYTES", 1024)
    with pytest.raises(FormatError, match="walls.mtl.*4096 bytes"):
        scene.read_mesh(tmp_path / "w.obj")


def test_99999_boxes_are_refused_before_they_are_built(tmp_path: Path) -> None:
    """Under the shape limit, but 1.2M triangles: ~1.6 GB, and under a 1.2 GiB cap a
    MemoryError traceback.  Now one line naming the triangle budget, under the same cap."""
    rng = np.random.default_rng(0)
    boxes = [{"center": [float(x) for x in rng.uniform(-1e4, 1e4, 3).round(2)], "size": [3.5, 2.25, 4.125]}
             for _ in range(99_999)]
    path = tmp_path / "boxes.json"
    path.write_text(json.dumps({"boxes": boxes}))
    code = ("import resource, sys\nresource.setrlimit(resource.RLIMIT_AS, (1200 << 20, 1200 << 20))\n"
            "from meteor_anim.motion.world import World\nfrom meteor_anim.errors import MeteorError\n"
            "try:\n    World.load(sys.argv[1])\nexcept MeteorError as e:\n    print(e); sys.exit(2)\n")
    r = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr[-2000:]
    assert "1199988 triangles" in r.stdout and f"at most {scene.MAX_SCENE_TRIANGLES}" in r.stdout
    assert "Traceback" not in r.stderr


def test_worlds_respect_the_memory_budget(tmp_path: Path) -> None:
    doc = scene.closed_room(crates=6000)
    path = tmp_path / "room.json"
    path.write_text(json.dumps(doc))
    _budget.set_budget(64 << 20)
    try:
        with pytest.raises(_budget.BudgetError) as e:
            World.load(path)
    finally:
        _budget.set_budget(None)
    msg = str(e.value)
    assert "room.json" in msg and "72072 triangles" in msg and "--memory" in msg and "\n" not in msg
    assert World.load(path).triangle_count == 72072     # within the default budget


def test_a_wall_plane_through_the_capsule_gives_finite_contacts() -> None:
    """coal answers NaN normals and -DBL_MAX depths for a capsule whose axis lies in a
    triangle's plane; the world answers from the triangle's plane instead."""
    w = World.from_scene({"planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]},
                                     {"point": [0, 0, 0], "normal": [1, 0, 0]}]})
    shape = capsule_shape(10.0, 50.0)
    for x in (0.0, 3.0, -3.0):
        found, _ = w.contacts(shape, (x, 0.0, 25.0), 1.0)
        wall = [c for c in found if abs(c.face_normal[0]) > 0.9]
        assert wall and all(math.isfinite(c.distance) and np.isfinite(c.normal).all() for c in found)
        side = [c for c in wall if abs(c.normal[0]) > 0.99]
        assert side, [(c.distance, c.normal) for c in wall]
        assert side[0].distance == pytest.approx(abs(x) - 10.0)
        assert side[0].normal[0] == (1.0 if x >= 0 else -1.0)      # pushes out on the side it is
    assert math.isfinite(w.distance(shape, (0.0, 0.0, 25.0)))


def test_simulate_from_inside_a_wall_plane_runs(sample_folder: Path, tmp_path: Path, capsys) -> None:
    """Was exit 2, "the position is not finite"."""
    from meteor_anim.cli.main import main
    world = tmp_path / "wall.json"
    world.write_text(json.dumps({"planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]},
                                            {"point": [0, 0, 0], "normal": [1, 0, 0]}]}))
    script = tmp_path / "walk.json"
    script.write_text(json.dumps({"dt": 1 / 30, "duration": 1, "commands": [{"t": 0, "move": "forward"}]}))
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", str(script), "--world", str(world),
                 "--json"]) == 0, capsys.readouterr().err
    ticks = json.loads(capsys.readouterr().out)["ticks"]
    xs = [t["position"][0] for t in ticks]
    assert all(math.isfinite(x) for x in xs) and abs(xs[-1]) > 1.0      # pushed out of the wall


@pytest.mark.parametrize("faces", [np.arange(80).reshape(20, 4), np.arange(8)])
def test_a_mesh_whose_faces_are_not_triangles_is_a_format_error(tmp_path: Path, monkeypatch, faces) -> None:
    """Found by the world fuzz target: trimesh handed back faces that were not triangles (a
    mutated OBJ) and ``reshape(-1, 3)`` raised ValueError from deep inside."""
    import trimesh

    class Loaded:
        vertices = np.zeros((100, 3))

    Loaded.faces = faces
    monkeypatch.setattr(trimesh, "load", lambda *a, **k: Loaded())
    path = tmp_path / "room.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(FormatError, match="not triangles") as e:
        scene.read_mesh(path)
    assert "room.obj" in str(e.value)
