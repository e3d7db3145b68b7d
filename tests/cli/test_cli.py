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
    assert r0["reason"] is None and r24["reason"] == "needs character.amb, not found"
    assert next(r for r in rows if r["id"] == 101)["reason"] == "empty (no frame source)"
    assert next(r for r in rows if r["id"] == 101)["duration"] is None


def test_poses_of_a_pos_file_with_timeline(capsys, chars_dir: Path):
    code, out, _ = run(capsys, "poses", chars_dir / "P0.pos", "--json", "--timeline")
    rows = {r["id"]: r for r in json.loads(out)}
    assert code == 0 and len(rows) == 574
    r = rows[271]             # docs/timing.md's worked example
    assert set(r) == {"id", "name", "source", "start", "end", "duration", "loop", "playable", "reason", "key_times",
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
    # a .pos file alone cannot know whether the frames exist: unknown (null), not yes
    assert r["playable"] is None and r["reason"] is None and rows[101]["reason"] == "empty (no frame source)"
    assert {x["playable"] for x in rows.values()} == {None, False}
    code, out, _ = run(capsys, "poses", chars_dir / "P0.pos")
    assert code == 0 and "574 poses" in out and "cannot say whether their frames exist" in out


def test_one_reason_per_unplayable_pose_in_every_command(capsys, data_dir: Path, tmp_path: Path):
    """Issue 26: pose 295 needs character.amb, which the real folder lacks: poses (text and
    JSON), export, render, sample and simulate say so in the same words."""
    why = "needs character.amb, not found"
    rows = json.loads(run(capsys, "poses", data_dir, "-c", "0", "--json")[1])
    assert next(r for r in rows if r["id"] == 295)["reason"] == why
    text = run(capsys, "poses", data_dir, "-c", "0")[1]
    line = next(ln for ln in text.splitlines() if ln.startswith("295 "))
    assert line.rstrip().endswith("no        " + why)
    code, _, err = run(capsys, "export", data_dir, "-c", "0", "--poses", "0,295", "-o", tmp_path)
    assert code == 0 and f"character 0: pose 295 skipped: {why}" in err
    code, _, err = run(capsys, "render", data_dir, "-c", "0", "--pose", "295", "-o", tmp_path / "x.png")
    assert code == 2 and f"character 0: pose 295 is not playable: {why}" in err
    code, _, err = run(capsys, "sample", data_dir, "-c", "0", "--pose", "295", "--time", "0.1")
    assert code == 2 and f"character 0: pose 295 is not playable: {why}" in err
    script = tmp_path / "s.json"
    script.write_text(json.dumps({"dt": 0.05, "duration": 0.2, "commands": [{"t": 0, "play": 295}]}))
    code, _, err = run(capsys, "simulate", data_dir, "-c", "0", "--script", script)
    assert code == 2 and f"character 0: pose 295 is not playable: {why}" in err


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
    assert rows[0]["reason"] == "2147483647 frames (Start 1, End 2147483647) exceed the limit of 100000"
    assert rows[1]["playable"] is None and rows[1]["duration"] == pytest.approx(9 / 30)   # a .pos alone: unknown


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


@pytest.mark.parametrize("argv, want", [
    (["exprot", "x"], "invalid choice: 'exprot'"),
    (["export", "G", "-c", "0", "-o", "O", "--formt", "bvh"], "meteor-anim export: error: unrecognized arguments: "
                                                            "--formt bvh; did you mean --format? "
                                                            "(see meteor-anim export --help)"),
    (["render", "G", "-c", "0", "-o", "x.png", "--tme=3"], "did you mean --time?"),
    (["export", "G", "-c", "0", "-o", "O", "--format", "bvhh"], "invalid choice: 'bvhh'"),
    (["export", "G", "-c", "0", "-o", "O", "--formt", "bvh", "--forse"], "did you mean --formt -> --format, "
                                                                       "--forse -> --force?"),
])
def test_did_you_mean_for_mistyped_commands_options_and_choices(capsys, argv, want):
    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and want in err and err.count("\n") == 1
    if "invalid choice" in want:
        assert ("did you mean 'export'?" if argv[0] == "exprot" else "did you mean 'bvh'?") in err


def test_no_did_you_mean_when_nothing_is_close(capsys):
    with pytest.raises(SystemExit):
        main(["poses", "x", "--zzzzzz"])
    err = capsys.readouterr().err
    assert "unrecognized arguments: --zzzzzz" in err and "did you mean" not in err


@pytest.mark.parametrize("command", [["info"], ["poses", "-c", "0"], ["sample", "-c", "0", "--pose", "0"],
                                     ["export", "-c", "0", "-o", "OUT"], ["render", "-c", "0", "-o", "x.png"],
                                     ["view", "-c", "0"], ["demo"]])
def test_a_missing_folder_is_no_such_file_or_folder(capsys, tmp_path: Path, command):
    missing = tmp_path / "no" / "such" / "dir"
    argv = [command[0], str(missing), *[str(tmp_path / a) if a in ("OUT", "x.png") else a for a in command[1:]]]
    if command[0] == "demo":
        argv += ["--out", str(tmp_path / "demo")]
    assert main(argv) == 2
    assert f"{missing}: no such file or folder" in capsys.readouterr().err


def test_render_and_sample_say_when_a_time_was_wrapped_or_clamped(capsys, sample_folder: Path, tmp_path: Path):
    from meteor_anim.model.character import load_character
    ch = load_character(sample_folder, 0, with_mesh=False)
    walk = ch.clip(140).timing                     # the sample's walk loops
    ls = walk.loop_seconds
    assert ls is not None and ls[1] > ls[0]
    t = ls[1] + 10.25 * (ls[1] - ls[0])            # ten and a quarter cycles past the loop's end
    code, out, err = run(capsys, "sample", sample_folder, "-c", "0", "--pose", "140", "--time", f"{t!r}", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["time"] == t and doc["time_used"] == pytest.approx(float(walk.wrap(t)), abs=1e-9)
    assert ls[0] <= doc["time_used"] <= ls[1] and "wrapped into the loop" in err
    # the sampled pose is the one at the time used
    at_used = json.loads(run(capsys, "sample", sample_folder, "-c", "0", "--pose", "140", "--time",
                             f"{doc['time_used']!r}", "--json")[1])
    # (within float32 rounding: the runtime may have switched to its compiled backend between
    # the two calls in a long run, and the backends differ in the last bits)
    assert [n["name"] for n in at_used["nodes"]] == [n["name"] for n in doc["nodes"]]
    for a, b in zip(at_used["nodes"], doc["nodes"]):
        assert a["position"] == pytest.approx(b["position"], abs=1e-4)
        assert a["rotation"] == pytest.approx(b["rotation"], abs=1e-5)
    assert capsys.readouterr().err == ""
    once = next(p for p in ch.poses if p.loop_start is None and ch.is_playable(p))
    d = ch.clip(once.id).duration
    code, out, err = run(capsys, "render", sample_folder, "-c", "0", "--pose", once.id, "--time", d + 3,
                         "--size", "32x32", "--supersample", "1", "-o", tmp_path / "r.png", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["time_used"] == pytest.approx(d, abs=1e-6) and "clamped to its end" in err
    code, out, err = run(capsys, "render", sample_folder, "-c", "0", "--pose", once.id, "--time", d / 2,
                         "--size", "32x32", "--supersample", "1", "-o", tmp_path / "s.png", "--json")
    assert code == 0 and json.loads(out)["time_used"] == pytest.approx(d / 2) and "note" not in err
