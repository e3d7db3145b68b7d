"""World geometry in: the JSON scene reader and mesh files (OBJ, STL, glTF/GLB)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.errors import FormatError
from meteor_anim.motion import CharacterController, World
from meteor_anim.motion.scene import closed_room, parse_scene, read_mesh


def _write(tmp_path: Path, doc, name: str = "s.json") -> Path:
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def test_boxes_and_planes(tmp_path: Path) -> None:
    p = _write(tmp_path, {"boxes": [{"min": [0, 0, 0], "max": [1, 2, 3]},
                                    {"center": [10, 0, 0], "size": [2, 2, 2], "rotation": [0, 0, 45]}],
                          "planes": [{"point": [0, 0, -1], "normal": [0, 0, 2], "size": 50}]})
    w = World.load(p)
    assert w.triangle_count == 12 + 12 + 2
    v = w.vertices
    assert v[:8].min(axis=0) == pytest.approx([0, 0, 0]) and v[:8].max(axis=0) == pytest.approx([1, 2, 3])
    assert v[8:16, 0].max() == pytest.approx(10 + math.sqrt(2))          # the 45-degree yaw
    assert w.face_normals[-1] == pytest.approx([0, 0, 1])
    # outward faces: every box face normal points away from its centre
    c = v[:8].mean(axis=0)
    for f, n in zip(w.faces[:12], w.face_normals[:12]):
        assert np.dot(v[f].mean(axis=0) - c, n) > 0


def test_y_up_scene_is_turned_to_z_up() -> None:
    v, f = parse_scene(json.dumps({"up": "y", "boxes": [{"min": [0, 0, 0], "max": [1, 5, 1]}]}))
    assert v.max(axis=0)[2] == pytest.approx(5.0)       # Y (height) became Z


@pytest.mark.parametrize("doc,where", [
    ("{", "s.json:1"),
    ('{"boxes": [{"min": [0, 0], "max": [1, 1, 1]}]}', "boxes[0].min"),
    ('{"boxes": [{"min": [0, 0, 0], "max": [1, -1, 1]}]}', "boxes[0].max[1]"),
    ('{"boxes": [{"center": [0, 0, 0], "size": [1, 0, 1]}]}', "boxes[0].size[1]"),
    ('{"boxes": [{"center": [0, 0, 0], "size": [1, 1, 1], "colour": 1}]}', "unknown key 'colour'"),
    ('{"planes": [{"point": [0, 0, 0], "normal": [0, 0, 0]}]}', "planes[0].normal"),
    ('{"planes": [{"point": [0, 0, 1e400], "normal": [0, 0, 1]}]}', "planes[0].point[2]"),
    ('{"up": "x", "planes": []}', "up:"),
    ('{}', "nothing to collide with"),
    ('[1, 2]', "scene: expected an object"),
    ('{"boxes": [{"center": [0, 0, true], "size": [1, 1, 1]}]}', "boxes[0].center[2]"),
])
def test_bad_scenes_name_file_and_field(tmp_path: Path, doc: str, where: str) -> None:
    p = _write(tmp_path, doc)
    with pytest.raises(FormatError) as e:
        World.load(p)
    assert str(p) in str(e.value) and where in str(e.value)
    assert "\n" not in str(e.value)


def test_missing_file_and_unknown_extension(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="file not found"):
        World.load(tmp_path / "nope.json")
    (tmp_path / "w.xyz").write_text("x")
    with pytest.raises(FormatError, match="unknown world extension"):
        World.load(tmp_path / "w.xyz")


@pytest.mark.parametrize("ext", [".obj", ".stl", ".glb", ".gltf"])
def test_mesh_files_load_in_native_space(tmp_path: Path, ext: str) -> None:
    import trimesh
    tall = trimesh.creation.box(extents=(2.0, 4.0, 30.0))     # 30 tall along the file's Z
    p = tmp_path / f"w{ext}"
    if ext in (".glb", ".gltf"):
        # glTF is Y up and, at the project's scale, in metres: 30 units tall = 1.5 m along Y
        m = tall.copy()
        m.apply_transform(trimesh.transformations.rotation_matrix(-math.pi / 2, (1, 0, 0)))
        m.apply_scale(0.05)
        m.export(p)
    else:
        tall.export(p)
    w = World.load(p)
    ext_z = w.vertices[:, 2].max() - w.vertices[:, 2].min()
    assert ext_z == pytest.approx(30.0, abs=1e-4)
    assert w.triangle_count == 12
    # and the controller stands on top of it
    c = CharacterController(w, (0, 0, 40))
    for _ in range(20):
        c.move((0, 0, -5))
    assert c.position[2] == pytest.approx(15.0, abs=0.05)


def test_declared_y_up_obj(tmp_path: Path) -> None:
    import trimesh
    p = tmp_path / "w.obj"
    trimesh.creation.box(extents=(2.0, 30.0, 4.0)).export(p)   # tall along Y
    v, _ = read_mesh(p, up="y")
    assert v[:, 2].max() - v[:, 2].min() == pytest.approx(30.0, abs=1e-4)


def test_broken_mesh_is_a_format_error(tmp_path: Path) -> None:
    p = tmp_path / "w.glb"
    p.write_bytes(b"glTF\x02\x00\x00\x00garbage")
    with pytest.raises(FormatError) as e:
        World.load(p)
    assert str(p) in str(e.value)


def test_closed_room_has_about_1000_triangles() -> None:
    w = World.from_scene(closed_room())
    assert 990 <= w.triangle_count <= 1000


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3),
                          st.floats(0.01, 100), st.floats(0.01, 100), st.floats(0.01, 100),
                          st.floats(-360, 360)), min_size=1, max_size=8))
def test_any_valid_boxes_parse_to_bounded_closed_boxes(boxes) -> None:
    doc = {"boxes": [{"center": [x, y, z], "size": [a, b, c], "rotation": [0, 0, r]} for x, y, z, a, b, c, r in boxes]}
    v, f = parse_scene(json.dumps(doc))
    assert len(f) == 12 * len(boxes) and np.isfinite(v).all()
    for i, (x, y, z, a, b, c, r) in enumerate(boxes):
        corners = v[8 * i: 8 * i + 8]
        assert np.linalg.norm(corners - [x, y, z], axis=1).max() == pytest.approx(
            0.5 * math.sqrt(a * a + b * b + c * c), rel=1e-6)
