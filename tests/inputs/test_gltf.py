"""The glTF reader of the importer: sampling by the spec (LINEAR, STEP, CUBICSPLINE),
node matrices, buffers (GLB, data URI, a .bin beside the .gltf), and malformed files."""
from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pygltflib as G
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.errors import FormatError
from meteor_anim.inputs import gltf
from meteor_anim.runtime import quat

from tests.outputs.helpers import sample_channel


def _doc(times, values, path="translation", interp="LINEAR", nodes=None, uri=None) -> G.GLTF2:
    times = np.asarray(times, np.float32)
    values = np.asarray(values, np.float32)
    blob = times.tobytes() + values.tobytes()
    w = values.shape[1]
    nodes = nodes or [G.Node(name="a", children=[1]), G.Node(name="b")]
    g = G.GLTF2(asset=G.Asset(version="2.0"), nodes=nodes, scenes=[G.Scene(nodes=[0])], scene=0,
                buffers=[G.Buffer(byteLength=len(blob), uri=uri)],
                bufferViews=[G.BufferView(buffer=0, byteOffset=0, byteLength=times.nbytes),
                             G.BufferView(buffer=0, byteOffset=times.nbytes, byteLength=values.nbytes)],
                accessors=[G.Accessor(bufferView=0, componentType=G.FLOAT, count=len(times), type=G.SCALAR,
                                      min=[float(times.min())], max=[float(times.max())]),
                           G.Accessor(bufferView=1, componentType=G.FLOAT, count=len(values),
                                      type={3: G.VEC3, 4: G.VEC4}[w])],
                animations=[G.Animation(name="x", samplers=[G.AnimationSampler(input=0, output=1, interpolation=interp)],
                                        channels=[G.AnimationChannel(sampler=0, target=G.AnimationChannelTarget(
                                            node=1, path=path))])])
    g.set_binary_blob(blob)
    return g


def _glb(g: G.GLTF2) -> bytes:
    return b"".join(g.save_to_bytes())


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.1, 1.0), min_size=1, max_size=6), st.data())
def test_linear_sampling_matches_the_spec(gaps, data) -> None:
    """Translations lerp and rotations slerp on the shortest arc between keys; outside the
    keys the end values hold (the output tests' own sampler as reference; it interpolates
    in float32, hence the tolerance)."""
    times = np.cumsum([0.0] + gaps)
    k = len(times)
    tr = np.array([[data.draw(st.floats(-5, 5)) for _ in range(3)] for _ in range(k)])
    q = np.array([[data.draw(st.floats(-1, 1)) for _ in range(4)] for _ in range(k)])
    q[np.linalg.norm(q, axis=1) < 0.1] = [0, 0, 0, 1]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    ts = np.linspace(-0.2, times[-1] + 0.2, 23)
    for path, vals in (("translation", tr), ("rotation", q)):
        s = gltf.parse(_glb(_doc(times, vals, path)), "t.glb")
        ch = s.animations[0].channels[0]
        got = ch.sample(ts)
        t32, v32 = times.astype(np.float32), vals.astype(np.float32)
        for t, g in zip(ts, got):
            want = sample_channel(t32, v32, float(t), path)
            if path == "rotation":
                want = np.array([want[3], want[0], want[1], want[2]])
                assert min(np.abs(g - want).max(), np.abs(g + want).max()) < 1e-4
            else:
                assert np.abs(g - want).max() < 1e-4


def test_step_and_cubic_spline() -> None:
    s = gltf.parse(_glb(_doc([0, 1, 2], [[0, 0, 0], [1, 0, 0], [2, 0, 0]], interp="STEP")), "s.glb")
    got = s.animations[0].channels[0].sample(np.array([0.5, 0.999, 1.0, 1.5, 9.0]))
    assert got[:, 0].tolist() == [0, 0, 1, 1, 2]
    # CUBICSPLINE: (in-tangent, value, out-tangent) per key; a Hermite curve
    vals = [[0, 0, 0], [0, 0, 0], [2, 0, 0],      # key 0: value 0, out-tangent 2
            [0, 0, 0], [1, 0, 0], [0, 0, 0]]      # key 1: in-tangent 0, value 1
    s = gltf.parse(_glb(_doc([0, 1], vals, interp="CUBICSPLINE")), "c.glb")
    u = 0.25
    want = (2 * u ** 3 - 3 * u ** 2 + 1) * 0 + (u ** 3 - 2 * u ** 2 + u) * 2 + (-2 * u ** 3 + 3 * u ** 2) * 1
    assert abs(s.animations[0].channels[0].sample(np.array([u]))[0, 0] - want) < 1e-6


def test_node_matrix_and_tree() -> None:
    r = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.7)
    m = np.eye(4)
    m[:3, :3] = quat.to_matrix(r) * 2.0
    m[:3, 3] = [1, 2, 3]
    nodes = [G.Node(name="a", children=[1], matrix=m.T.reshape(-1).tolist()), G.Node(name="b")]
    s = gltf.parse(_glb(_doc([0, 1], [[0, 0, 0], [1, 1, 1]], nodes=nodes)), "m.glb")
    assert s.parents.tolist() == [-1, 0] and s.names == ["a", "b"]
    assert np.allclose(s.translations[0], [1, 2, 3]) and np.allclose(s.scales[0], 2.0)
    assert min(np.abs(s.rotations[0] - r).max(), np.abs(s.rotations[0] + r).max()) < 1e-9


def test_buffers_from_data_uri_and_a_file_beside(tmp_path: Path) -> None:
    g = _doc([0, 1], [[0, 0, 0], [1, 2, 3]])
    blob = g.binary_blob()
    g.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    s = gltf.parse(g.to_json().encode(), "d.gltf")
    assert np.allclose(s.animations[0].channels[0].values[1], [1, 2, 3])
    g.buffers[0].uri = "move.bin"
    (tmp_path / "move.bin").write_bytes(blob)
    text = g.to_json().encode()
    assert np.allclose(gltf.parse(text, "m.gltf", base_dir=tmp_path).animations[0].channels[0].values[1], [1, 2, 3])
    with pytest.raises(FormatError, match="external file"):
        gltf.parse(text, "m.gltf")
    g.buffers[0].uri = "../secret.bin"
    with pytest.raises(FormatError, match="only files beside"):
        gltf.parse(g.to_json().encode(), "m.gltf", base_dir=tmp_path)


def _edit(doc: dict, what: str) -> dict:
    if what == "cycle":
        doc["nodes"][1]["children"] = [0]
    elif what == "two-parents":
        doc["nodes"].append({"name": "c", "children": [1]})
    elif what == "count":
        doc["accessors"][1]["count"] = 1000
    elif what == "ctype":
        doc["accessors"][1]["componentType"] = 5121
    elif what == "interp":
        doc["animations"][0]["samplers"][0]["interpolation"] = "BEZIER"
    elif what == "node":
        doc["animations"][0]["channels"][0]["target"]["node"] = 9
    elif what == "sparse":
        doc["accessors"][1]["sparse"] = {"count": 1, "indices": {"bufferView": 0, "componentType": 5125},
                                         "values": {"bufferView": 1}}
    elif what == "type":
        doc["nodes"][0]["translation"] = ["x", 0, 0]
    return doc


@pytest.mark.parametrize("what, words", [
    ("cycle", "own ancestor"), ("two-parents", "two parents"), ("count", "elements need"),
    ("order", "before the key before it"), ("ctype", "must be FLOAT"), ("interp", "BEZIER"),
    ("node", "target node 9 is outside"), ("sparse", "sparse"), ("type", "not a glTF document|expected 3 numbers")])
def test_malformed_documents(what, words) -> None:
    g = _doc([0, 1, 0.5] if what == "order" else [0, 1, 2], [[0, 0, 0], [1, 1, 1], [2, 2, 2]])
    blob = g.binary_blob()
    doc = _edit(json.loads(g.to_json()), what)
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    with pytest.raises(FormatError, match=words):
        gltf.parse(json.dumps(doc).encode(), "bad.gltf")


def test_glb_container_errors() -> None:
    data = bytearray(_glb(_doc([0, 1], [[0, 0, 0], [1, 1, 1]])))
    with pytest.raises(FormatError, match="header says"):
        gltf.parse(bytes(data[:-4]), "x.glb")
    bad = bytearray(data)
    bad[4] = 3
    with pytest.raises(FormatError, match="version 3") as e:
        gltf.parse(bytes(bad), "x.glb")
    assert e.value.offset == 4
