"""Importing animations back into .amb and .pos: round trips through the project's own
exports, appending, other rigs (hand-written BVH + bone map), foreign glTF at glTF's
scale, and the errors that must stop an import before anything is written."""
from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pygltflib as G
import pytest

from meteor_anim import formats
from meteor_anim.errors import FormatError, MeteorError
from meteor_anim.inputs import import_animation, import_files
from meteor_anim.model.clip import build_clip
from meteor_anim.model.skeleton import Skeleton
from meteor_anim.runtime import quat
from meteor_anim.runtime.jobs import local_to_model, sample
from meteor_anim.spaces import DEFAULT_GLTF_SCALE, convert_positions, convert_rotations


def _same_rot(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)).max())


def _original(p0_amb: Path):
    amb = formats.read(p0_amb)
    return amb, amb.frame_indices(np.arange(1, 66))     # pose 0 = frames 1..65


@pytest.mark.parametrize("fmt", ["glb", "bvh"])
def test_round_trip_pose0(fmt, p0_exports, p0_bnc, p0_amb) -> None:
    """P0 pose 0 exported and imported back gives the original frames."""
    imp = import_animation(p0_bnc, p0_exports[fmt], animation=0)
    amb, idx = _original(p0_amb)
    fr = imp.frames
    assert fr.num_frames == 65 and (imp.pose.start, imp.pose.end) == (1, 65)
    assert (imp.pose.loop_start, imp.pose.loop_end) == (1, 65)       # the pose loops over all of it
    assert imp.unmapped == [] and imp.mode == ("rest" if fmt == "glb" else "local")
    assert _same_rot(fr.rotations, amb.rotations[idx]) < 1e-4
    assert _same_rot(fr.dummy_rotations, amb.dummy_rotations[idx]) < 1e-4
    assert np.abs(fr.root_positions - amb.root_positions[idx]).max() < 1e-3
    assert np.abs(fr.dummy_positions - amb.dummy_positions[idx]).max() < 1e-3
    assert (fr.dummy_parents == amb.dummy_parents[idx]).all() and (fr.flags == -1).all()


@pytest.mark.parametrize("fmt", ["glb", "bvh"])
def test_round_trip_every_real_pose(fmt, p0_all_exports, p0_bnc, p0_amb, data_dir) -> None:
    """All 9 playable poses of the real P0, each picked by its pose id from the one file.
    Both exports play every frame once on the game's clock (since issue 9 the BVH too), so
    the frames after a loop that ends before End (P0 poses 140, 144, 150) compare as well."""
    table = formats.read(data_dir / "characters" / "P0.pos")
    amb = formats.read(p0_amb)
    ids = [0, 20, 22, 32, 33, 34, 140, 144, 150]
    for pid in ids:
        p = table.get(pid)
        imp = import_animation(p0_bnc, p0_all_exports[fmt], animation=str(pid))
        idx = amb.frame_indices(np.arange(p.start, p.end + 1))
        assert imp.num_frames == len(idx), pid                 # no segment speeds in these poses
        n = len(idx)
        fr = imp.frames
        assert _same_rot(fr.rotations[:n], amb.rotations[idx][:n]) < 1e-4, pid
        assert _same_rot(fr.dummy_rotations[:n], amb.dummy_rotations[idx][:n]) < 1e-4, pid
        assert np.abs(fr.root_positions[:n] - amb.root_positions[idx][:n]).max() < 1e-3, pid
        assert np.abs(fr.dummy_positions[:n] - amb.dummy_positions[idx][:n]).max() < 1e-3, pid


def _clip_samples(sk: Skeleton, clip, times: np.ndarray):
    ka, kb, al = clip.locate(times)
    r, t = sample(clip.rotations, clip.translations, ka, kb, al.astype(np.float32))
    return local_to_model(sk.parents, np.asarray(r), np.asarray(t))[:2]


@pytest.mark.parametrize("fmt", ["glb", "bvh"])
def test_written_pose_plays_like_the_original(fmt, p0_exports, p0_bnc, p0_amb, data_dir, tmp_path) -> None:
    """The .pos entry reads back, builds a clip from the written .amb, and samples as pose 0
    of the game's files does (world poses at times across two loops)."""
    out, pos = tmp_path / "new.amb", tmp_path / "new.pos"
    res = import_files(p0_bnc, p0_exports[fmt], out, pos=pos, pose_id=7, name="新招式")
    table = formats.read(pos)
    pose = table.get(7)
    assert pose is not None and pose.name == "新招式" and pose.name_codec == "big5"
    assert (pose.source, pose.start, pose.end, pose.loop_start, pose.loop_end) == (1, 1, 65, 1, 65)
    assert res["pose"] == 7 and res["frames"] == 65
    sk = Skeleton.from_bnc(formats.read(p0_bnc))
    new_amb = formats.read(out)
    assert new_amb.num_frames == 66 and new_amb.first_frame == 0       # frame 0 is the rest pose
    mine = build_clip(sk, pose, {1: new_amb})
    ref = build_clip(sk, formats.read(data_dir / "characters" / "P0.pos").get(0), {1: formats.read(p0_amb)})
    assert abs(mine.duration - ref.duration) < 1e-9 and mine.loop == ref.loop
    t = np.linspace(0, 2.5 * ref.duration, 97)
    (r1, p1), (r2, p2) = _clip_samples(sk, mine, t), _clip_samples(sk, ref, t)
    assert _same_rot(r1, r2) < 1e-4 and np.abs(np.asarray(p1) - np.asarray(p2)).max() < 1e-3


def test_imported_pose_plays_with_the_player(p0_exports, p0_bnc, p0_amb, data_dir, tmp_path) -> None:
    """A game folder with the import appended to p0.amb and added to P0.pos: the action
    player plays the new pose tick for tick as it plays pose 0, whose frames it copies."""
    from meteor_anim.model.character import load_character
    from meteor_anim.play import ActionPlayer
    game = tmp_path / "game"
    game.mkdir()
    formats.write(formats.read(p0_bnc), game / "P0.bnc")
    formats.write(formats.read(data_dir / "characters" / "P0.pos"), game / "P0.pos")
    res = import_files(p0_bnc, p0_exports["glb"], game / "p0.amb", append_to=p0_amb, pos=game / "P0.pos",
                       force=True)
    ch = load_character(game, 0, with_mesh=False)
    assert ch.is_playable(res["pose"]) and ch.pose(res["pose"]).start == 650
    # loop="forever": the game leaves a loop on the ground for pose ids it does not list as
    # looping (timing.loop_exit_kind), which pose 0 is and the new id is not
    new, old = ActionPlayer(ch, loop="forever"), ActionPlayer(ch, loop="forever")
    new.play(res["pose"], blend=0.0)
    old.play(0, blend=0.0)
    for _ in range(150):              # 2.6 s: the loop wraps once; ticks never land on a frame boundary
        new.update(0.0173)
        old.update(0.0173)
        assert new.pose == res["pose"] and new.frame - 649 == old.frame
        assert _same_rot(new.local_rot, old.local_rot) < 1e-4
        assert np.abs(new.local_trans - old.local_trans).max() < 1e-3


def test_append_keeps_every_existing_byte(p0_exports, p0_bnc, p0_amb, tmp_path) -> None:
    """--append-to: the output is the old file with only the header's frame count (bytes
    13..16) raised, then the new records."""
    orig = p0_amb.read_bytes()
    out = tmp_path / "p0.amb"
    res = import_files(p0_bnc, p0_exports["bvh"], out, append_to=p0_amb)
    new = out.read_bytes()
    old_count = struct.unpack_from("<i", orig, 13)[0]
    assert new[:13] == orig[:13] and new[17:len(orig)] == orig[17:]
    assert struct.unpack_from("<i", new, 13)[0] == old_count + 65
    changed = [i for i in range(len(orig)) if new[i] != orig[i]]
    assert changed and all(13 <= i < 17 for i in changed)
    amb = formats.read(out)
    assert amb.frame_numbers[-65:].tolist() == list(range(650, 715))
    assert (res["start"], res["end"]) == (650, 714)
    # the appended frames are pose 0's again
    base = formats.read(p0_amb)
    assert _same_rot(amb.rotations[-65:], base.rotations[base.frame_indices(np.arange(1, 66))]) < 1e-4


def test_pose_added_to_an_existing_table(p0_exports, p0_bnc, data_dir, tmp_path) -> None:
    """--pos on an existing table (with --force) adds the pose and keeps every other pose's bytes."""
    src = data_dir / "characters" / "P0.pos"
    pos = tmp_path / "P0.pos"
    pos.write_bytes(src.read_bytes())
    with pytest.raises(MeteorError, match="exists"):
        import_files(p0_bnc, p0_exports["bvh"], tmp_path / "x.amb", pos=pos)
    assert not (tmp_path / "x.amb").exists()
    res = import_files(p0_bnc, p0_exports["bvh"], tmp_path / "x.amb", pos=pos, name="刀輕右揮", force=True)
    old, new = formats.read(src), formats.read(pos)
    assert res["pose"] == max(p.id for p in old.poses) + 1
    assert len(new.poses) == len(old.poses) + 1 and new.get(res["pose"]).name == "刀輕右揮"
    assert new.get(res["pose"]).written_name() == "刀輕右揮".encode("cp950")     # the table's Big5
    text = pos.read_bytes()
    for p in old.poses[:50]:
        assert p._raw in text


# ---------------------------------------------------------------------------------------
# another rig
# ---------------------------------------------------------------------------------------
OTHER_RIG = """HIERARCHY
ROOT Hips
{
  OFFSET 0.0 0.0 0.0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0.0 0.3 0.0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Head
    {
      OFFSET 0.0 0.5 0.0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0.0 0.2 0.0
      }
    }
    JOINT L_Arm
    {
      OFFSET 0.2 0.45 0.0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT L_Elbow
      {
        OFFSET 0.3 0.0 0.0
        CHANNELS 3 Xrotation Yrotation Zrotation
        End Site
        {
          OFFSET 0.25 0.0 0.0
        }
      }
    }
  }
  JOINT L_Leg
  {
    OFFSET 0.1 -0.1 0.0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0.0 -0.8 0.0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0.0 0.9 0.0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
0.25 0.9 0.0 0 0 0 0 0 0 0 0 0 45 0 0 0 0 0 0 0 0
0.5 0.95 0.0 0 0 0 0 0 0 0 0 0 90 0 0 30 0 0 0 0 0
"""
BONE_MAP = {"Hips": "b", "Chest": "bau_Spine", "Head": "bau_Head", "L_Arm": "bau_L_UpperArm",
            "L_Elbow": "bau_L_Forearm", "L_Leg": None}


def _world(sk: Skeleton, amb) -> tuple:
    clip = build_clip(sk, _pose_for(amb), {1: amb})
    wr, wp = local_to_model(sk.parents, clip.rotations, clip.translations)[:2]
    return np.asarray(wr, float), np.asarray(wp, float), clip


def _pose_for(amb):
    from meteor_anim.formats.pos import Pose
    return Pose(0, source=1, start=amb.first_frame, end=amb.last_frame)


def test_other_rig_with_a_bone_map(p0_bnc, tmp_path) -> None:
    """A hand-written BVH of another rig (its zero pose a T-pose, Y up, its own unit) moves
    the mapped nodes as its joints turn from rest; the hips' travel goes to d_base."""
    anim = tmp_path / "other.bvh"
    anim.write_text(OTHER_RIG)
    bmap = tmp_path / "map.json"
    bmap.write_text(json.dumps(BONE_MAP))
    sk = Skeleton.from_bnc(formats.read(p0_bnc))
    imp = import_animation(sk, anim, bone_map=bmap)
    assert imp.mode == "rest" and imp.root_motion
    assert set(imp.mapped) == {"b", "bau_Spine", "bau_Head", "bau_L_UpperArm", "bau_L_Forearm"}
    assert "bau_R_UpperArm" in imp.unmapped and "d_base" in imp.unmapped and imp.unused == []
    # the unit: the BVH rig's height (zero pose, Y extent) against the skeleton's (Z extent)
    w0r, w0p = (np.asarray(a, float)[0] for a in local_to_model(sk.parents, sk.rest_rotations[None],
                                                                  sk.rest_translations[None])[:2])
    bvh_y = np.array([0.0, 0.3, 0.8, 1.0, 0.75, 0.75, -0.1, -0.9])   # joints and End Sites, zero pose
    unit = float(np.ptp(bvh_y)) / float(np.ptp(w0p[:, 2]))
    assert abs(imp.unit_scale - unit) < 1e-6 * unit
    amb = imp.frames
    wr, wp, clip = _world(sk, amb)
    # rotations: world delta of the source joint (converted to native) times the rest world
    def rz(deg):
        return np.array([np.cos(np.radians(deg) / 2), 0, 0, np.sin(np.radians(deg) / 2)])   # about BVH (glTF) Z
    def rx(deg):
        return np.array([np.cos(np.radians(deg) / 2), np.sin(np.radians(deg) / 2), 0, 0])
    ua, fa = sk.index("bau_L_UpperArm"), sk.index("bau_L_Forearm")
    for f, (arm, elbow) in enumerate([(0, 0), (45, 0), (90, 30)]):
        s_arm = convert_rotations(rz(arm), "gltf", "native")
        s_elb = convert_rotations(quat.mul(rz(arm), rx(elbow)), "gltf", "native")
        assert _same_rot(wr[f, ua], quat.mul(s_arm, w0r[ua])) < 1e-5
        assert _same_rot(wr[f, fa], quat.mul(s_elb, w0r[fa])) < 1e-5
    # unmapped nodes keep their rest local rotation
    ra = sk.index("bau_R_UpperArm")
    assert _same_rot(clip.rotations[:, ra], np.broadcast_to(sk.rest_rotations[ra], (3, 4))) < 1e-6
    # the hips: world displacement from standing (0.9 above the rig's lowest point), in game
    # units; d_base carries the part over the ground
    hips, db = sk.index("b"), sk.index("d_base")
    for f, (x, y) in enumerate([(0.0, 0.9), (0.25, 0.9), (0.5, 0.95)]):
        d = convert_positions(np.array([x, y - 0.9, 0.0]), "gltf", "native", unit)
        assert np.abs(wp[f, hips] - (w0p[hips] + d)).max() < 1e-4
        assert np.abs(wp[f, db] - (w0p[db] + [d[0], d[1], 0.0])).max() < 1e-4


def test_bone_map_errors(p0_bnc, tmp_path) -> None:
    anim = tmp_path / "other.bvh"
    anim.write_text(OTHER_RIG)
    bad = tmp_path / "bad.json"
    bad.write_text('{"Hips": "no_such_bone"}')
    with pytest.raises(FormatError, match="no node 'no_such_bone'"):
        import_animation(p0_bnc, anim, bone_map=bad)
    bad.write_text('{"Hips": "b",\n "Chest": }')
    with pytest.raises(FormatError) as e:
        import_animation(p0_bnc, anim, bone_map=bad)
    assert e.value.line == 2
    with pytest.raises(MeteorError, match="no joint matches"):
        import_animation(p0_bnc, anim)                   # no name in common without the map


# ---------------------------------------------------------------------------------------
# foreign glTF, made with pygltflib
# ---------------------------------------------------------------------------------------
def _foreign_gltf(path: Path, unit: float = 1.0, armature_scale: float = 1.0) -> None:
    """Y-up metres (times ``unit`` inside an armature scaled by ``armature_scale``): nodes
    named like the skeleton in other spellings, at the skeleton's rest (converted), and a
    1 s animation: the hips rise 0.1 m and travel 1 m along +X, the spine turns 90 deg."""
    from meteor_anim.formats.bnc import BncFile  # noqa: F401  (the skeleton comes from the real file)
    sk = _SK[0]
    names = {"b": "B", "bau_Spine": "Bau-Spine", "bad_Pelvis": "BAD PELVIS", "bau_Spine1": "bau.spine1"}
    keep = [sk.index(n) for n in names]
    r = convert_rotations(sk.rest_rotations.astype(float), "native", "gltf")
    t = convert_positions(sk.rest_translations.astype(float), "native", "gltf", DEFAULT_GLTF_SCALE)
    # world rest of the hips (its parent d_base is not in this file)
    w0r, w0p = (np.asarray(a, float)[0] for a in local_to_model(sk.parents, sk.rest_rotations[None],
                                                                  sk.rest_translations[None])[:2])
    hips = sk.index("b")
    hr = convert_rotations(w0r[hips], "native", "gltf")
    hp = convert_positions(w0p[hips], "native", "gltf", DEFAULT_GLTF_SCALE)
    nodes = [G.Node(name="Armature", children=[1], scale=[armature_scale] * 3)]
    local = {hips: (hr, hp)}
    for i in keep:
        local.setdefault(i, (r[i], t[i]))
    idx = {i: k + 1 for k, i in enumerate(keep)}
    for i in keep:
        q, p = local[i]
        kids = [idx[c] for c in keep if sk.parents[c] == i]
        nodes.append(G.Node(name=names[sk.names[i]], rotation=[q[1], q[2], q[3], q[0]],
                            translation=list(map(float, np.asarray(p) * unit)), children=kids))
    times = np.array([0.0, 0.5, 1.0], np.float32)
    hip_t = (np.array([hp, hp + [0.5, 0.05, 0], hp + [1.0, 0.1, 0]]) * unit).astype(np.float32)
    sp = sk.index("bau_Spine")
    turn = np.array([[0, 0, 0, 1], [0, np.sin(np.pi / 8), 0, np.cos(np.pi / 8)], [0, np.sin(np.pi / 4), 0, np.cos(np.pi / 4)]])
    rest_sp = np.array([r[sp][1], r[sp][2], r[sp][3], r[sp][0]])
    sp_r = np.array([_xyzw_mul(rest_sp, q) for q in turn], np.float32)
    blob = times.tobytes() + hip_t.tobytes() + sp_r.tobytes()
    views = [G.BufferView(buffer=0, byteOffset=0, byteLength=12), G.BufferView(buffer=0, byteOffset=12, byteLength=36),
             G.BufferView(buffer=0, byteOffset=48, byteLength=48)]
    accs = [G.Accessor(bufferView=0, componentType=G.FLOAT, count=3, type=G.SCALAR, min=[0.0], max=[1.0]),
            G.Accessor(bufferView=1, componentType=G.FLOAT, count=3, type=G.VEC3),
            G.Accessor(bufferView=2, componentType=G.FLOAT, count=3, type=G.VEC4)]
    anim = G.Animation(name="walk", samplers=[G.AnimationSampler(input=0, output=1), G.AnimationSampler(input=0, output=2)],
                       channels=[G.AnimationChannel(sampler=0, target=G.AnimationChannelTarget(node=idx[hips], path="translation")),
                                 G.AnimationChannel(sampler=1, target=G.AnimationChannelTarget(node=idx[sp], path="rotation"))])
    gltf = G.GLTF2(asset=G.Asset(version="2.0"), nodes=nodes, scenes=[G.Scene(nodes=[0])], scene=0,
                   buffers=[G.Buffer(byteLength=len(blob))], bufferViews=views, accessors=accs, animations=[anim])
    gltf.set_binary_blob(blob)
    gltf.save_binary(str(path))


def _xyzw_mul(a, b):
    qa = np.array([a[3], a[0], a[1], a[2]])
    qb = np.array([b[3], b[0], b[1], b[2]])
    q = quat.mul(qa, qb)
    return [q[1], q[2], q[3], q[0]]


_SK: list = []


@pytest.mark.parametrize("unit, armature", [(1.0, 1.0), (100.0, 0.01)])
def test_foreign_gltf_in_metres(unit, armature, p0_bnc, tmp_path) -> None:
    """A pygltflib-made Y-up glTF in metres (or centimetres under a 0.01 armature) imports at
    glTF's scale: 1 m of travel is 1 / DEFAULT_GLTF_SCALE game units, carried by d_base."""
    sk = Skeleton.from_bnc(formats.read(p0_bnc))
    _SK[:] = [sk]
    path = tmp_path / "walk.glb"
    _foreign_gltf(path, unit, armature)
    imp = import_animation(sk, path, fps=30)
    assert imp.frames.num_frames == 31 and imp.animation == "walk" and imp.mode == "rest"
    assert set(imp.mapped) == {"b", "bau_Spine", "bad_Pelvis", "bau_Spine1"} and imp.root_motion
    assert abs(imp.unit_scale - DEFAULT_GLTF_SCALE) < 1e-12
    wr, wp, clip = _world(sk, imp.frames)
    w0r, w0p = (np.asarray(a, float)[0] for a in local_to_model(sk.parents, sk.rest_rotations[None],
                                                                  sk.rest_translations[None])[:2])
    hips, db, spine = sk.index("b"), sk.index("d_base"), sk.index("bau_Spine")
    per_m = 1.0 / DEFAULT_GLTF_SCALE
    for f in (0, 15, 30):
        s = f / 30
        want = w0p[hips] + convert_positions(np.array([s, 0.1 * s, 0.0]), "gltf", "native", DEFAULT_GLTF_SCALE)
        assert np.abs(wp[f, hips] - want).max() < 1e-3
        assert np.abs(wp[f, db] - (w0p[db] + [s * per_m, 0, 0])).max() < 1e-3   # native +X, 20 units per metre
    # the spine turned 90 degrees about its own (rest) Y axis by the end
    assert abs(float(quat.angle_between(clip.rotations[30, spine], sk.rest_rotations[spine])) - np.pi / 2) < 1e-3


# ---------------------------------------------------------------------------------------
# errors: one clear message, nothing written
# ---------------------------------------------------------------------------------------
def _no_outputs(tmp_path: Path) -> bool:
    return not any(p.suffix in (".amb", ".pos") for p in tmp_path.iterdir())


@pytest.mark.parametrize("case", ["no-common", "too-long", "nan", "missing-name", "bad-fps"])
def test_errors_write_nothing(case, p0_exports, p0_bnc, tmp_path) -> None:
    anim = tmp_path / "a.bvh"
    kw: dict = {}
    if case == "no-common":
        anim.write_text(OTHER_RIG)
        match = "no joint matches"
    elif case == "too-long":
        anim.write_text(OTHER_RIG.replace("Frame Time: 0.0333333", "Frame Time: 1.0").replace(
            "Frames: 3", "Frames: 700") + "\n".join(["0 0.9 0" + " 0" * 18] * 697) + "\n")
        kw["bone_map"] = BONE_MAP
        match = "at most 600 s"
    elif case == "nan":
        anim.write_text(OTHER_RIG.replace("0.5 0.95 0.0 0 0 0", "0.5 nan 0.0 0 0 0"))
        kw["bone_map"] = BONE_MAP
        match = r"a.bvh:49: motion data: unexpected character .n."
    elif case == "missing-name":
        anim = p0_exports["glb"]
        kw["animation"] = "no such move"
        match = "no animation named 'no such move'"
    else:
        anim.write_text(OTHER_RIG)
        kw.update(bone_map=BONE_MAP, fps=0)
        match = "fps"
    with pytest.raises(MeteorError, match=match):
        import_files(p0_bnc, anim, tmp_path / "out.amb", pos=tmp_path / "out.pos", **kw)
    assert _no_outputs(tmp_path)


def test_gltf_nan_key_is_an_error(p0_bnc, tmp_path) -> None:
    sk = Skeleton.from_bnc(formats.read(p0_bnc))
    _SK[:] = [sk]
    path = tmp_path / "walk.glb"
    _foreign_gltf(path)
    data = bytearray(path.read_bytes())
    g = G.GLTF2.load_from_bytes(bytes(data))
    blob_at = len(data) - len(g.binary_blob())
    struct.pack_into("<f", data, blob_at + 12 + 4, float("nan"))     # a hip translation key
    path.write_bytes(bytes(data))
    with pytest.raises(FormatError, match="accessor 1 .*not a finite number"):
        import_animation(sk, path)


def test_name_in_the_tables_codec(p0_exports, p0_bnc, tmp_path) -> None:
    """A table whose names are GBK gets the new name in GBK; a new table gets Big5."""
    from meteor_anim.formats.pos import Pose, PosFile
    table = tmp_path / "gbk.pos"
    formats.write(PosFile(poses=[Pose(i, name=n, name_codec="gbk", source=1, start=1, end=2)
                                 for i, n in enumerate(["轻击", "刀轻右挥", "轻功"])]), table)
    assert all(p.name_codec == "gbk" for p in formats.read(table).poses)
    import_files(p0_bnc, p0_exports["bvh"], tmp_path / "a.amb", pos=table, name="新招", force=True)
    assert formats.read(table).get(3).written_name() == "新招".encode("gbk")
    import_files(p0_bnc, p0_exports["bvh"], tmp_path / "b.amb", pos=tmp_path / "new.pos", name="新招")
    assert formats.read(tmp_path / "new.pos").get(0).written_name() == "新招".encode("cp950")


def test_append_in_place_needs_force(p0_exports, p0_bnc, p0_amb, tmp_path) -> None:
    amb = tmp_path / "p0.amb"
    amb.write_bytes(p0_amb.read_bytes())
    with pytest.raises(MeteorError, match="exists"):
        import_files(p0_bnc, p0_exports["bvh"], amb, append_to=amb)
    assert amb.read_bytes() == p0_amb.read_bytes()
    import_files(p0_bnc, p0_exports["bvh"], amb, append_to=amb, force=True)
    assert amb.read_bytes()[17:len(p0_amb.read_bytes())] == p0_amb.read_bytes()[17:]
    assert formats.read(amb).num_frames == 650 + 65


@pytest.mark.parametrize("carry", [True, False])
@pytest.mark.parametrize("mode", ["keep", "bake"])
def test_root_motion_ends_on_d_base(mode, carry, synth_folder, tmp_path) -> None:
    """A pose whose d_base walks (synthetic character.amb): exported with its root motion
    kept, or baked onto the hips with d_base held still, it comes back with d_base carrying
    the walk over the ground and the hips where they were."""
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_character
    from meteor_anim.model.character import load_character
    ch = load_character(synth_folder, 0, with_mesh=False)
    pid = 295
    path = export_character(synth_folder, 0, tmp_path, ExportOptions(poses=[pid], root_motion=mode)).paths[0]
    imp = import_animation(ch.skeleton, path, animation=str(pid), carry=carry)
    assert imp.root_motion
    sk = ch.skeleton
    db, hips = sk.index("d_base"), sk.index("b")
    wr, wp, clip = _world(sk, imp.frames)
    ref = ch.clip(pid)
    n = len(wp)
    # carried: the import is the game's keys again (the pose's table came along); without
    # the table, every 1/30 s of the pose
    assert (n == ref.num_keys) == carry
    times = ref.timing.key_times if carry else np.arange(n) / 30.0
    rp = np.asarray(_clip_samples(sk, ref, times)[1], float)
    walk = rp[:n, db] - rp[:1, db]
    got = wp[:n, db] - wp[:1, db]
    assert np.abs(got[:, :2] - walk[:, :2]).max() < 1e-3 and np.abs(got[:, 2]).max() < 1e-6
    # the hips move through the world as in the game (bake starts them from the rest stand)
    shift = rp[0, db] - wp[0, db]
    assert np.abs(wp[:n, hips] + shift - rp[:n, hips]).max() < 1e-3


def test_scene_table_only_for_the_animation_it_names(p0_all_exports, p0_bnc, tmp_path) -> None:
    """Without animation extras (as after a Blender re-export), the scene's pose table gives
    the entry only to the animation it names: a renamed animation is read without markers."""
    g = G.GLTF2.load_from_bytes(p0_all_exports["glb"].read_bytes())
    for a in g.animations:
        a.extras = {}
    g.animations[1].name = "20 異常狀態_p0"                # Blender's action name
    path = tmp_path / "reexport.glb"
    g.save_binary(str(path))
    named = import_animation(p0_bnc, path, animation="0")
    assert named.frames.num_frames == 65 and named.pose.loop_start == 1     # the marker's duration and loop
    renamed = import_animation(p0_bnc, path, animation="20 異常狀態_p0")
    assert renamed.frames.num_frames == 61 and renamed.pose.loop_start is None   # no loop without the marker
    assert renamed.pose.name == "20 異常狀態_p0"
