"""The pose table carried through an export and back (meteor_anim.inputs.table): the new
pose's table entry is the original's moved by the frame offset, field by field, through
GLB and BVH, on the generated sample (no game data) and on real P0 attack poses; pose
tables of version 1 and 2; bad or contradictory extras are one-line errors."""
from __future__ import annotations

import json
import math
import shutil
import struct
from pathlib import Path
from typing import Any, Dict, List

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.errors import FormatError, MeteorError
from meteor_anim.formats.pos import Attack, Drag, NextPose, Pose, Segment
from meteor_anim.inputs import import_animation, import_files
from meteor_anim.inputs.table import MAX_FRAME, carry, clock, read_entry, shift_frame
from meteor_anim.model.clip import build_clip
from meteor_anim.model.timing import PoseTiming

from .v1_tables import bvh_sidecar_to_v1, glb_to_v1, pack_glb

ATTACK_KEYS = ("attack_type", "check_friend", "defense_value", "defense_move", "target_value", "target_move",
               "target_pose", "target_pose_front", "target_pose_back", "target_pose_left", "target_pose_right")
SAMPLE_POSES = [0, 140, 180, 295, 296, 297]
#: real P0 attack poses: windows with bones, NextPose, Drag, links, speeds 0.5/0.6/2, an
#: overlapping duplicate segment (235), blocks that begin before the pose (375)
REAL_POSES = [226, 235, 237, 375]


def fields(p: Pose) -> Dict[str, Any]:
    """Every field of a pose's table entry the game reads, as plain values."""
    return {
        "start": p.start, "end": p.end, "loop": (p.loop_start, p.loop_end), "link": p.link,
        "effect": (p.effect_type, p.effect_id), "extra": dict(p.extra),
        "segments": [(s.kind, s.start, s.end, s.speed) for s in p.segments],
        "attacks": [(list(a.bones), a.written_bones(), a.start, a.end) + tuple(getattr(a, k) for k in ATTACK_KEYS)
                    for a in p.attacks],
        "next_poses": [(n.start, n.end, n.time) for n in p.next_poses],
        "drags": [(d.start, d.end, d.time, None if d.color is None else tuple(d.color)) for d in p.drags],
    }


def moved(p: Pose, off: int) -> Dict[str, Any]:
    """:func:`fields` of ``p`` with every frame number plus ``off`` (the test's statement)."""
    f = fields(p)

    def m(v):
        return None if v is None else v + off
    f["start"], f["end"] = m(p.start), m(p.end)
    f["loop"] = (m(p.loop_start), m(p.loop_end))
    f["segments"] = [(k, m(a), m(b), s) for k, a, b, s in f["segments"]]
    f["attacks"] = [(x[0], x[1], m(x[2]), m(x[3])) + tuple(x[4:]) for x in f["attacks"]]
    f["next_poses"] = [(m(a), m(b), t) for a, b, t in f["next_poses"]]
    f["drags"] = [(m(a), m(b), t, c) for a, b, t, c in f["drags"]]
    return f


def same_clock(new: Pose, old: Pose, off: int) -> None:
    """The game plays the new pose as the old one: same key times, loop, windows in seconds,
    entry frames moved by the offset."""
    a, b = PoseTiming.from_pose(new), PoseTiming.from_pose(old)
    assert np.array_equal(a.key_times, b.key_times)
    assert a.loop_seconds == b.loop_seconds and a.windows() == b.windows()
    assert (a.entry_frame - off, a.entry_frame_after_attack - off) == (b.entry_frame, b.entry_frame_after_attack)
    assert a.is_attack == b.is_attack


def _same_rot(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)).max())


def _export(folder: Path, out: Path, fmt: str, poses: List[int]) -> Path:
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_character
    return Path(export_character(folder, 0, out, ExportOptions(format=fmt, poses=poses)).paths[0])


@pytest.fixture(scope="module")
def sample_exports(sample_folder: Path, tmp_path_factory) -> Dict[str, Path]:
    out = tmp_path_factory.mktemp("table_sample")
    return {fmt: _export(sample_folder, out, fmt, SAMPLE_POSES) for fmt in ("glb", "bvh")}


def _round_trip(folder: Path, export: Path, pid: int, tmp: Path, fmt: str):
    """Import pose ``pid`` of ``export`` appended to the character's own .amb and added to
    (a copy of) its .pos; (summary, new pose, original pose, written .amb)."""
    from meteor_anim.model.folder import GameFolder
    files = GameFolder(folder).character(0)
    pos = tmp / "P0.pos"
    shutil.copyfile(files.pos, pos)
    r = import_files(files.bnc, export, tmp / "p0.amb", pos=pos, append_to=files.amb, animation=str(pid), force=True)
    return r, formats.read(pos).get(r["pose"]), formats.read(files.pos).get(pid), formats.read(tmp / "p0.amb")


@pytest.mark.parametrize("fmt", ["glb", "bvh"])
@pytest.mark.parametrize("pid", [140, 180, 295, 296])
def test_sample_pose_table_carried(fmt, pid, sample_folder, sample_exports, sample_character, tmp_path) -> None:
    """The sample's loop (140), hold loop (180) and attacks (295/296: speeds 2, 0.5, 1.5;
    Attack with bones, NextPose, Drag, link) come back as the original's entry plus the offset."""
    r, new, old, amb = _round_trip(sample_folder, sample_exports[fmt], pid, tmp_path, fmt)
    off = r["frame_offset"]
    assert off == new.start - old.start and r["table_version"] == 2
    assert fields(new) == moved(old, off)
    assert new.name == old.name and new.source == 1 and new.id == r["pose"] != pid
    same_clock(new, old, off)
    want = ["name"] + [k for k in ("loop", "segments", "attacks", "next_poses", "drags", "link")
                       if fields(old)[k] not in ((None, None), [], None)]
    assert r["carried"] == want
    # the frames are the original's, one per key (BVH: exact where no segment runs faster
    # than 1, since its 30 fps frames then hold every key)
    mine = build_clip(sample_character.skeleton, new, {1: amb})
    ref = sample_character.clip(pid)
    assert mine.num_keys == ref.num_keys
    tol = 1e-4 if fmt == "glb" or all(s.effective_speed <= 1 for s in old.segments) else 0.1
    assert _same_rot(mine.rotations, ref.rotations) < tol


@pytest.mark.parametrize("fmt", ["glb", "bvh"])
def test_real_attack_poses_carried(fmt, synth_folder, data_dir, tmp_path) -> None:
    """Real P0 attack poses (the real P0.pos; frames from the synthetic character.amb)
    exported and imported after the real p0.amb: each new entry is the original's moved by
    the offset, field by field, and the game's clock plays it the same."""
    export = _export(synth_folder, tmp_path, fmt, REAL_POSES)
    real = formats.read(data_dir / "characters" / "P0.pos")
    for pid in REAL_POSES:
        work = tmp_path / str(pid)
        work.mkdir()
        r, new, _, _ = _round_trip(synth_folder, export, pid, work, fmt)
        old = real.get(pid)
        off = r["frame_offset"]
        assert new.start == 650 and off == 650 - old.start, pid
        assert fields(new) == moved(old, off), pid
        same_clock(new, old, off)
        assert {"attacks", "next_poses", "drags"} <= set(r["carried"]), pid
        assert r["warnings"] == [] or all("links to pose" in w for w in r["warnings"])


def test_block_before_frame_zero_is_clamped(synth_folder, data_dir, tmp_path) -> None:
    """Real P0 pose 446 has a segment 684 frames before its Start: moved to frame 650 it
    would start at -34; it is written at 0, with a warning, and plays the same."""
    export = _export(synth_folder, tmp_path, "glb", [446])
    r, new, _, _ = _round_trip(synth_folder, export, 446, tmp_path, "glb")
    old = formats.read(data_dir / "characters" / "P0.pos").get(446)
    off = r["frame_offset"]
    clamped = [s for s in old.segments if s.start + off < 0]
    assert clamped and any("below frame 0" in w for w in r["warnings"])
    f, want = fields(new), moved(old, off)
    want["segments"] = [(k, max(a, 0), max(b, 0), s) for k, a, b, s in want["segments"]]
    assert f == want
    same_clock(new, old, off)


# ---------------------------------------------------------------------------------------
# versions
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("pid", [0, 140, 180, 295, 296])
def test_version_1_glb(pid, sample_exports, sample_folder, tmp_path) -> None:
    """A GLB with a version-1 table (End held a frame, a closing key; speeds from the frame
    a step leaves) imports as its version-2 export does: the same frames, the same pose."""
    v1 = glb_to_v1(sample_exports["glb"], tmp_path / "v1.glb")
    bnc = sample_folder / "P0.bnc"
    a = import_animation(bnc, v1, animation=str(pid))
    b = import_animation(bnc, sample_exports["glb"], animation=str(pid))
    assert (a.table_version, b.table_version) == (1, 2)
    assert fields(a.pose) == fields(b.pose) and a.carried == b.carried
    assert _same_rot(a.frames.rotations, b.frames.rotations) < 1e-5
    assert np.abs(a.frames.dummy_positions - b.frames.dummy_positions).max() < 1e-4
    # without the table the frames are sampled every 1/30 s of the file's own duration
    # (the old clock's: End held one frame) and the loop ends at LoopEnd, not a frame later
    u1 = import_animation(bnc, v1, animation=str(pid), carry=False)
    u2 = import_animation(bnc, sample_exports["glb"], animation=str(pid), carry=False)
    old = formats.read(sample_folder / "P0.pos").get(pid)
    k, d, total = clock(1, old.start, old.end, 30, old.segments)
    assert u1.num_frames == math.ceil(total * 30 - 1e-6)
    assert (u1.pose.loop_start, u1.pose.loop_end) == (u2.pose.loop_start, u2.pose.loop_end)
    if all(s.effective_speed == 1 for s in old.segments):
        assert u1.num_frames == u2.num_frames == old.end - old.start + 1


@pytest.mark.parametrize("carried", [True, False])
def test_version_1_bvh(carried, sample_folder, tmp_path) -> None:
    """A BVH whose sidecar is version 1: the loop's end_time is the end of frame LoopEnd
    there; the import's loop is LoopEnd all the same (before: one frame past it)."""
    bvh = _export(sample_folder, tmp_path, "bvh", [0, 1])
    bvh_sidecar_to_v1(bvh)
    for pid in (0, 1):
        imp = import_animation(sample_folder / "P0.bnc", bvh, animation=str(pid), carry=carried)
        old = formats.read(sample_folder / "P0.pos").get(pid)
        assert imp.table_version == 1 and imp.num_frames == old.end - old.start + 1
        assert (imp.pose.loop_start, imp.pose.loop_end) == (1, imp.num_frames)
        assert (imp.frame_offset is not None) == carried


def test_unknown_version_is_an_error(sample_exports, sample_folder, tmp_path) -> None:
    doc, blob = _glb_json(sample_exports["glb"])
    doc["extras"]["meteor_anim"]["version"] = 3
    bad = tmp_path / "v3.glb"
    bad.write_bytes(pack_glb(doc, blob))
    with pytest.raises(FormatError, match=r"v3\.glb: extras\.meteor_anim\.version: 3 is not a pose-table version"):
        import_animation(sample_folder / "P0.bnc", bad, animation="295")


# ---------------------------------------------------------------------------------------
# bad extras
# ---------------------------------------------------------------------------------------
def _glb_json(path: Path):
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + n])
    off = 20 + n
    m = struct.unpack_from("<I", data, off)[0]
    return doc, data[off + 8:off + 8 + m]


def _anim(doc, pid: int) -> Dict[str, Any]:
    return next(a for a in doc["animations"] if a["name"].split(" ")[0] == str(pid))["extras"]["meteor_anim"]


BAD = [
    ("window after the clip", 295, lambda e: e["attacks"][0].update(start_time=9.0), r"attacks\[0\]\.start_time"),
    ("window outside the clip", 295, lambda e: e["drags"][0].update(start=5000, end=5010),
     r"drags\[0\]\.start_time: .* outside the pose"),
    ("NaN speed", 295, lambda e: e["segments"][0].update(speed=float("nan")), r"segments\[0\]\.speed: nan is not"),
    ("infinite time", 296, lambda e: e["next_poses"][0].update(time=float("inf")), r"next_poses\[0\]\.time"),
    ("negative frame", 295, lambda e: e["next_poses"][0].update(start=-3), r"next_poses\[0\]\.start: frame -3 is negative"),
    ("link to no pose", 296, lambda e: e.update(link=999), r"link: pose 999 is not in the file's pose table"),
    ("frames and range", 295, lambda e: e.update(end=e["end"] + 1), r"frames: 35, but start\.\.end"),
    ("duration", 295, lambda e: e.update(duration=2.5), r"duration: 2\.5 s"),
    ("loop outside", 140, lambda e: e["loop"].update(start_frame=e["end"], end_frame=e["end"] + 3), r"loop: frames"),
    ("bone name", 295, lambda e: e["attacks"][0].update(bones=['bau"R']), r"attacks\[0\]\.bones"),
    ("text frame", 295, lambda e: e.update(start="one"), r"start: expected a frame number"),
    ("segment kind", 295, lambda e: e["segments"][1].update(kind="hold"), r"segments\[1\]\.kind"),
    ("name", 295, lambda e: e.update(name="a{b}"), r"name: pose name 'a\{b\}': no control characters or braces"),
]


@pytest.mark.parametrize("case, pid, edit, words", BAD, ids=[b[0] for b in BAD])
def test_bad_extras_one_line(case, pid, edit, words, sample_exports, sample_folder, tmp_path, capsys) -> None:
    """Each is the project's error naming the file and the field (the API raises
    FormatError; the command prints one line, exits 2 and writes nothing)."""
    from meteor_anim.cli.main import main
    doc, blob = _glb_json(sample_exports["glb"])
    edit(_anim(doc, pid))
    bad = tmp_path / "bad.glb"
    bad.write_bytes(pack_glb(doc, blob))
    with pytest.raises(FormatError, match=r"bad\.glb: animations\[\d+\]\.extras\.meteor_anim\." + words):
        import_animation(sample_folder / "P0.bnc", bad, animation=str(pid))
    out = tmp_path / "out.amb"
    code = main(["import-anim", str(sample_folder / "P0.bnc"), str(bad), "-o", str(out), "--animation", str(pid),
                 "--pos", str(tmp_path / "out.pos")])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and "bad.glb" in err and "Traceback" not in err
    assert not out.exists() and not (tmp_path / "out.pos").exists()


def test_bad_sidecar_names_the_sidecar(sample_exports, sample_folder, tmp_path) -> None:
    bvh = tmp_path / "p0.bvh"
    shutil.copyfile(sample_exports["bvh"], bvh)
    side = json.loads(Path(str(sample_exports["bvh"]) + ".json").read_text(encoding="utf-8"))
    k = next(i for i, e in enumerate(side["pose_table"]["poses"]) if e["id"] == 295)
    side["pose_table"]["poses"][k]["drags"][0]["color"] = [255, 300, 0]
    Path(str(bvh) + ".json").write_text(json.dumps(side), encoding="utf-8")
    with pytest.raises(FormatError, match=rf"p0\.bvh\.json: pose_table\.poses\[{k}\]\.drags\[0\]\.color"):
        import_animation(sample_folder / "P0.bnc", bvh, animation="295")


# ---------------------------------------------------------------------------------------
# overrides and files without a table
# ---------------------------------------------------------------------------------------
def test_options_override_the_file(sample_exports, sample_folder, tmp_path, capsys) -> None:
    """--name replaces the file's name (the rest is carried); --fps other than the table's
    leaves the table behind (frames resampled, a warning says so)."""
    from meteor_anim.cli.main import main
    bnc = sample_folder / "P0.bnc"
    code = main(["import-anim", str(bnc), str(sample_exports["glb"]), "-o", str(tmp_path / "a.amb"), "--pos",
                 str(tmp_path / "a.pos"), "--animation", "295", "--name", "新招"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "carried from the pose table (version 2): segments, attacks, next_poses, drags; frames moved by -241" in out
    assert formats.read(tmp_path / "a.pos").get(0).name == "新招"
    code = main(["import-anim", str(bnc), str(sample_exports["glb"]), "-o", str(tmp_path / "b.amb"), "--pos",
                 str(tmp_path / "b.pos"), "--animation", "295", "--fps", "60"])
    out, err = capsys.readouterr()
    assert code == 0 and "is at 30 fps and the .amb at 60" in err and "carried from the pose table" not in out
    p = formats.read(tmp_path / "b.pos").get(0)
    assert p.segments == [] and p.attacks == [] and p.end - p.start + 1 == 62      # 1.0222 s every 1/60 s


def test_link_missing_in_the_written_table_warns(sample_exports, sample_folder, tmp_path) -> None:
    """Pose 296 links to 297: a new table without 297 gets the link and a warning."""
    r = import_files(sample_folder / "P0.bnc", sample_exports["glb"], tmp_path / "x.amb", pos=tmp_path / "x.pos",
                     animation="296")
    assert formats.read(tmp_path / "x.pos").get(r["pose"]).link == 297
    assert any("links to pose 297, which this table does not have" in w for w in r["warnings"])


def test_foreign_files_carry_nothing(sample_exports, sample_folder, tmp_path) -> None:
    """Without the export's markers (extras removed, sidecar gone) nothing is carried."""
    doc, blob = _glb_json(sample_exports["glb"])
    doc.pop("extras")
    for x in doc["scenes"] + doc["animations"]:
        x.pop("extras", None)
    plain = tmp_path / "plain.glb"
    plain.write_bytes(pack_glb(doc, blob))
    bvh = tmp_path / "plain.bvh"
    shutil.copyfile(sample_exports["bvh"], bvh)
    for path in (plain, bvh):
        imp = import_animation(sample_folder / "P0.bnc", path, animation="0")
        assert (imp.carried, imp.frame_offset, imp.table_version) == ([], None, None)
        assert imp.pose.segments == [] and imp.pose.loop_start is None


# ---------------------------------------------------------------------------------------
# the offset mapping (property tests)
# ---------------------------------------------------------------------------------------
def _frame_pair(lo: int, hi: int):
    return st.tuples(st.integers(lo, hi), st.integers(0, 12)).map(lambda t: (t[0], t[0] + t[1]))


@st.composite
def poses(draw) -> Pose:
    start = draw(st.integers(0, 5000))
    end = start + draw(st.integers(0, 60))
    span = (max(0, start - 80), end + 80)
    speeds = st.one_of(st.none(), st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0, 0.45]))
    segs = [Segment(draw(st.sampled_from(["blend", "action"])), a, b, draw(speeds))
            for a, b in draw(st.lists(_frame_pair(*span), max_size=4))]
    attacks = [Attack(bones_raw=["bau R Hand"], bones=["bau_R_Hand"], start=a, end=b, attack_type=1,
                      target_pose=draw(st.integers(0, 600)), defense_value=0.6) for a, b in
               draw(st.lists(_frame_pair(*span), max_size=3))]
    nexts = [NextPose(a, b, draw(st.sampled_from([None, 0.1, 0.25]))) for a, b in draw(st.lists(_frame_pair(*span), max_size=2))]
    drags = [Drag(a, b, 0.05, (255, 255, 198)) for a, b in draw(st.lists(_frame_pair(*span), max_size=2))]
    loop = draw(st.one_of(st.none(), _frame_pair(start, end).filter(lambda ab: ab[1] <= end)))
    return Pose(draw(st.integers(0, 600)), name="x", source=0, start=start, end=end,
                loop_start=None if loop is None else loop[0], loop_end=None if loop is None else loop[1],
                link=draw(st.one_of(st.none(), st.integers(0, 600))), segments=segs, attacks=attacks,
                next_poses=nexts, drags=drags)


def _entry(p: Pose) -> Dict[str, Any]:
    """An entry as the exporter writes it (times on the game's clock), from the test."""
    tm = PoseTiming.from_pose(p)

    def times(lo, hi):
        if hi < p.start or lo > p.end:
            return {"start_time": None, "end_time": None}
        return {"start_time": round(tm.key_time(max(lo, p.start)), 6), "end_time": round(tm.key_time(min(hi, p.end)), 6)}
    loop = None
    if tm.loop is not None:
        loop = {"start_frame": tm.loop[0], "end_frame": tm.loop[1], **times(*tm.loop)}
    return {"id": p.id, "name": p.name, "start": p.start, "end": p.end, "frames": tm.num_keys,
            "duration": round(tm.duration, 6), "loop": loop, "link": p.link, "effect_type": None, "effect_id": None,
            "segments": [{"kind": s.kind, "start": s.start, "end": s.end, "speed": s.speed, **times(s.start, s.end)}
                         for s in p.segments],
            "attacks": [{"bones": list(a.bones), "start": a.start, "end": a.end, **times(a.start, a.end),
                         **{k: getattr(a, k) for k in ATTACK_KEYS}} for a in p.attacks],
            "next_poses": [{"start": n.start, "end": n.end, "time": n.time, **times(n.start, n.end)}
                           for n in p.next_poses],
            "drags": [{"start": d.start, "end": d.end, "time": d.time, "color": list(d.color), **times(d.start, d.end)}
                      for d in p.drags]}


@settings(max_examples=150, deadline=None)
@given(p=poses(), first=st.integers(1, 20000))
def test_offset_mapping(p: Pose, first: int) -> None:
    """Every frame moves by first - Start; a frame that would fall below 0 is written as 0
    (only frames before Start can), and the game's clock of the new pose is the old one's."""
    ids = set(range(601))
    c = read_entry(_entry(p), version=2, fps=30, path="t.glb", where="e", pose_ids=ids)
    new, off, warns = carry(c, pose_id=7, first_frame=first, name="x", name_codec="big5", source=1)
    assert off == first - p.start and (new.start, new.end) == (first, p.end + off)
    want = moved(p, off)
    clamp = lambda v: None if v is None else max(v, 0)          # noqa: E731
    want["segments"] = [(k, clamp(a), clamp(b), s) for k, a, b, s in want["segments"]]
    want["attacks"] = [(x[0], x[1], clamp(x[2]), clamp(x[3])) + tuple(x[4:]) for x in want["attacks"]]
    want["next_poses"] = [(clamp(a), clamp(b), t) for a, b, t in want["next_poses"]]
    want["drags"] = [(clamp(a), clamp(b), t, col) for a, b, t, col in want["drags"]]
    tm = PoseTiming.from_pose(p)
    want["loop"] = (None, None) if tm.loop is None else (tm.loop[0] + off, tm.loop[1] + off)
    assert fields(new) == want
    assert bool(warns) == any(v is not None and v + off < 0 for blk in (p.segments, p.attacks, p.next_poses, p.drags)
                              for b in blk for v in (b.start, b.end))
    same_clock(new, p, off)


@settings(max_examples=200, deadline=None)
@given(v=st.one_of(st.none(), st.integers(0, 1 << 30)), off=st.integers(-(1 << 30), 1 << 30))
def test_shift_frame(v, off) -> None:
    if v is not None and v + off > MAX_FRAME:
        with pytest.raises(MeteorError, match="past 2147483647"):
            shift_frame(v, off)
        return
    s, clamped = shift_frame(v, off)
    if v is None:
        assert (s, clamped) == (None, False)
    else:
        assert clamped == (v + off < 0) and s == max(v + off, 0)


@settings(max_examples=150, deadline=None)
@given(n=st.integers(1, 200), fps=st.sampled_from([15, 25, 30, 60]),
       speeds=st.lists(st.sampled_from([0.5, 1.0, 2.0, 0.75]), min_size=0, max_size=3))
def test_the_two_clocks(n, fps, speeds) -> None:
    """Version 2: the animation lasts to the key time of End; version 1 one frame more;
    uniform poses: (n-1)/fps and n/fps.  Key times increase in both."""
    segs = [Segment("action", 10 + i * 7, 10 + i * 7 + 5, s) for i, s in enumerate(speeds)]
    k2, _, d2 = clock(2, 10, 9 + n, fps, segs)
    k1, f1, d1 = clock(1, 10, 9 + n, fps, segs)
    assert len(k1) == len(k2) == n and np.all(np.diff(k1) > 0) and np.all(np.diff(k2) > 0)
    assert math.isclose(d2, k2[-1]) and math.isclose(d1, k1[-1] + f1[-1])
    if not speeds:
        assert math.isclose(d2, (n - 1) / fps, abs_tol=1e-12) and math.isclose(d1, n / fps, abs_tol=1e-12)
    assert np.array_equal(k2, PoseTiming.from_pose(Pose(0, source=0, start=10, end=9 + n, segments=segs), fps).key_times)


JSON = st.recursive(st.none() | st.booleans() | st.integers(-(10 ** 12), 10 ** 12)
                    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
                    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=5), c, max_size=3),
                    max_leaves=6)


@pytest.fixture(scope="module")
def sample_entries(sample_exports) -> List[Dict[str, Any]]:
    doc, _ = _glb_json(sample_exports["glb"])
    return [a["extras"]["meteor_anim"] for a in doc["animations"]]


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_mutated_entries_are_format_errors(sample_entries, data) -> None:
    """Any value anywhere in an entry (or a key gone): the entry reads, or a FormatError
    names the field; never another exception."""
    e = json.loads(json.dumps(data.draw(st.sampled_from(sample_entries))))
    for _ in range(data.draw(st.integers(1, 3))):
        obj = e
        blocks = [k for k in ("segments", "attacks", "next_poses", "drags")
                  if isinstance(e.get(k), list) and e[k] and all(isinstance(x, dict) and x for x in e[k])]
        if blocks and data.draw(st.booleans()):
            obj = data.draw(st.sampled_from(e[data.draw(st.sampled_from(blocks))]))
        elif isinstance(e.get("loop"), dict) and e["loop"] and data.draw(st.booleans()):
            obj = e["loop"]
        key = data.draw(st.sampled_from(sorted(obj)))
        if data.draw(st.integers(0, 4)) == 0:
            del obj[key]
        else:
            obj[key] = data.draw(JSON)
    try:
        c = read_entry(e, version=data.draw(st.sampled_from([1, 2])), fps=30, path="m.glb", where="e",
                       pose_ids=set(range(600)))
    except FormatError as err:
        assert str(err).startswith("m.glb: e") and "\n" not in str(err)
        return
    new, _, _ = carry(c, pose_id=1, first_frame=data.draw(st.integers(0, 1000)), name=None, name_codec=None,
                      source=1)
    assert new.end - new.start + 1 == c.num_frames


def test_carried_attack_plays_like_the_original(sample_folder, sample_exports, tmp_path) -> None:
    """In a game folder holding both, the action player plays the imported attack as the
    original: the same events at the same times (attack on/off with bones, trail, input
    window, the queued combo cutting in), the same pose at every tick."""
    from meteor_anim.model.character import load_character
    from meteor_anim.play import ActionPlayer
    game = tmp_path / "game"
    shutil.copytree(sample_folder, game)
    r = import_files(game / "P0.bnc", sample_exports["glb"], game / "p0.amb", pos=game / "P0.pos",
                     append_to=game / "p0.amb", animation="295", force=True)
    ch = load_character(game, 0, with_mesh=False)
    runs = []
    for pid in (295, r["pose"]):
        pl = ActionPlayer(ch, loop="forever")
        pl.play(pid, blend=0.0)
        events, frames, rots = [], [], []
        for tick in range(70):
            if tick == 26:
                # inside the NextPose window (frames 254..270); the sample's combo table knows
                # 295 -> 296 only, not the imported copy's new id: the timing is what is compared
                assert pl.queue(296, allow_any=True)
            events += [(round(e.t, 6), e.kind, "self" if e.pose == pid else e.pose,
                        {k: v for k, v in e.info.items() if k != "from"})
                       for e in pl.update(1 / 60)]
            frames.append(pl.frame - (r["frame_offset"] if pl.pose == r["pose"] else 0))
            rots.append(pl.local_rot.copy())
        runs.append((events, frames, rots))
    (e1, f1, r1), (e2, f2, r2) = runs
    kinds = {k for _, k, _, _ in e1}
    assert {"attack_on", "attack_off", "drag_on", "next_pose_open"} <= kinds
    assert any(k == "pose_started" and p == 296 for _, k, p, _ in e1)          # the combo cut in
    assert e1 == e2 and f1 == f2
    assert _same_rot(np.array(r1), np.array(r2)) < 1e-4
