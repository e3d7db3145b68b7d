"""The meteor-anim command: JSON contracts, human output, errors in one line."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from meteor_anim.cli.main import main


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_info_bnc_json(capsys, chars_dir: Path):
    code, out, _ = run(capsys, "info", chars_dir / "P0.bnc", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["format"] == "bnc" and d["bones"] == 30 and d["dummies"] == 6


def test_info_skc_json(capsys, chars_dir: Path):
    d = json.loads(run(capsys, "info", chars_dir / "p0.skc", "--json")[1])
    assert d["format"] == "skc" and d["vertices"] == 1290 and d["materials"] == 5
    assert d["max_influences"] == 3 and d["triangles"] > 0


def test_info_amb_json(capsys, chars_dir: Path):
    d = json.loads(run(capsys, "info", chars_dir / "p0.amb", "--json")[1])
    assert d == {**d, "format": "amb", "bones": 30, "dummies": 6, "frames": 650, "fps": 30,
                 "first_frame": 0, "last_frame": 649}


def test_info_pos_json(capsys, chars_dir: Path):
    d = json.loads(run(capsys, "info", chars_dir / "P0.pos", "--json")[1])
    assert d["format"] == "pos" and len(d["poses"]) == 574
    by_id = {p["id"]: p for p in d["poses"]}
    assert by_id[295]["name"] == "刀輕右揮"
    assert by_id[0] == {"id": 0, "name": by_id[0]["name"], "source": 1, "start": 1, "end": 65}
    assert by_id[101]["source"] is None and by_id[101]["start"] is None


def test_info_folder_json(capsys, data_dir: Path):
    d = json.loads(run(capsys, "info", data_dir, "--json")[1])
    chars = {c["number"]: c for c in d["characters"]}
    assert set(chars) == {0, 1}
    c0 = chars[0]
    assert c0["poses"] == 574 and 0 < c0["playable_poses"] < 574
    assert any("character.amb" in m for m in c0["missing"])
    assert c0["files"]["skc_800"].endswith("p0_800.skc")


def test_info_human_table(capsys, data_dir: Path):
    code, out, _ = run(capsys, "info", data_dir)
    assert code == 0 and "character" in out and "471 of 574 poses need character.amb" in out


def test_poses_json(capsys, data_dir: Path):
    rows = json.loads(run(capsys, "poses", data_dir, "-c", "0", "--json")[1])
    assert len(rows) == 574
    r0 = rows[0]
    assert set(r0) >= {"id", "name", "source", "start", "end", "duration", "loop", "playable"}
    assert r0["playable"] is True and r0["loop"] == [1, 65] and r0["duration"] == pytest.approx(64 / 30)
    r24 = next(r for r in rows if r["id"] == 24)
    assert r24["playable"] is False and r24["duration"] == pytest.approx(30 / 60)   # 30 steps at speed 2
    assert next(r for r in rows if r["id"] == 101)["duration"] is None


def test_poses_of_a_pos_file_with_timeline(capsys, chars_dir: Path):
    code, out, _ = run(capsys, "poses", chars_dir / "P0.pos", "--json", "--timeline")
    rows = {r["id"]: r for r in json.loads(out)}
    assert code == 0 and len(rows) == 574
    r = rows[271]             # docs/timing.md's worked example
    assert set(r) == {"id", "name", "source", "start", "end", "duration", "loop", "playable", "key_times",
                      "loop_seconds", "windows", "entry_frame", "entry_frame_after_attack", "table"}
    assert r["table"]["start"] == r["start"] and r["table"]["next_poses"] == [{"start": 10185, "end": 10207, "time": 0.3}]
    assert r["duration"] == pytest.approx(50.75 / 30, abs=1e-6) and len(r["key_times"]) == 39
    assert r["key_times"][9] == pytest.approx(18 / 30, abs=1e-6) and r["loop"] is None and r["loop_seconds"] is None
    assert set(r["windows"]) == {"attack", "drag", "next_pose", "blend"}
    assert r["windows"]["next_pose"] == pytest.approx([12 / 30, 37 / 30], abs=1e-6)
    assert r["windows"]["attack"][0][:2] == pytest.approx([25 / 30, 27 / 30], abs=1e-6)
    assert (r["entry_frame"], r["entry_frame_after_attack"]) == (10179, 10183)
    assert rows[0]["loop"] == [1, 65] and rows[0]["loop_seconds"] == pytest.approx([0, 64 / 30], abs=1e-6)
    assert rows[101]["key_times"] is None and rows[101]["windows"] is None and rows[101]["playable"] is False
    code, out, _ = run(capsys, "poses", chars_dir / "P0.pos")
    assert code == 0 and "574 poses" in out


def test_poses_refuses_a_huge_end_in_bounded_memory(capsys, tmp_path: Path):
    import tracemalloc
    from meteor_anim.formats import pos as posfmt
    path = tmp_path / "huge.pos"
    path.write_bytes(posfmt.serialize(posfmt.parse(b"Pose 0\n{\n source 1\n Start 1\n End 2147483647\n}\n"
                                                   b"Pose 1\n{\n source 1\n Start 1\n End 10\n}\n")))
    tracemalloc.start()
    try:
        code, out, _ = run(capsys, "poses", path, "--json", "--timeline")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    rows = json.loads(out)
    assert code == 0 and peak < 64 << 20
    assert rows[0]["playable"] is False and rows[0]["duration"] is None and rows[0]["key_times"] is None
    assert rows[1]["playable"] is True and rows[1]["duration"] == pytest.approx(9 / 30)


def test_poses_argument_errors_are_one_line_exit_2(capsys, data_dir: Path, chars_dir: Path):
    code, out, err = run(capsys, "poses", data_dir)
    assert code == 2 and out == "" and "-c N" in err and err.count("\n") == 1
    code, _, err = run(capsys, "poses", chars_dir / "p0.amb")
    assert code == 2 and ".pos file or a game folder" in err


def test_poses_synthetic_all_source0_playable(capsys, synth_folder: Path):
    rows = json.loads(run(capsys, "poses", synth_folder, "-c", "0", "--json")[1])
    assert next(r for r in rows if r["id"] == 24)["playable"] is True


def test_bad_file_is_one_line_exit_2(capsys, tmp_path: Path):
    bad = tmp_path / "bad.amb"
    bad.write_bytes(b"BANIX" + b"\0" * 16)
    code, out, err = run(capsys, "info", bad)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "bad.amb" in err and "Traceback" not in err


def test_missing_path(capsys, tmp_path: Path):
    code, _, err = run(capsys, "info", tmp_path / "nothing.pos")
    assert code == 2 and "nothing.pos" in err


def test_help_on_every_command():
    for cmd in ["info", "poses", "sample", "export"]:
        r = subprocess.run([sys.executable, "-m", "meteor_anim", cmd, "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "usage:" in r.stdout, cmd


def test_sample_rest_json(capsys, data_dir: Path):
    d = json.loads(run(capsys, "sample", data_dir, "-c", "0", "--rest", "--json")[1])
    assert d["space"] == "native" and len(d["nodes"]) == 36
    by = {n["name"]: n for n in d["nodes"]}
    assert set(by["b"]) >= {"name", "kind", "parent", "position", "rotation"}
    assert by["d_base"]["parent"] is None and by["b"]["parent"] == "d_base" and by["b"]["kind"] == "bone"
    assert by["d_top"]["kind"] == "dummy" and by["d_top"]["parent"] == "bau_Head"
    assert by["b"]["position"][2] == pytest.approx(20.264, abs=1e-3)


def test_sample_pose_reports_root_motion(capsys, synth_folder: Path):
    # synthetic character.amb moves d_base along +X; pose 23 plays frames 1625..1660 of it
    a = json.loads(run(capsys, "sample", synth_folder, "-c", "0", "--pose", "23", "--time", "0", "--json")[1])
    b = json.loads(run(capsys, "sample", synth_folder, "-c", "0", "--pose", "23", "--time", "0.5", "--json")[1])
    xa = next(n for n in a["nodes"] if n["name"] == "d_base")["position"][0]
    xb = next(n for n in b["nodes"] if n["name"] == "d_base")["position"][0]
    assert xb > xa


def test_sample_frame_and_spaces(capsys, data_dir: Path):
    nat = json.loads(run(capsys, "sample", data_dir, "-c", "1", "--frame", "10", "--json")[1])
    gl = json.loads(run(capsys, "sample", data_dir, "-c", "1", "--frame", "10", "--space", "gltf", "--json")[1])
    un = json.loads(run(capsys, "sample", data_dir, "-c", "1", "--frame", "10", "--space", "unity", "--json")[1])
    assert gl["space"] == "gltf" and un["space"] == "unity"
    head_n = next(n for n in nat["nodes"] if n["name"] == "d_top")["position"]
    head_u = next(n for n in un["nodes"] if n["name"] == "d_top")["position"]
    assert head_u == pytest.approx([head_n[0], head_n[2], head_n[1]], abs=1e-4)


def test_sample_source0_missing_is_clear(capsys, data_dir: Path):
    code, _, err = run(capsys, "sample", data_dir, "-c", "0", "--pose", "23", "--json")
    assert code == 2 and "character.amb" in err
