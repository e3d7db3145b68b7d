"""meteor-anim import-mesh: an exported GLB comes back as the same .skc; the game's
influence limit; bad input is one line and writes nothing."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import meteor_anim as ma
from meteor_anim.cli.main import main
from meteor_anim.formats.skc import _used_influences
from meteor_anim.formats.skc_json import from_run_lengths, run_lengths
from meteor_anim.inputs.mesh import GAME_MAX_INFLUENCES, MeshArrays, build_skc
from meteor_anim.model.skeleton import Skeleton


@pytest.fixture(scope="module")
def p0_glb(chars_dir: Path, data_dir: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("mesh")
    assert main(["export", str(data_dir), "-c", "0", "--poses", "0", "-o", str(out)]) == 0
    return out / "p0.glb"


def test_an_exported_mesh_comes_back_as_the_same_skc(p0_glb, chars_dir, tmp_path, capsys):
    out = tmp_path / "p0.skc"
    assert main(["import-mesh", str(chars_dir / "P0.bnc"), str(p0_glb), "-o", str(out)]) == 0
    a, b = ma.read(chars_dir / "p0.skc"), ma.read(out)
    assert b.header == a.header and len(b.skins) == len(a.skins) == 1
    sa, sb = a.skins[0], b.skins[0]
    assert sb.name == sa.name
    assert np.abs(sa.vertices - sb.vertices).max() <= 1e-5
    assert np.abs(sa.uvs - sb.uvs).max() <= 1e-5
    assert np.array_equal(sa.triangles, sb.triangles) and np.array_equal(sa.triangle_materials, sb.triangle_materials)
    ab, aw = _used_influences(sa)
    bb, bw = _used_influences(sb)
    assert np.array_equal(ab, bb) and np.abs(aw - bw).max() <= 1e-5 + 1e-12
    assert [m.texture for m in sb.materials] == [m.texture for m in sa.materials]   # unused ones too
    assert main(["info", str(out)]) == 0
    assert "1290 vertices" in capsys.readouterr().out


def test_existing_output_needs_force_and_is_left_alone(p0_glb, chars_dir, tmp_path, capsys):
    out = tmp_path / "p0.skc"
    out.write_bytes(b"mine")
    assert main(["import-mesh", str(chars_dir / "P0.bnc"), str(p0_glb), "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err and out.read_bytes() == b"mine"


def test_a_file_without_a_skinned_mesh_is_one_line(chars_dir, tmp_path, capsys):
    bvh = tmp_path / "x.glb"
    bvh.write_bytes(b"glTF\x02\x00\x00\x00\x10\x00\x00\x00" + b"\x00" * 4)
    assert main(["import-mesh", str(chars_dir / "P0.bnc"), str(bvh), "-o", str(tmp_path / "o.skc")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "x.glb" in err and not (tmp_path / "o.skc").exists()


def _one_triangle(sk: Skeleton, joints, weights) -> MeshArrays:
    return MeshArrays(np.eye(3), np.zeros((3, 2)), np.array([[0, 1, 2]]), np.zeros(1, np.int64),
                      np.asarray(joints), np.asarray(weights), [ma.formats.skc.Material("NULL")])


def test_more_influences_than_the_game_are_dropped_with_a_note(chars_dir):
    sk = Skeleton.from_bnc(ma.read(chars_dir / "P0.bnc"))
    bones = sk.bone_nodes[:7]
    w = np.array([0.3, 0.2, 0.15, 0.15, 0.1, 0.06, 0.04])
    skc, notes = build_skc(sk, _one_triangle(sk, np.tile(bones, (3, 1)), np.tile(w, (3, 1))))
    s = skc.skins[0]
    assert s.max_influences == GAME_MAX_INFLUENCES
    assert np.allclose(s.influence_weights.sum(axis=1), 1.0, atol=1e-9)
    assert len(notes) == 1 and "more than 5 influences" in notes[0] and "0.1000" in notes[0]


def test_weights_on_a_dummy_are_refused(chars_dir):
    sk = Skeleton.from_bnc(ma.read(chars_dir / "P0.bnc"))
    d = int(sk.dummy_nodes[0])
    with pytest.raises(ma.formats.MeteorError, match="a dummy"):
        build_skc(sk, _one_triangle(sk, [[d]] * 3, [[1.0]] * 3))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 5), max_size=60))
def test_run_lengths_round_trip(values):
    assert from_run_lengths(run_lengths(values), "t", 1000).tolist() == values


def _glb(doc: dict, blob: bytes) -> bytes:
    import json
    import struct
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    return (struct.pack("<4sII", b"glTF", 2, 28 + len(js) + len(blob)) + struct.pack("<II", len(js), 0x4E4F534A)
            + js + struct.pack("<II", len(blob), 0x004E4942) + blob)


_VALUES = st.one_of(st.integers(-3, 70000), st.none(), st.text(max_size=3), st.floats(allow_nan=True),
                    st.lists(st.integers(-1, 5), max_size=3), st.just({}))


@settings(max_examples=50, deadline=None)
@given(data=st.data())
def test_a_mangled_glb_is_a_clean_error(p0_glb, chars_dir, tmp_path_factory, data):
    """Any field of the mesh, skin, accessors or extras set to anything: the result or a
    MeteorError (FormatError) naming the file, never another exception."""
    import json
    import struct
    from meteor_anim.errors import MeteorError
    from meteor_anim.inputs.gltf_mesh import read_gltf_mesh
    raw = p0_glb.read_bytes()
    n = struct.unpack_from("<I", raw, 12)[0]
    doc = json.loads(raw[20:20 + n])
    blob = raw[20 + n + 8:]
    doc.pop("animations", None)
    doc.pop("extras", None)                       # the 574-pose table: not the mesh's
    for sc in doc.get("scenes", []):
        sc.pop("extras", None)
    targets = [("meshes", 0, "primitives", 0, "attributes"), ("meshes", 0, "primitives", 1), ("skins", 0),
               ("accessors", 0), ("accessors", 3), ("nodes", len(doc["nodes"]) - 1),
               ("meshes", 0, "extras", "meteor_anim", "skc")]
    path = data.draw(st.sampled_from(targets))
    obj = doc
    for k in path:
        obj = obj[k]
    key = data.draw(st.sampled_from(sorted(obj)))
    obj[key] = data.draw(_VALUES)
    sk = Skeleton.from_bnc(ma.read(chars_dir / "P0.bnc"))
    f = tmp_path_factory.mktemp("m") / "m.glb"
    f.write_bytes(_glb(doc, blob))
    try:
        read_gltf_mesh(f, sk)
    except MeteorError as e:
        assert "m.glb" in str(e)
