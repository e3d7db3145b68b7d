"""BVH export: re-read by the tests' own parser, joint positions equal the runtime's."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.outputs import ExportOptions
from meteor_anim.outputs.batch import export_character
from meteor_anim.outputs.bvh import euler_zxy, sidecar_path

from .helpers import Bvh, _axis_matrix, character_height, runtime_world


def _scale() -> float:
    from meteor_anim.spaces import DEFAULT_GLTF_SCALE
    return float(DEFAULT_GLTF_SCALE)


def _pick(ch, n: int = 30) -> list:
    ids = [p.id for p in ch.playable_poses()]
    rng = np.random.default_rng(11)
    pick = set(rng.choice(ids, size=min(n, len(ids)), replace=False).tolist())
    loops = [i for i in ids if ch.clip(i).loop is not None][:6]
    fast = [i for i in ids if any(s.speed not in (None, 0, 1) for s in ch.pose(i).segments)][:6]
    return sorted(pick | set(loops) | set(fast))


@pytest.fixture(scope="module")
def synth_bvh(synth_folder, synth_character, tmp_path_factory):
    ids = _pick(synth_character)
    out = tmp_path_factory.mktemp("bvh")
    r = export_character(synth_folder, 0, out, ExportOptions(format="bvh", poses=ids))
    return Path(r.paths[0]), ids


@pytest.fixture(scope="module")
def real_bvh(data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("bvh_real")
    r = export_character(data_dir, 0, out, ExportOptions(format="bvh"))
    return Path(r.paths[0])


def test_layout(synth_bvh, synth_character):
    path, ids = synth_bvh
    assert path.name == "p0.bvh" and sidecar_path(path).name == "p0.bvh.json"
    b = Bvh(path.read_text())
    sk = synth_character.skeleton
    assert b.names == sk.names                      # every bone and dummy, parents first
    assert b.parents == [int(p) for p in sk.parents]
    assert b.names[0] == "d_base" and b.parents[0] == -1
    assert b.channels[0] == ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    hips = sk.index("b")
    assert b.channels[hips][:3] == ["Xposition", "Yposition", "Zposition"]   # bone 0 moves every frame
    for j, ch in enumerate(b.channels):
        assert ch[-3:] == ["Zrotation", "Xrotation", "Yrotation"]
    leaves = {i for i in range(sk.num_nodes) if i not in set(int(p) for p in sk.parents)}
    assert set(b.end_sites) == leaves
    from meteor_anim.spaces import convert_positions
    want = convert_positions(sk.rest_translations.astype(float), "native", "gltf", _scale())
    assert np.abs(np.array(b.offsets) - want).max() < 1e-6
    assert abs(b.frame_time - 1 / 30) < 1e-8
    side = json.loads(sidecar_path(path).read_text(encoding="utf-8"))
    assert [c["id"] for c in side["clips"]] == ids
    assert sum(c["frames"] for c in side["clips"]) == b.frames == side["frames"]
    first = 0
    for c in side["clips"]:
        assert c["first_frame"] == first
        d = synth_character.clip(c["id"]).duration
        assert abs(c["duration"] - d) < 1e-6
        assert c["frames"] == math.floor(d * 30 + 1e-6) + 1      # every 1/30 s from 0 to the duration
        first += c["frames"]
    table = side["pose_table"]
    assert table["format"] == "bvh" and len(table["poses"]) == 574
    assert {e["id"]: e["animation"] for e in table["poses"] if e["animation"] is not None} == \
        {pid: i for i, pid in enumerate(ids)}


def _check_positions(path: Path, ch, every: int = 1) -> float:
    b = Bvh(path.read_text())
    side = json.loads(sidecar_path(path).read_text(encoding="utf-8"))
    worst = 0.0
    for c in side["clips"]:
        h = character_height(runtime_world(ch, c["id"], 0.0, _scale()))
        clip = ch.clip(c["id"])
        # the runtime loops a looping pose past t(LoopEnd); the BVH plays every frame once
        last = c["frames"] if clip.loop is None else math.floor(clip.timing.loop_seconds[1] * 30 + 1e-6) + 1
        for j in range(0, last, every):
            got = b.world_positions(c["first_frame"] + j)
            want = runtime_world(ch, c["id"], j / 30.0, _scale())
            worst = max(worst, float(np.abs(got - want).max()) / h)
    return worst


def test_synthetic_positions_match_runtime(synth_bvh, synth_character):
    assert _check_positions(synth_bvh[0], synth_character, every=3) < 1e-4


def test_real_positions_match_runtime(real_bvh, real_character):
    assert _check_positions(real_bvh, real_character, every=2) < 1e-4


def test_root_motion_drop_holds_d_base(synth_folder, synth_character, tmp_path):
    ids = [p.id for p in synth_character.playable_poses() if p.source == 0][:5]
    r = export_character(synth_folder, 0, tmp_path, ExportOptions(format="bvh", poses=ids, root_motion="drop"))
    b = Bvh(Path(r.paths[0]).read_text())
    assert np.abs(b.motion[:, :6] - b.motion[0, :6]).max() < 1e-9
    r2 = export_character(synth_folder, 0, tmp_path / "keep", ExportOptions(format="bvh", poses=ids))
    k = Bvh(Path(r2.paths[0]).read_text())
    assert np.ptp(k.motion[:, 0]) > 0.01    # kept: d_base walks along +X


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
    lambda q: sum(x * x for x in q) > 1e-3))
def test_euler_zxy_round_trip(q):
    from meteor_anim.runtime import quat
    q = np.array(q) / np.linalg.norm(q)
    m = np.asarray(quat.to_matrix(q), float)
    z, x, y = euler_zxy(m)
    back = _axis_matrix("Z", z) @ _axis_matrix("X", x) @ _axis_matrix("Y", y)
    assert np.abs(back - m).max() < 1e-6


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi), st.sampled_from([-1.0, 1.0]))
def test_euler_zxy_at_the_pole(a, b, sign):
    m = _axis_matrix("Z", a) @ _axis_matrix("X", sign * math.pi / 2) @ _axis_matrix("Y", b)
    z, x, y = euler_zxy(m)
    back = _axis_matrix("Z", z) @ _axis_matrix("X", x) @ _axis_matrix("Y", y)
    assert np.abs(back - m).max() < 1e-6
