"""The fuzz target of the world mesh readers (``meteor_anim.motion.scene.read_world_file``:
OBJ, STL, glTF and GLB through trimesh), run by ``python -m fuzz.cover world``.  Seeds are the
benchmark room (:func:`~meteor_anim.motion.scene.closed_room`, four crates) written in each
format by trimesh at run time, so no game data is involved.

Property (:func:`check_world`): the file reads as triangles or raises FormatError, nothing
else, within the CPU limit and the memory bound; what it accepts is finite, within the
scene's coordinate bound, and builds a World a capsule can be queried against.
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict

from fuzz import harness
from meteor_anim.errors import FormatError

_ROOMS: Dict[str, bytes] = {}


def room_file(ext: str) -> bytes:
    """The room's triangles as a ``ext`` file (trimesh's writer; glTF with its buffer inline)."""
    if ext not in _ROOMS:
        import trimesh

        from meteor_anim.motion.scene import closed_room, parse_scene
        import json
        v, f = parse_scene(json.dumps(closed_room(crates=4)).encode(), "room.json")
        mesh = trimesh.Trimesh(v, f, process=False)
        if ext == ".gltf":
            data = trimesh.exchange.gltf.export_gltf(mesh, embed_buffers=True)["model.gltf"]
        else:
            data = mesh.export(file_type=ext.lstrip("."))
        _ROOMS[ext] = data.encode() if isinstance(data, str) else bytes(data)
    return _ROOMS[ext]


def check_world(data: bytes, ext: str, tmp: Path, trace: bool = False) -> harness.Outcome:
    """One world file of format ``ext`` through the reader and a World query."""
    path = tmp / ("world" + ext)

    def read(body: bytes) -> object:
        from meteor_anim.motion.scene import read_world_file
        from meteor_anim.motion.world import World, capsule_shape
        path.write_bytes(body)
        v, f = read_world_file(path)
        if not (abs(v) < 1e7).all():
            raise AssertionError("accepted world has coordinates out of bounds")
        try:
            w = World(v, f, str(path))
        except ValueError as e:     # World.load turns this into FormatError; mirror it
            raise FormatError(str(e), str(path)) from None
        w.distance(capsule_shape(8, 32), (0.0, 0.0, 16.0))
        return w

    def bound(result: object) -> int:
        return harness.mem_bound(len(data)) + 2000 * getattr(result, "triangle_count", 0)
    return harness.judge(f"world{ext}", read, data, trace=trace, mem_limit=bound)[0]
