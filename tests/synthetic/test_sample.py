"""The generated sample character: files, determinism, loading, playing, root motion, skinning."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.formats import amb as amb_fmt, bnc as bnc_fmt, pos as pos_fmt, skc as skc_fmt
from meteor_anim.errors import OutputError
from meteor_anim.model.clip import SOURCE_OWN, SOURCE_SHARED
from meteor_anim.runtime import quat
from meteor_anim.play.character import skin_pose
from meteor_anim.synthetic import (FORWARD, POSES, RUN_SPEED, WALK_SPEED, build_sample,
                                   make_sample_folder)
from meteor_anim.synthetic.skeleton import BONE_NAMES, DUMMY_NAMES

from ..conftest import real_file

from meteor_anim.formats import des as des_fmt, gmb as gmb_fmt, gmc as gmc_fmt  # noqa: E402

MODULES = {".bnc": bnc_fmt, ".skc": skc_fmt, ".amb": amb_fmt, ".pos": pos_fmt, ".gmb": gmb_fmt, ".gmc": gmc_fmt,
           ".des": des_fmt}
TABLE = {p.id: p for p in POSES}


@pytest.fixture(scope="module")
def sample_dir(sample_folder: Path) -> Path:
    return sample_folder


@pytest.fixture(scope="module")
def ch(sample_character):
    return sample_character


def test_folder_holds_the_four_formats_and_a_texture(sample_dir: Path):
    names = sorted(str(p.relative_to(sample_dir)) for p in sample_dir.rglob("*") if p.is_file())
    assert names == ["P0.bnc", "P0.pos", "character.amb", "characteract", "p0.amb", "p0.skc", "textures/sample01.tga",
                     "textures/w0_90.tga", "weapons/w0_90.des", "weapons/w0_90.gmb", "weapons/w0_90.gmc"]


def test_the_combo_table_is_j_j_j(sample_dir: Path) -> None:
    """characteract: one row (row 1, which the key map gives J on the ground) 295-297, links
    295 -> 296 -> 297: J from idle, then J, J (checked against the key map's facts)."""
    from meteor_anim.formats import characteract as ca
    from meteor_anim.model.combos import load_combos, select
    from meteor_anim.model.controls import KEY_SEQUENCES
    t = formats.read(sample_dir / "characteract")
    assert isinstance(t, ca.CharacterAct) and ca.serialize(t) == (sample_dir / "characteract").read_bytes()
    assert [(g.row, g.first, g.last) for g in t.groups] == [(1, 295, 297)]
    assert [(k.source, k.targets) for k in t.links] == [(295, [296]), (296, [297])]
    assert 1 in KEY_SEQUENCES[0].ground and KEY_SEQUENCES[0].keys == "J"
    g = load_combos(sample_dir / "characteract")
    assert [select(g, p, "J").pose for p in (0, 140, 295, 296, 297)] == [295, 295, 296, 297, -1]


@pytest.mark.parametrize("name", ["P0.bnc", "p0.skc", "p0.amb", "character.amb", "P0.pos",
                                  "weapons/w0_90.gmb", "weapons/w0_90.gmc", "weapons/w0_90.des"])
def test_every_file_reads_back_and_round_trips_byte_identical(sample_dir: Path, name: str, tmp_path: Path):
    path = sample_dir / name
    obj = formats.read(path)
    mod = MODULES[path.suffix]
    assert isinstance(obj, mod.FILE_TYPE)
    assert mod.serialize(obj) == path.read_bytes()
    out = formats.write(obj, tmp_path / Path(name).name)
    assert out.read_bytes() == path.read_bytes()
    assert formats.read(out) == obj


def test_texture_is_a_readable_tga(sample_dir: Path):
    from PIL import Image
    with Image.open(sample_dir / "textures" / "sample01.tga") as im:
        assert im.format == "TGA" and im.size == (64, 64)
        assert len(np.unique(np.asarray(im).reshape(-1, 3), axis=0)) > 4          # bands and checker, not a flat colour


def test_same_seed_same_bytes_other_seed_other_body():
    a, b, c = build_sample(0).files(), build_sample(0).files(), build_sample(7).files()
    assert a == b
    assert a["P0.pos"] == c["P0.pos"]               # the pose table never depends on the seed
    assert a["P0.bnc"] != c["P0.bnc"] and a["textures/sample01.tga"] != c["textures/sample01.tga"]


def test_rewriting_is_a_no_op_and_never_clobbers(tmp_path: Path):
    d = make_sample_folder(tmp_path / "s")
    before = {p: p.stat().st_mtime_ns for p in d.rglob("*") if p.is_file()}
    make_sample_folder(d)                           # same bytes: left alone
    assert {p: p.stat().st_mtime_ns for p in d.rglob("*") if p.is_file()} == before
    (d / "P0.pos").write_bytes(b"Pose 0\n{}\n")
    with pytest.raises(OutputError, match="P0.pos"):
        make_sample_folder(d)
    assert (d / "P0.pos").read_bytes() == b"Pose 0\n{}\n"
    make_sample_folder(d, overwrite=True)
    assert (d / "P0.pos").read_bytes() == build_sample(0).files()["P0.pos"]
    with pytest.raises(ValueError, match="seed"):
        build_sample(-1)


def test_skeleton_has_the_games_names_with_d_base_first():
    bnc = build_sample(0).bnc
    assert bnc.bone_names == list(BONE_NAMES) and len(BONE_NAMES) == 30
    assert bnc.dummy_names == list(DUMMY_NAMES) and len(DUMMY_NAMES) == 6
    assert bnc.dummy_names[0] == "d_base" and bnc.parent_refs[30] == "NULL"


def test_skeleton_names_and_hierarchy_match_the_game_not_its_numbers():
    real = formats.read(real_file("P0.bnc"))
    mine = build_sample(0).bnc
    assert mine.names == real.names
    assert mine.parents.tolist() == real.parents.tolist()
    assert mine.parent_refs == real.parent_refs
    # our own proportions: no pivot equals the game's (besides zeros)
    same = np.all(np.isclose(mine.translations, real.translations, atol=1e-3), axis=1)
    assert not same[np.abs(real.translations).sum(1) > 0.5].any()


def test_own_amb_starts_with_the_t_pose_and_shared_amb_numbers_from_one():
    s = build_sample(0)
    assert s.amb.frame_numbers[0] == 0 and s.shared_amb.frame_numbers[0] == 1
    assert np.array_equal(s.amb.rotations[0], s.bnc.rotations[:30].astype(np.float32))
    assert np.array_equal(s.amb.root_positions[0], s.bnc.translations[0].astype(np.float32))
    for a in (s.amb, s.shared_amb):
        assert np.all(np.diff(a.frame_numbers) == 1) and a.fps == 30
        assert np.allclose(np.linalg.norm(a.rotations[1:] if a is s.amb else a.rotations, axis=-1), 1, atol=1e-6)
        assert [t.rstrip(b"\0") for t in a.records["dummies"]["parent"][0].tolist()] == \
            [r.encode() for r in s.bnc.parent_refs[30:]]


def test_loads_and_every_pose_plays_from_both_sources(ch):
    assert ch.notes == []
    assert ch.sources[SOURCE_OWN] is not None and ch.sources[SOURCE_SHARED] is not None
    assert sorted(p.id for p in ch.playable_poses()) == sorted(TABLE)
    assert {p.source for p in ch.poses} == {0, 1}
    for p in POSES:
        clip = ch.clip(p.id)
        assert clip.source == p.source
        assert clip.frame_numbers.tolist() == list(p.frames)
        assert np.isfinite(clip.rotations).all() and np.isfinite(clip.translations).all()


def test_pos_holds_the_documented_table(ch):
    for p in POSES:
        e = ch.pose(p.id)
        assert (e.source, e.start, e.end, e.link) == (p.source, p.start, p.end, p.link)
        assert (e.loop_start, e.loop_end) == (p.loop or (None, None))
        assert [(s.kind, s.start, s.end, s.speed) for s in e.segments] == list(p.segments)
        assert [(n.start, n.end, n.time) for n in e.next_poses] == ([p.next_pose] if p.next_pose else [])
        if p.attack:
            (a,) = e.attacks
            assert (a.start, a.end, a.written_bones()) == (p.attack.start, p.attack.end, list(p.attack.bones))
            assert all(ch.skeleton.index(b) >= 0 for b in a.bones)
        else:
            assert e.attacks == []
        # names are Big5 bytes, as most of the game's are
        assert e.name == p.name and e.name_codec == "big5"
        assert e.written_name() == p.name.encode("cp950")
    kinds = {seg[0] for p in POSES for seg in p.segments}
    assert kinds == {"blend", "action"}
    assert any(seg[3] != 1.0 for p in POSES for seg in p.segments if seg[0] == "action")
    assert {161, 162, 163, 151, 152, 0, 140, 144} <= set(TABLE)


@pytest.mark.parametrize("pose_id,speed", [(140, WALK_SPEED), (144, RUN_SPEED)])
def test_root_motion_is_the_stated_speed(ch, pose_id: int, speed: float):
    clip = ch.clip(pose_id)
    node = ch.skeleton.root_motion_node
    pos = clip.translations[:, node].astype(np.float64)
    step = np.diff(pos, axis=0)
    dt = np.full(len(step), 1 / 30)            # every frame of these poses plays at speed 1
    vel = step / dt[:, None]
    assert np.allclose(vel, np.array(FORWARD) * speed, atol=1e-3)
    assert TABLE[pose_id].root_velocity == tuple(np.array(FORWARD) * speed + 0.0)


def test_lunge_and_still_poses(ch):
    node = ch.skeleton.root_motion_node
    for p in POSES:
        pos = ch.clip(p.id).translations[:, node].astype(np.float64)
        total = pos[-1] - pos[0]
        if p.lunge is not None:
            assert np.allclose(total, p.lunge[2], atol=1e-4)
            a, b, _ = p.lunge
            inside = (np.arange(p.start, p.end + 1) > a) & (np.arange(p.start, p.end + 1) <= b)
            moving = np.linalg.norm(np.diff(pos, axis=0), axis=1) > 1e-6
            assert np.array_equal(moving, inside[1:])
        elif p.root_velocity is None:
            assert np.allclose(pos, pos[0]), p.id


def test_loops_close(ch):
    for p in POSES:
        if p.loop and p.period:
            clip = ch.clip(p.id)
            a, b = p.loop[0] - p.start, p.loop[1] - p.start
            assert (b - a) % p.period == 0
            d = quat.angle_between(clip.rotations[a], clip.rotations[b])
            assert float(np.max(d)) < 1e-5, p.id


def test_motion_is_visible(ch):
    """Every pose moves some bone by a clearly visible angle (none is a still frame)."""
    for p in POSES:
        clip = ch.clip(p.id)
        bones = ch.skeleton.bone_nodes
        spread = quat.angle_between(clip.rotations[:, bones], clip.rotations[:1, bones])
        assert float(spread.max()) > 0.1, p.id


def test_skinning_at_rest_reproduces_the_mesh(ch):
    sk, m = ch.skeleton, ch.mesh
    pos, _ = skin_pose(ch, sk.rest_rotations[None], sk.rest_translations[None])
    assert np.allclose(pos[0], m.positions, atol=1e-4)
    # and frame 0 of the own .amb (the T-pose) gives the same
    from meteor_anim.play.character import local_pose
    r, t = local_pose(ch, frame=0, source=1)
    pos0, _ = skin_pose(ch, r[None], t[None])
    assert np.allclose(pos0[0], m.positions, atol=1e-3)


def test_mesh_is_small_skinned_and_closed_outward(ch):
    m = ch.mesh
    assert 200 <= len(m.triangles) <= 1000
    assert np.allclose(m.weights.sum(axis=1), 1, atol=1e-6)
    assert (np.count_nonzero(m.weights, axis=1) == 2).any()
    assert m.materials[0].texture_path is not None and m.materials[0].texture_path.name == "sample01.tga"
    # normals point away from the centre of their prism (CCW outward, like the game's meshes)
    skc = build_sample(0).skc.skins[0]
    v = skc.vertices
    out = 0
    for start in range(0, len(v), 14):
        part = slice(start, start + 14)
        c = v[part].mean(axis=0)
        out += int(np.sum(np.einsum("ij,ij->i", m.normals[part], v[part] - c) > 0))
    assert out == len(v)
    # a standing figure about 37 units tall, facing -Y, feet at the ground
    assert 34 < float(v[:, 2].max() - v[:, 2].min()) < 41 and abs(float(v[:, 2].min())) < 1.5


# --------------------------------------------------------------------------- any seed
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(min_value=0, max_value=2**32 - 1))
def test_any_seed_round_trips_and_skins_to_its_mesh(seed: int):
    s = build_sample(seed)
    files = s.files()
    assert build_sample(seed).files() == files
    for name, data in files.items():
        suffix = Path(name).suffix
        if suffix in MODULES:
            mod = MODULES[suffix]
            assert mod.serialize(mod.parse(data)) == data, name
    from meteor_anim.model import Skeleton
    from meteor_anim.model.mesh import build_mesh
    from meteor_anim.runtime import jobs
    sk = Skeleton.from_bnc(s.bnc)
    mesh = build_mesh(s.skc, sk, lambda name: None)
    world = jobs.local_to_model(sk.parents, sk.rest_rotations[None], sk.rest_translations[None],
                                want_matrices=True)
    mats = jobs.skinning_matrices(world.mat, sk.inverse_bind_matrices())
    pos, _ = jobs.skin(mesh.positions, None, mesh.joints, mesh.weights, mats)
    assert np.allclose(pos[0], mesh.positions, atol=1e-4)
    # the body stays a standing figure about 37 units tall (scale 0.95..1.05)
    v = s.skc.skins[0].vertices
    assert 33 < float(np.ptp(v[:, 2])) < 42


def test_durations_in_the_table_are_the_games_clock(ch):
    from meteor_anim.model.timing import PoseTiming
    for p in POSES:
        t = PoseTiming.from_pose(ch.pose(p.id), 30)
        assert t.duration == pytest.approx(p.duration, abs=1e-9), p.id
        if p.loop:
            a, b = t.loop_seconds
            assert b - a == pytest.approx(p.cycle, abs=1e-9), p.id
        else:
            assert p.cycle is None


def test_sample_weapon_three_formats_agree_and_have_trail_dummies(sample_dir: Path):
    """The generated sword: .gmb and .gmc hold the same mesh, the .des its helper and trail."""
    from meteor_anim.model.weapon import load_weapon
    g = formats.read(sample_dir / "weapons" / "w0_90.gmb")
    c = formats.read(sample_dir / "weapons" / "w0_90.gmc")
    for a, b in zip(g.objects, c.objects):
        assert np.allclose(a.positions, b.positions, atol=1e-6) and np.array_equal(a.faces, b.faces)
    w = load_weapon(sample_dir, "w0_90")
    assert w.right.mesh_path.suffix == ".gmc"                       # the text copy first, as the game
    start, end = w.right.trail("R")
    assert np.linalg.norm(end.position - start.position) == pytest.approx(22.0)
    assert [p.visible for p in w.right.parts] == [True, False]
    drag = TABLE[295].drag
    assert drag is not None and drag[0] < drag[1]                    # the attack opens a trail window
