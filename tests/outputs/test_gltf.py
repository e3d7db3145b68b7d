"""glTF / GLB export: validator-clean, and what the file says equals what the runtime plays."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.model.character import load_character
from meteor_anim.outputs import ExportOptions, prepare_clips, select_poses
from meteor_anim.outputs.batch import export_character
from meteor_anim.outputs.gltf import _skin_arrays, build_gltf, document_json

from .helpers import (GltfFile, animation_world, character_height, quat_xyzw_to_matrix, runtime_pose,
                      runtime_world, trs_matrix, validate, world_matrices)


def _scale() -> float:
    from meteor_anim.spaces import DEFAULT_GLTF_SCALE
    return float(DEFAULT_GLTF_SCALE)


# ---------------------------------------------------------------------------------------
# the Khronos validator
# ---------------------------------------------------------------------------------------
def test_validator_reports_no_errors_or_warnings(real_glb, synth_glb, synth_folder, tmp_path):
    text = Path(export_character(synth_folder, 1, tmp_path, ExportOptions(format="gltf", poses=range(0, 60)))
                .paths[0])
    files = [real_glb[0], real_glb[1], synth_glb, text]
    reports = validate(files)
    assert len(reports) == len(files)
    for f, rep in zip(files, reports):
        issues = rep["issues"]
        msgs = [(m["code"], m.get("pointer"), m["message"]) for m in issues["messages"]]
        assert issues["numErrors"] == 0, (f.name, msgs[:20])
        assert issues["numWarnings"] == 0, (f.name, msgs[:20])
        assert issues["numInfos"] == 0, (f.name, msgs[:20])
        assert rep["info"]["hasSkins"] and rep["info"]["hasTextures"]
        assert rep["info"]["maxInfluences"] >= 3


# ---------------------------------------------------------------------------------------
# structure
# ---------------------------------------------------------------------------------------
def test_nodes_joints_and_animations(real_glb, real_character, synth_glb, synth_character):
    p1 = load_character(real_character.folder, 1)
    for path, ch, loader in ((real_glb[0], real_character, "pygltflib"), (real_glb[1], p1, "pygltflib"),
                             (synth_glb, synth_character, "json")):
        f = GltfFile(path, loader)
        g = f.gltf
        sk = ch.skeleton
        assert [n.name for n in g.nodes[:sk.num_nodes]] == sk.names
        assert len(g.skins) == 1 and g.skins[0].joints == list(range(sk.num_nodes))
        assert sk.num_nodes == 36   # 30 bones + 6 dummies, every one a joint
        playable = ch.playable_poses()
        assert len(g.animations) == len(playable)
        assert [a.name for a in g.animations] == [f"{p.id} {p.name}" if p.name else f"{p.id}" for p in playable]
        # the skinned character mesh; a weapon's rigid parts (P1 holds its own, issue 23) hang under a hand
        mesh_nodes = [i for i, n in enumerate(g.nodes) if n.mesh is not None
                      and (n.extras or {}).get("kind") != "weapon_part"]
        assert len(mesh_nodes) == 1 and mesh_nodes[0] in g.scenes[0].nodes
        assert g.nodes[mesh_nodes[0]].skin == 0
    assert len(GltfFile(synth_glb, "json").gltf.animations) > 450   # the shared frames make ~480 playable


def test_pygltflib_rereads_synthetic_export(synth_folder, synth_character, tmp_path):
    ids = [p.id for p in synth_character.playable_poses()][:60]
    r = export_character(synth_folder, 0, tmp_path, ExportOptions(poses=ids))
    g = GltfFile(Path(r.paths[0]), "pygltflib").gltf
    assert len(g.animations) == 60 and len(g.skins[0].joints) == synth_character.skeleton.num_nodes
    assert g.animations[0].extras["meteor_anim"]["id"] == ids[0]


def test_inverse_bind_matrices_times_rest_world_is_identity(real_glb):
    for path in real_glb.values():
        f = GltfFile(path)
        skin = f.gltf.skins[0]
        ibm = f.accessor(skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)   # column-major
        t, r, s = f.node_trs()
        world = world_matrices(f.parents(), trs_matrix(t, r, s))[skin.joints]
        prod = np.einsum("nij,njk->nik", world, ibm.astype(float))
        assert np.abs(prod - np.eye(4)).max() < 1e-5


def test_mesh_attributes(real_glb, real_character):
    from meteor_anim.spaces import convert_positions
    f = GltfFile(real_glb[0])
    mesh = real_character.mesh
    prims = f.gltf.meshes[0].primitives
    a = prims[0].attributes
    pos = f.accessor(a.POSITION)
    want = convert_positions(mesh.positions.astype(np.float64), "native", "gltf", _scale())
    assert np.abs(pos - want).max() < 1e-6
    uv = f.accessor(a.TEXCOORD_0)
    assert np.allclose(uv[:, 0], mesh.uvs[:, 0]) and np.allclose(uv[:, 1], 1.0 - mesh.uvs[:, 1], atol=1e-6)
    nrm = f.accessor(a.NORMAL)
    assert np.abs(np.linalg.norm(nrm, axis=1) - 1).max() < 1e-5
    # one primitive per material that has triangles, all triangles kept
    used = np.unique(mesh.triangle_materials)
    assert len(prims) == len(used)
    idx = np.concatenate([f.accessor(p.indices) for p in prims])
    assert len(idx) == 3 * len(mesh.triangles)
    got = np.sort(np.sort(idx.reshape(-1, 3), axis=1), axis=0)
    assert np.array_equal(got, np.sort(np.sort(mesh.triangles, axis=1), axis=0))
    # skin: weights sum to 1, unused slots are joint 0, same influences as the mesh
    j = f.accessor(a.JOINTS_0).astype(int)
    w = f.accessor(a.WEIGHTS_0).astype(float)
    assert np.abs(w.sum(1) - 1).max() < 1e-6 and (j[w == 0] == 0).all()
    dense = np.zeros((len(j), 36))
    np.add.at(dense, (np.repeat(np.arange(len(j)), 4), j.ravel()), w.ravel())
    want_dense = np.zeros_like(dense)
    k = mesh.joints.shape[1]
    np.add.at(want_dense, (np.repeat(np.arange(len(j)), k), mesh.joints.ravel()), mesh.weights.ravel())
    assert np.abs(dense - want_dense).max() < 1e-5


def test_materials_and_textures(real_glb, real_character):
    f = GltfFile(real_glb[0])
    g = f.gltf
    mats = real_character.mesh.materials
    used = [m for i, m in enumerate(mats) if (real_character.mesh.triangle_materials == i).any()]
    assert len(g.materials) == len(used)
    for gm, mm in zip(g.materials, used):
        # "ALPHA" textures are cut-outs (alpha 0 or 255): alpha test, depth writes kept
        assert gm.alphaMode == ("MASK" if mm.material.option.upper() == "ALPHA" else "OPAQUE")
        assert gm.alphaCutoff == (0.5 if gm.alphaMode == "MASK" else None)
        assert bool(gm.doubleSided) == bool(mm.material.two_side)
        tex = g.textures[gm.pbrMetallicRoughness.baseColorTexture.index]
        img = g.images[tex.source]
        view = g.bufferViews[img.bufferView]
        data = f.blob[view.byteOffset:view.byteOffset + view.byteLength]
        if mm.texture_path.suffix.lower() == ".tga":
            from io import BytesIO
            from PIL import Image
            assert img.mimeType == "image/png" and data[:4] == b"\x89PNG"
            png = np.asarray(Image.open(BytesIO(data)))
            tga = np.asarray(Image.open(mm.texture_path).convert("RGBA"))
            assert np.array_equal(png, tga)   # lossless, alpha kept, same orientation
        else:
            assert img.mimeType == "image/jpeg" and data == mm.texture_path.read_bytes()
    assert len(g.images) == 2   # each texture embedded once


def test_alpha_blend_keeps_blend(data_dir, tmp_path, real_character):
    assert any(m.alpha_blend for m in real_character.mesh.materials)     # P0 has "ALPHA" materials
    r = export_character(data_dir, 0, tmp_path, ExportOptions(alpha="blend", poses=[0]))
    g = GltfFile(Path(r.paths[0])).gltf
    modes = {m.name: (m.alphaMode, m.alphaCutoff) for m in g.materials}
    used = [m for i, m in enumerate(real_character.mesh.materials) if (real_character.mesh.triangle_materials == i).any()]
    assert [v for v in modes.values()] == [("BLEND" if m.alpha_blend else "OPAQUE", None) for m in used]
    issues = validate([Path(r.paths[0])])[0]["issues"]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0


def test_alpha_mode_is_checked() -> None:
    import pytest
    from meteor_anim.errors import MeteorError
    with pytest.raises(MeteorError, match="alpha mode 'fade'"):
        ExportOptions(alpha="fade")


def test_null_and_missing_textures(data_dir, tmp_path):
    from meteor_anim.synthetic import make_game_folder
    game = make_game_folder(data_dir, tmp_path / "game", characters=(0,), shared_frames=None)
    skc = formats.read(game / "p0.skc")
    skc.skins[0].materials[0].texture = "NULL"
    skc.skins[0].materials[2].texture = "no_such_texture.tga"
    formats.write(skc, game / "p0.skc")
    r = export_character(game, 0, tmp_path / "out", ExportOptions(poses=[0]))
    assert any("no_such_texture.tga" in w for w in r.warnings)
    g = GltfFile(Path(r.paths[0])).gltf
    assert g.materials[0].pbrMetallicRoughness.baseColorTexture is None
    assert g.materials[2].pbrMetallicRoughness.baseColorTexture is None
    assert g.materials[1].pbrMetallicRoughness.baseColorTexture is not None
    rep = validate([Path(r.paths[0])])[0]["issues"]
    assert rep["numErrors"] == 0 and rep["numWarnings"] == 0


def test_five_influences_use_a_second_joint_set(data_dir, tmp_path):
    """The game's meshes have up to 5 influences per vertex: JOINTS_1/WEIGHTS_1 carry the rest."""
    from meteor_anim.synthetic import make_game_folder
    game = make_game_folder(data_dir, tmp_path / "game", characters=(0,), shared_frames=None)
    skc = formats.read(game / "p0.skc")
    s = skc.skins[0]
    v = s.num_vertices
    k = s.influence_bones.shape[1]
    bones = np.zeros((v, 5), np.int32)
    weights = np.zeros((v, 5))
    bones[:, :k] = s.influence_bones
    weights[:, :k] = s.influence_weights
    counts = s.influence_counts.copy()
    few = np.nonzero(counts == 3)[0][:50]   # give 50 vertices five distinct influences
    for i in few:
        used = set(bones[i, :3].tolist())
        extra = [b for b in range(30) if b not in used][:2]
        bones[i, 3:5] = extra
        weights[i, :5] = [0.4, 0.2, 0.2, 0.1, 0.1]
        counts[i] = 5
    s.influence_bones, s.influence_weights, s.influence_counts = bones, weights, counts
    formats.write(skc, game / "p0.skc")
    r = export_character(game, 0, tmp_path / "out", ExportOptions(poses=[0]))
    f = GltfFile(Path(r.paths[0]))
    a = f.gltf.meshes[0].primitives[0].attributes
    assert a.JOINTS_1 is not None and a.WEIGHTS_1 is not None
    w = np.concatenate([f.accessor(a.WEIGHTS_0), f.accessor(a.WEIGHTS_1)], axis=1).astype(float)
    j = np.concatenate([f.accessor(a.JOINTS_0), f.accessor(a.JOINTS_1)], axis=1).astype(int)
    assert np.abs(w.sum(1) - 1).max() < 1e-6 and ((w > 0).sum(1)[few] == 5).all()
    assert (j[w == 0] == 0).all()
    rep = validate([Path(r.paths[0])])[0]
    assert rep["issues"]["numErrors"] == 0 and rep["issues"]["numWarnings"] == 0
    assert rep["info"]["maxInfluences"] == 8   # the validator counts 4 per JOINTS_n set


@settings(max_examples=80, deadline=None)
@given(st.integers(1, 8).flatmap(lambda k: st.tuples(
    st.lists(st.lists(st.integers(0, 9), min_size=k, max_size=k), min_size=1, max_size=20),
    st.lists(st.lists(st.floats(0, 1, allow_nan=False), min_size=k, max_size=k), min_size=1, max_size=20))))
def test_skin_arrays_properties(data):
    jl, wl = data
    n = min(len(jl), len(wl))
    j = np.array(jl[:n], dtype=np.int64)
    w = np.array(wl[:n], dtype=np.float64)
    jj, ww = _skin_arrays(j, w)
    assert jj.shape == ww.shape and jj.shape[1] % 4 == 0 and ww.dtype == np.float32
    assert np.abs(ww.sum(1, dtype=np.float64) - 1).max() < 1e-6
    assert (jj[ww == 0] == 0).all() and (ww >= 0).all()
    for v in range(n):   # no joint twice with weight, same distribution as the input
        nz = jj[v][ww[v] > 0]
        assert len(set(nz.tolist())) == len(nz)
        tot = w[v].sum()
        want = np.zeros(10)
        if tot > 0:
            np.add.at(want, j[v], w[v] / tot)
        else:
            want[j[v][0]] = 1.0  # no weight at all: the first influence takes it
        got = np.zeros(10)
        np.add.at(got, jj[v], ww[v])
        if tot > 0:
            assert np.abs(got - want).max() < 1e-5
        else:
            assert abs(got.sum() - 1) < 1e-6


# ---------------------------------------------------------------------------------------
# animations equal the runtime
# ---------------------------------------------------------------------------------------
def _times(ch, pose_id: int) -> list:
    """Times to compare at: keys, between keys, the end.  A looping pose's runtime wraps
    back to t(LoopStart) once play passes t(LoopEnd) and never shows the frames after it,
    while the animation holds every frame in order (see docs/export.md); there only times up
    to t(LoopEnd) compare, and :func:`test_frames_after_an_inner_loop_are_kept` checks the rest."""
    c = ch.clip(pose_id)
    d = c.duration
    ts = [0.0, float(c.key_times[len(c.key_times) // 2]), 0.37 * d, 0.71 * d, 0.999 * d, d]
    if c.loop is not None:
        a = c.timing.loop_seconds[1]
        ts = [t for t in ts if t <= a] + [0.5 * a, a]
    return ts


def _compare(path: Path, ch, pose_ids, space_scale: float, loader: str = "pygltflib") -> float:
    f = GltfFile(path, loader)
    index = {int(a.name.split()[0]): i for i, a in enumerate(f.gltf.animations)}
    n = ch.skeleton.num_nodes
    worst = 0.0
    height = None
    for pid in pose_ids:
        for t in _times(ch, pid):
            got = animation_world(f, index[pid], t)[:n, :3, 3]
            want = runtime_world(ch, pid, t, space_scale)
            if height is None:
                height = character_height(runtime_world(ch, pid, 0.0, space_scale))
            worst = max(worst, float(np.abs(got - want).max()) / height)
    return worst


def test_real_animations_match_runtime(real_glb, real_character):
    ids = [p.id for p in real_character.playable_poses()]
    assert _compare(real_glb[0], real_character, ids, _scale()) < 1e-4


def _sample_ids(ch, n: int = 40) -> list:
    """Random poses plus every kind of timing: loops (to the end and inside), speed segments."""
    ids = [p.id for p in ch.playable_poses()]
    rng = np.random.default_rng(5)
    pick = set(rng.choice(ids, size=min(n, len(ids)), replace=False).tolist())
    loops_end = [i for i in ids if ch.clip(i).loop is not None and ch.clip(i).loop[1] == ch.pose(i).end]
    loops_in = [i for i in ids if ch.clip(i).loop is not None and ch.clip(i).loop[1] < ch.pose(i).end]
    fast = [i for i in ids if any(s.speed not in (None, 0, 1) for s in ch.pose(i).segments)]
    return sorted(pick | set(loops_end[:5]) | set(loops_in[:5]) | set(fast[:10]))


def test_synthetic_animations_match_runtime(synth_glb, synth_character):
    ids = _sample_ids(synth_character)
    assert len(ids) >= 40
    assert _compare(synth_glb, synth_character, ids, _scale(), "json") < 1e-4


def test_frames_after_an_inner_loop_are_kept(real_glb, real_character):
    """Poses whose loop ends before End (P0 pose 140: frames 218..308, loop 239..282):
    the animation shows every frame at its key time, the tail included."""
    from meteor_anim.spaces import convert_positions
    ch = real_character
    f = GltfFile(real_glb[0])
    index = {int(a.name.split()[0]): i for i, a in enumerate(f.gltf.animations)}
    inner = [p.id for p in ch.playable_poses() if ch.clip(p.id).loop is not None and ch.clip(p.id).loop[1] < p.end]
    assert 140 in inner
    from meteor_anim.runtime.jobs import local_to_model
    for pid in inner:
        clip = ch.clip(pid)
        for k in range(clip.loop[1] - clip.timing.start + 1, clip.num_keys, 3):
            _, wp, _ = local_to_model(ch.skeleton.parents, clip.rotations[k:k + 1], clip.translations[k:k + 1])
            want = convert_positions(np.asarray(wp[0], float), "native", "gltf", _scale())
            got = animation_world(f, index[pid], float(clip.key_times[k]))[:ch.skeleton.num_nodes, :3, 3]
            assert np.abs(got - want).max() < 1e-4 * character_height(want)


def test_keys_are_the_game_key_times(synth_glb, synth_character):
    """One key per frame at the game's key times, the last at the duration (the key time of
    End; no extra key since issue 9), loops and one-shots alike."""
    f = GltfFile(synth_glb, "json")
    ch = synth_character
    index = {int(a.name.split()[0]): i for i, a in enumerate(f.gltf.animations)}
    seen = {"loop": 0, "one-shot": 0}
    for pid in [p.id for p in ch.playable_poses()][:200]:
        c = ch.clip(pid)
        anim = f.gltf.animations[index[pid]]
        s = anim.samplers[anim.channels[0].sampler]
        times = f.accessor(s.input)
        assert len(times) == c.num_keys
        assert abs(times[-1] - c.duration) < 1e-5 and np.all(np.diff(times) > 0)
        assert np.allclose(times, c.key_times, atol=1e-5)
        seen["loop" if c.loop is not None else "one-shot"] += 1
    assert seen["loop"] and seen["one-shot"]


def test_rotation_keys_are_hemisphere_continuous(synth_glb):
    f = GltfFile(synth_glb, "json")
    for anim in f.gltf.animations[:100]:
        for ch in anim.channels:
            if ch.target.path == "rotation":
                v = f.accessor(anim.samplers[ch.sampler].output).astype(float)
                assert (np.einsum("ki,ki->k", v[1:], v[:-1]) >= 0).all()
                assert np.abs(np.linalg.norm(v, axis=1) - 1).max() < 1e-6


# ---------------------------------------------------------------------------------------
# root motion
# ---------------------------------------------------------------------------------------
def _wxyz_matrix(q) -> np.ndarray:
    q = np.asarray(q, float)
    return quat_xyzw_to_matrix(np.array([q[1], q[2], q[3], q[0]]))


def test_root_motion_modes(synth_folder, synth_character, tmp_path):
    from meteor_anim.spaces import convert_positions
    ch = synth_character
    sk = ch.skeleton
    rm = sk.root_motion_node
    assert sk.names[rm] == "d_base" and sk.parents[rm] == -1
    # poses where d_base travels (the synthetic character.amb walks it along +X)
    src0 = [p.id for p in ch.playable_poses() if p.source == 0]
    one_shot = next(i for i in src0 if ch.clip(i).loop is None and ch.clip(i).num_keys >= 10)
    ids = sorted(set(src0[:12]) | {one_shot})
    paths = {m: Path(export_character(synth_folder, 0, tmp_path / m, ExportOptions(poses=ids, root_motion=m))
                     .paths[0]) for m in ("keep", "bake", "drop")}
    files = {m: GltfFile(p, "json") for m, p in paths.items()}
    for rep in validate(list(paths.values())):
        assert rep["issues"]["numErrors"] == 0 and rep["issues"]["numWarnings"] == 0
    # d_base is animated only when kept
    for m, f in files.items():
        animated = {c.target.node for a in f.gltf.animations for c in a.channels}
        assert (rm in animated) == (m == "keep"), m
    rest_m = np.eye(4)
    rest_m[:3, :3] = _wxyz_matrix(sk.rest_rotations[rm])
    rest_m[:3, 3] = sk.rest_translations[rm]
    for i, pid in enumerate(ids):
        clip = ch.clip(pid)
        d0 = np.eye(4)
        d0[:3, :3] = _wxyz_matrix(clip.rotations[0, rm])
        d0[:3, 3] = clip.translations[0, rm]
        for t in _times(ch, pid)[:4]:
            wr, wp = runtime_pose(ch, pid, t, space="native")
            dt = np.eye(4)
            dt[:3, :3] = _wxyz_matrix(wr[rm])
            dt[:3, 3] = wp[rm]
            h = character_height(wp)
            for mode, m in (("bake", rest_m @ np.linalg.inv(d0)), ("drop", rest_m @ np.linalg.inv(dt))):
                want = wp @ m[:3, :3].T + m[:3, 3]
                want = convert_positions(want, "native", "gltf", _scale())
                got = animation_world(files[mode], i, t)[:sk.num_nodes, :3, 3]
                keep = np.arange(sk.num_nodes) != rm   # d_base itself sits at rest in both modes
                assert np.abs(got - want)[keep].max() < 1e-4 * h * _scale(), (mode, pid, t)
                assert np.allclose(got[rm], convert_positions(sk.rest_translations[rm].astype(float), "native",
                                                              "gltf", _scale()), atol=1e-6)
    # baked: the body travels; dropped: it stays in place (a one-shot pose, first to last frame)
    f_b, f_d = files["bake"], files["drop"]
    i, pid = next((i, p) for i, p in enumerate(ids)
                  if ch.clip(p).loop is None and ch.clip(p).num_keys >= 10)
    t_end = ch.clip(pid).duration
    hips = sk.index("b")
    travel_b = animation_world(f_b, i, t_end)[hips, :3, 3] - animation_world(f_b, i, 0)[hips, :3, 3]
    travel_d = animation_world(f_d, i, t_end)[hips, :3, 3] - animation_world(f_d, i, 0)[hips, :3, 3]
    assert abs(travel_b[0]) > 10 * abs(travel_d[0]) and abs(travel_b[0]) > 0.01


# ---------------------------------------------------------------------------------------
# extras: the pose table
# ---------------------------------------------------------------------------------------
def test_pose_table_in_extras(synth_glb, synth_character):
    ch = synth_character
    g = GltfFile(synth_glb, "json").gltf
    table = g.extras["meteor_anim"]
    assert table["schema"] == "meteor-anim pose table" and table["version"] == 2
    assert table["space"] == "gltf" and table["root_motion"] == "keep" and table["root_motion_node"] == "d_base"
    assert len(table["poses"]) == len(ch.poses.poses) == 574
    by_id = {e["id"]: e for e in table["poses"]}
    for i, a in enumerate(g.animations):
        e = a.extras["meteor_anim"]
        assert e == by_id[e["id"]] and e["animation"] == i and e["playable"]
        assert abs(e["duration"] - ch.clip(e["id"]).duration) < 1e-5
    empty = [e for e in table["poses"] if not e["playable"]]
    assert len(empty) == sum(1 for p in ch.poses if p.empty) > 90
    assert all(e["animation"] is None for e in empty)
    # a pose with segments at speed 2 (pose 24): times on the game's clock
    e24 = by_id[24]
    assert [s["speed"] for s in e24["segments"]] and any(s["speed"] == 2 for s in e24["segments"])
    attacks = [(e, a) for e in table["poses"] for a in e["attacks"] if e["animation"] is not None]
    assert attacks
    for e, a in attacks[:50]:
        tm = ch.clip(e["id"]).timing
        if a["start"] <= e["end"] and a["end"] >= e["start"]:   # key times of its (clamped) frames
            assert abs(a["start_time"] - tm.key_time(max(a["start"], e["start"]))) < 1e-5
            assert abs(a["end_time"] - tm.key_time(min(a["end"], e["end"]))) < 1e-5
        assert e["windows"] == tm.windows()
        assert (e["entry_frame"], e["entry_frame_after_attack"]) == (tm.entry_frame, tm.entry_frame_after_attack)
        assert all(isinstance(b, str) and " " not in b for b in a["bones"])
    assert any(e["next_poses"] for e in table["poses"]) and any(e["link"] is not None for e in table["poses"])
    loops = [e for e in table["poses"] if e["loop"]]
    assert loops and all(e["loop"]["start_time"] <= e["loop"]["end_time"] for e in loops)
    holds = [e for e in loops if e["loop"]["start_frame"] == e["loop"]["end_frame"]]   # LoopStart == LoopEnd
    assert holds and all(e["loop"]["start_time"] == e["loop"]["end_time"] for e in holds)
    by_id295 = by_id[295]
    assert by_id295["name"] == "刀輕右揮"


def test_root_displacement_in_extras(synth_glb, synth_character):
    from meteor_anim.spaces import convert_positions
    ch = synth_character
    g = GltfFile(synth_glb, "json").gltf
    rm = ch.skeleton.root_motion_node
    for a in g.animations[:50]:
        e = a.extras["meteor_anim"]
        c = ch.clip(e["id"])
        want = convert_positions((c.translations[-1, rm] - c.translations[0, rm]).astype(float), "native",
                                 "gltf", _scale())
        assert np.allclose(e["root_displacement"], want, atol=1e-6)


# ---------------------------------------------------------------------------------------
# serialisation, formats, options
# ---------------------------------------------------------------------------------------
def _drop_false(d, top=True):
    """Leave out ``false`` properties (glTF's default for every boolean), outside extras."""
    if isinstance(d, dict):
        return {k: (v if k == "extras" else _drop_false(v, False)) for k, v in d.items() if v is not False}
    if isinstance(d, list):
        return [_drop_false(v, False) for v in d]
    return d


def test_fast_json_equals_pygltflib_json(real_character):
    """Same document as pygltflib's own ``to_json``, except that extras are kept verbatim
    (pygltflib also strips null and [] inside extras; ours keeps the schema's keys) and
    ``false`` properties (``normalized``, ``doubleSided``: the spec's default) are left out."""
    from pygltflib import delete_empty_keys
    poses, _ = select_poses(real_character)
    b = build_gltf(real_character, prepare_clips(real_character, poses), scale=_scale())
    ours = json.loads(document_json(b.gltf))
    theirs = _drop_false(json.loads(b.gltf.gltf_to_json()))
    entry = ours["animations"][0]["extras"]["meteor_anim"]
    assert {"loop", "link", "segments", "attacks"} <= set(entry)   # null / [] values kept
    assert delete_empty_keys(ours) == theirs


def test_gltf_text_format_is_self_contained(real_character, data_dir, tmp_path):
    r = export_character(data_dir, 0, tmp_path, ExportOptions(format="gltf"))
    p = Path(r.paths[0])
    assert p.name == "p0.gltf"
    doc = json.loads(p.read_text(encoding="utf-8"))
    assert doc["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")
    f = GltfFile(p)
    assert len(f.gltf.animations) == len(real_character.playable_poses())
    ids = [p.id for p in real_character.playable_poses()][:3]
    assert _compare(p, real_character, ids, _scale()) < 1e-4


def test_scale_and_lod_options(data_dir, tmp_path, real_character):
    r = export_character(data_dir, 0, tmp_path, ExportOptions(lod="300", scale=1.0, poses=[0]))
    f = GltfFile(Path(r.paths[0]))
    n300 = formats.read(data_dir / "characters" / "p0_300.skc").skins[0].num_vertices
    pos = f.accessor(f.gltf.meshes[0].primitives[0].attributes.POSITION)
    assert len(pos) == n300
    assert 30 < np.ptp(pos[:, 1]) < 45          # game units, Y up: ~37 tall
    assert f.gltf.extras["meteor_anim"]["scale"] == 1.0
    assert _compare(Path(r.paths[0]), real_character, [0], 1.0) < 1e-4
