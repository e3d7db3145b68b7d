"""Editing a .pos in place (formats.pos.edit): only the edited pose's bytes change, every value
is checked as the reader and the clock need it, refused edits change nothing, saves keep a
backup and refuse a file changed on disk."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Dict, List, Tuple

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import meteor_anim as ma
from meteor_anim.errors import EditError
from meteor_anim.formats.pos import parse, serialize
from meteor_anim.formats.pos.edit import (ATTACK_PARTS, apply_edit, backup_name, check_pose, pose_table,
                                          save_edits)

from ..conftest import real_file

#: The windows of the game's own files that reach outside their pose (measured on P0 and P1;
#: the same in both): the editor must accept these files as they are.
_OUTSIDE = {80, 81, 82, 206, 224, 368, 369, 375, 424, 446, 471, 485, 486, 516, 540, 562}


def _load(name: str) -> Tuple[bytes, "ma.formats.pos.PosFile"]:
    data = real_file(name).read_bytes()
    return data, parse(data)


def _pose_spans(data: bytes) -> Dict[int, bytes]:
    """Each pose's bytes as the reader sliced them."""
    return {p.id: p._raw for p in parse(data).poses}


def _only_changed(before: bytes, after: bytes, pose_id: int) -> None:
    """Every pose but ``pose_id`` is the same bytes, in the same order, and so is the rest."""
    a, b = _pose_spans(before), _pose_spans(after)
    assert list(a) == list(b)
    assert [k for k in a if a[k] != b[k]] == [pose_id]
    # the bytes outside the edited pose: identical
    ia, ib = before.index(a[pose_id]), after.index(b[pose_id])
    assert before[:ia] == after[:ib]
    assert before[ia + len(a[pose_id]):] == after[ib + len(b[pose_id]):]


@pytest.mark.parametrize("name", ["P0", "P1"])
def test_every_real_pose_passes_the_checks(name: str) -> None:
    _, pf = _load(f"{name}.pos")
    bones = ma.read(real_file(f"{name}.bnc")).names
    outside = set()
    for p in pf.poses:
        for w in check_pose(p, pf, bones=bones):
            if "outside the pose" in w:
                outside.add(p.id)
    assert outside == _OUTSIDE


def test_moved_next_pose_window_changes_only_that_pose() -> None:
    data, pf = _load("P0.pos")
    before = pose_table(pf.get(295))
    r = apply_edit(pf, 295, {"next_poses": [{"start": 5752}]})
    assert r.changed == ["next_poses[0].start"] and r.warnings == []
    out = serialize(pf)
    _only_changed(data, out, 295)
    back = pose_table(parse(out).get(295))
    assert back["next_poses"] == [{**before["next_poses"][0], "start": 5752}]
    assert {k: v for k, v in back.items() if k != "next_poses"} == \
        {k: v for k, v in before.items() if k != "next_poses"}


def test_new_attack_window_and_link() -> None:
    data, pf = _load("P0.pos")
    bones = ma.read(real_file("P0.bnc")).names
    table = pose_table(pf.get(295))
    attacks = table["attacks"] + [{"start": 5770, "end": 5775, "bones": ["bau_R_Hand", "weapon"]}]
    r = apply_edit(pf, 295, {"attacks": attacks, "link": 296}, bones=bones)
    assert "link" in r.changed and "attacks (1 -> 2 blocks)" in r.changed
    out = serialize(pf)
    _only_changed(data, out, 295)
    p = parse(out).get(295)
    assert p.link == 296 and len(p.attacks) == 2
    a = p.attacks[1]
    assert (a.start, a.end, a.bones) == (5770, 5775, ["bau_R_Hand", "weapon"])
    assert a.bones_raw == ["bau R Hand", "weapon"]          # written the game's way, with spaces
    assert p.attacks[0] == parse(data).get(295).attacks[0]


def test_timeline_json_reads_the_change(tmp_path: Path, capsys) -> None:
    from meteor_anim.cli.main import main
    data, pf = _load("P0.pos")
    apply_edit(pf, 295, {"next_poses": [{"start": 5752, "time": 0.2}]})
    path = tmp_path / "P0.pos"
    save_edits(pf, real_file("P0.pos"), loaded=data, out=path)
    assert main(["poses", str(path), "--timeline", "--json"]) == 0
    rows = {r["id"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows[295]["table"]["next_poses"] == [{"start": 5752, "end": 5777, "time": 0.2}]
    # the clock reads the moved window: it opens at the key time of frame 5752 (5 frames at speed 2)
    assert rows[295]["windows"]["next_pose"][0] == pytest.approx(5 / 30 / 2, abs=1e-6)


@pytest.mark.parametrize("patch, field", [
    ({"start": 5800}, "start"),                                   # start after end
    ({"loop_start": 5750, "loop_end": 5800}, "loop_start"),       # loop past the end
    ({"link": 9999}, "link"),                                     # no such pose
    ({"segments": [{"speed": float("nan")}]}, "segments[0].speed"),
    ({"segments": [{"speed": 1e9}]}, "segments[0].speed"),
    ({"next_poses": [{"time": -1}]}, "next_poses[0].time"),
    ({"next_poses": [{"start": 5780, "end": 5760}]}, "next_poses[0].start"),
    ({"attacks": [{"bones": ["nose"]}]}, "attacks[0].bones"),
    ({"drags": [{"color": [1, 2, 300]}]}, "drags[0].color[2]"),
    ({"segments": [{}, {}, {}, {"start": 5750, "end": 5760}]}, "segments[3].kind"),
    ({"name": "\u0e01\u0e02"}, "name"),                           # Thai: neither Big5 nor GBK
    ({"end": True}, "end"),
    ({"nonsense": 1}, "nonsense"),
    ({"id": 12}, "id"),
])
def test_refused_edits_change_nothing(patch, field) -> None:
    data, pf = _load("P0.pos")
    bones = ma.read(real_file("P0.bnc")).names
    with pytest.raises(EditError) as e:
        apply_edit(pf, 295, patch, bones=bones)
    assert e.value.field == field
    assert serialize(pf) == data


def test_frames_checked_against_the_source() -> None:
    data, pf = _load("P0.pos")
    with pytest.raises(EditError, match="past the last frame 649 of source 1") as e:
        apply_edit(pf, 0, {"end": 700}, frames={1: (0, 649)})
    assert e.value.field == "end"
    r = apply_edit(pf, 0, {"end": 60, "loop_end": 60}, frames={1: (0, 649)})
    assert sorted(r.changed) == ["end", "loop_end"]


def test_attack_parts_are_the_real_files_names() -> None:
    names = set()
    for f in ("P0.pos", "P1.pos"):
        for p in parse(real_file(f).read_bytes()).poses:
            for a in p.attacks:
                names.update(a.bones)
    skeleton = set(ma.read(real_file("P0.bnc")).names)
    assert names - skeleton == set(ATTACK_PARTS)


def test_save_in_place_keeps_a_backup_and_refuses_a_changed_file(tmp_path: Path) -> None:
    data = real_file("P0.pos").read_bytes()
    path = tmp_path / "P0.pos"
    path.write_bytes(data)
    pf = parse(data)
    apply_edit(pf, 295, {"link": 296})
    r = save_edits(pf, path, loaded=data)
    assert r.poses_changed == [295] and r.written == str(path)
    assert Path(r.backup).read_bytes() == data and Path(r.backup).name.startswith("P0.pos.bak-")
    first = path.read_bytes()
    # a second save from a stale load is refused: the file changed since
    apply_edit(pf, 295, {"link": 297})
    with pytest.raises(EditError, match="changed on disk"):
        save_edits(pf, path, loaded=data)
    assert path.read_bytes() == first
    # from the fresh bytes it saves, and the earlier backup is kept as it was
    pf2 = parse(first)
    apply_edit(pf2, 295, {"link": 297})
    r2 = save_edits(pf2, path, loaded=first)
    assert r2.backup != r.backup and Path(r.backup).read_bytes() == data
    assert Path(r2.backup).read_bytes() == first
    assert parse(path.read_bytes()).get(295).link == 297


def test_save_elsewhere_never_overwrites(tmp_path: Path) -> None:
    data = real_file("P0.pos").read_bytes()
    pf = parse(data)
    apply_edit(pf, 0, {"link": 1})
    out = tmp_path / "new.pos"
    out.write_bytes(b"mine")
    with pytest.raises(ma.errors.OutputError):
        save_edits(pf, real_file("P0.pos"), loaded=data, out=out)
    assert out.read_bytes() == b"mine"


def test_backup_name_is_utc_stamped() -> None:
    assert backup_name(Path("x/P0.pos"), 0).name == "P0.pos.bak-19700101T000000Z"


# ---- properties ----------------------------------------------------------------------------
_ints = st.one_of(st.integers(-5, 7000), st.none(), st.booleans(), st.floats(allow_nan=True))
_block = st.dictionaries(st.sampled_from(["start", "end", "speed", "time", "kind", "bones", "color"]),
                         st.one_of(_ints, st.sampled_from(["blend", "action", "x"]),
                                   st.lists(st.sampled_from(["weapon", "bau_Head", "no"]), max_size=3),
                                   st.lists(st.integers(-1, 300), min_size=3, max_size=3)),
                         max_size=4)
_patch = st.dictionaries(
    st.sampled_from(["start", "end", "loop_start", "loop_end", "link", "source", "name",
                     "segments", "attacks", "drags", "next_poses"]),
    st.one_of(_ints, st.text(max_size=5), st.lists(_block, max_size=4)), max_size=4)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pose=st.sampled_from([0, 20, 152, 295, 296, 375, 526]), patch=_patch)
def test_any_patch_is_refused_whole_or_reads_back(pose: int, patch) -> None:
    data = real_file("P0.pos").read_bytes()
    pf = parse(data)
    bones = ma.read(real_file("P0.bnc")).names
    try:
        r = apply_edit(pf, pose, patch, bones=bones)
    except EditError as e:
        assert isinstance(e.field, str)
        assert serialize(pf) == data                      # nothing changed
        return
    out = serialize(pf)
    back = parse(out)
    assert pose_table(back.get(pose)) == r.table
    if r.changed:
        spans_a, spans_b = _pose_spans(data), _pose_spans(out)
        assert [k for k in spans_a if spans_a[k] != spans_b[k]] in ([pose], [])
    else:
        assert out == data


def test_cli_edit_pose_in_place_and_to_a_file(tmp_path: Path, capsys) -> None:
    from meteor_anim.cli.main import main
    for name in ("P0.pos", "P0.bnc", "p0.amb"):
        (tmp_path / name).write_bytes(real_file(name).read_bytes())
    path = tmp_path / "P0.pos"
    code = main(["edit-pose", str(path), "--pose", "0", "--set", "loop_end=60", "--set", "end=60",
                 "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["poses_changed"] == [0] and out["backup"]
    assert "checked against character 0" in out["checked"]
    assert parse(path.read_bytes()).get(0).end == 60
    baks = sorted(p.name for p in tmp_path.iterdir() if ".bak-" in p.name)
    assert len(baks) == 1
    # past the own .amb's last frame: refused with the field, nothing written
    before = path.read_bytes()
    assert main(["edit-pose", str(path), "--pose", "0", "--set", "end=700"]) == 2
    err = capsys.readouterr().err
    assert "past the last frame 649 of source 1" in err and err.count("\n") == 1
    assert path.read_bytes() == before
    # a block field by index, to another file
    new = tmp_path / "new.pos"
    assert main(["edit-pose", str(path), "--pose", "295", "--set", "next_poses.0.start=5752",
                 "-o", str(new)]) == 0
    capsys.readouterr()
    _only_changed(before, new.read_bytes(), 295)
    # -o onto an existing file: refused
    assert main(["edit-pose", str(path), "--pose", "295", "--set", "link=296", "-o", str(new)]) == 2
    assert "exists" in capsys.readouterr().err
    # dry run writes nothing
    assert main(["edit-pose", str(path), "--pose", "295", "--set", "link=296", "--dry-run"]) == 0
    assert "nothing written" in capsys.readouterr().out and path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir() if ".bak-" in p.name) == baks


@pytest.mark.parametrize("arg, msg", [("bogus", "expected FIELD=VALUE"),
                                      ("segments.9.speed=1", "the next new one is segments.3"),
                                      ("link.0=1", "only segments, attacks")])
def test_cli_bad_set(tmp_path: Path, capsys, arg: str, msg: str) -> None:
    from meteor_anim.cli.main import main
    assert main(["edit-pose", str(real_file("P0.pos")), "--pose", "295", "--set", arg, "--dry-run"]) == 2
    assert msg in capsys.readouterr().err
