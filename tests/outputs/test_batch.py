"""`meteor-anim export` and the batch runner: pose lists, summaries, broken characters,
no clobbering, atomic writes, Ctrl-C."""
from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.cli.main import main
from meteor_anim.errors import OutputError
from meteor_anim.outputs import ExportOptions, parse_pose_list
from meteor_anim.outputs.batch import export_character, export_folder


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _glb_complete(p: Path) -> bool:
    data = p.read_bytes()
    return len(data) >= 12 and data[:4] == b"glTF" and struct.unpack_from("<I", data, 8)[0] == len(data)


def _copy_character(src_folder: Path, number: int, dst: Path, new: int) -> None:
    """Character ``number`` of a game folder re-written by our writers as ``new``."""
    from meteor_anim.model.folder import GameFolder
    cf = GameFolder(src_folder).character(number)
    for p in [cf.bnc, cf.pos, cf.amb, *cf.skc.values()]:
        if p is not None:
            name = p.name.lower().replace(f"p{number}", f"p{new}", 1)
            formats.write(formats.read(p), dst / name)


# ---------------------------------------------------------------------------------------
# pose lists
# ---------------------------------------------------------------------------------------
def test_parse_pose_list():
    assert parse_pose_list("0,3,10-20") == [0, 3] + list(range(10, 21))
    assert parse_pose_list(" 5 , 1-2,5,2 ") == [1, 2, 5]
    for bad in ("", ",", "a", "1-", "-3", "5-3", "1.5", "0-99999999"):
        with pytest.raises(ValueError):
            parse_pose_list(bad)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 600), st.integers(0, 20)), min_size=1, max_size=10))
def test_parse_pose_list_round_trip(items):
    text = ",".join(f"{a}-{a + d}" if d else str(a) for a, d in items)
    want = sorted({x for a, d in items for x in range(a, a + d + 1)})
    assert parse_pose_list(text) == want


# ---------------------------------------------------------------------------------------
# one character
# ---------------------------------------------------------------------------------------
def test_export_one_character(capsys, data_dir, tmp_path):
    code, out, err = run(capsys, "export", data_dir, "-c", "0", "-o", tmp_path / "out")
    assert code == 0, err
    p = tmp_path / "out" / "p0.glb"
    assert _glb_complete(p)
    assert out.startswith("p0: p0.glb") and "animations" in out and "1 exported, 0 failed" in out
    assert "\r" not in err and "it/s" not in err          # no progress bar when stderr is not a TTY
    assert "need character.amb" in err                     # the folder's notes as warnings


def test_export_json_summary_and_poses(capsys, data_dir, tmp_path):
    code, out, err = run(capsys, "export", data_dir, "-c", "0", "-o", tmp_path, "--poses", "0,20,9999",
                         "--json", "--format", "gltf")
    assert code == 0, err
    d = json.loads(out)
    r = d["results"][0]
    assert d["ok"] and r["animations"] == 2 and r["paths"][0].endswith("p0.gltf")
    assert any("9999" in w for w in r["warnings"])
    code, out, err = run(capsys, "export", data_dir, "-c", "0", "-o", tmp_path / "x", "--poses", "9999")
    assert code == 2 and "none of the requested poses" in err and len(err.strip().splitlines()) == 1


def test_export_bad_arguments(capsys, data_dir, tmp_path):
    for args in (["--poses", "3-1"], ["--scale", "-1"], ["--jobs", "0"], ["--format", "fbx"],
                 ["--root-motion", "fly"]):
        with pytest.raises(SystemExit) as e:
            main(["export", str(data_dir), "-c", "0", "-o", str(tmp_path)] + args)
        assert e.value.code == 2
    capsys.readouterr()
    code, out, err = run(capsys, "export", data_dir, "-c", "7", "-o", tmp_path)
    assert code == 2 and "character 7" in err and len(err.strip().splitlines()) == 1


def test_no_overwrite_without_force(capsys, data_dir, tmp_path):
    assert run(capsys, "export", data_dir, "-c", "0", "-o", tmp_path, "--poses", "0")[0] == 0
    p = tmp_path / "p0.glb"
    before = p.read_bytes()
    st0 = p.stat().st_mtime_ns
    code, out, err = run(capsys, "export", data_dir, "-c", "0", "-o", tmp_path)
    assert code == 2 and "exists" in err and "--force" in err and len(err.strip().splitlines()) == 1
    assert p.read_bytes() == before and p.stat().st_mtime_ns == st0
    code, out, err = run(capsys, "export", data_dir, "--all", "-o", tmp_path, "--jobs", "1")
    assert code == 2 and "exists" in err and p.read_bytes() == before
    assert run(capsys, "export", data_dir, "-c", "0", "-o", tmp_path, "--force")[0] == 0
    assert p.read_bytes() != before


def test_bvh_format_writes_two_files(capsys, data_dir, tmp_path):
    code, out, err = run(capsys, "export", data_dir, "-c", "1", "-o", tmp_path, "--format", "bvh")
    assert code == 0, err
    assert (tmp_path / "p1.bvh").read_text().startswith("HIERARCHY")
    side = json.loads((tmp_path / "p1.bvh.json").read_text(encoding="utf-8"))
    assert side["bvh"] == "p1.bvh" and side["clips"]
    code, _, err = run(capsys, "export", data_dir, "-c", "1", "-o", tmp_path, "--format", "bvh")
    assert code == 2 and "exists" in err


# ---------------------------------------------------------------------------------------
# atomic writes
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("exc", [OSError(28, "No space left on device"), KeyboardInterrupt()])
def test_failed_write_leaves_nothing(data_dir, tmp_path, monkeypatch, exc):
    import meteor_anim._atomic as atomic

    def boom(fd):
        raise exc
    monkeypatch.setattr(atomic.os, "fsync", boom)
    with pytest.raises((OutputError, KeyboardInterrupt)):
        export_character(data_dir, 0, tmp_path, ExportOptions(poses=[0]))
    assert list(tmp_path.iterdir()) == []


def test_failed_bvh_write_removes_its_sidecar(data_dir, tmp_path, monkeypatch):
    import errno
    import os
    real = os.fsync
    calls = [0]

    def fail_bvh(fd):   # the pair is written by _atomic.atomic_write_files: the .bvh (second) fails
        calls[0] += 1
        if calls[0] == 2:
            raise OSError(errno.ENOSPC, "simulated")
        return real(fd)
    monkeypatch.setattr(os, "fsync", fail_bvh)
    with pytest.raises(OutputError):
        export_character(data_dir, 0, tmp_path, ExportOptions(format="bvh", poses=[0]))
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------
# a whole folder
# ---------------------------------------------------------------------------------------
@pytest.fixture()
def broken_folder(data_dir, tmp_path):
    """P0 and P1 (own frames only), a p2 whose skeleton is garbage, a p3 with a pose table only."""
    from meteor_anim.synthetic import make_game_folder
    game = make_game_folder(data_dir, tmp_path / "game", shared_frames=None)
    (game / "P2.bnc").write_bytes(b"Bones: 2 Dummey: 0\nbone b\n{\n  parent NULL\n  pivot 1 2\n")
    (game / "p2.pos").write_bytes((game / "P0.pos").read_bytes())
    (game / "p3.pos").write_bytes((game / "P0.pos").read_bytes())
    return game


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_all_carries_on_past_broken_characters(capsys, broken_folder, tmp_path, jobs):
    out_dir = tmp_path / f"out{jobs}"
    code, out, err = run(capsys, "export", broken_folder, "--all", "-o", out_dir, "--jobs", jobs, "--poses", "0-40")
    assert code == 1
    assert _glb_complete(out_dir / "p0.glb") and _glb_complete(out_dir / "p1.glb")
    assert not (out_dir / "p2.glb").exists() and not (out_dir / "p3.glb").exists()
    lines = {ln.split(":")[0]: ln for ln in out.splitlines() if ln.startswith("p")}
    assert "FAILED" in lines["p2"] and "P2.bnc" in lines["p2"]
    assert "FAILED" in lines["p3"] and "skeleton" in lines["p3"]
    assert "2 exported, 2 failed (p2, p3)" in out
    errs = [ln for ln in err.splitlines() if "error" in ln]
    assert len(errs) == 1 and "p2:" in errs[0] and "p3:" in errs[0]
    assert not list(out_dir.glob(".*.tmp"))


def test_export_folder_api(broken_folder, tmp_path):
    res = export_folder(broken_folder, tmp_path, ExportOptions(poses=[0]), jobs=2)
    assert [r.number for r in res.results] == [0, 1, 2, 3]
    assert [r.number for r in res.failures] == [2, 3] and not res.ok
    assert all("\n" not in r.error for r in res.failures)
    d = res.to_dict()
    assert d["exported"] == [0, 1] and [f["number"] for f in d["failed"]] == [2, 3]


@pytest.fixture(scope="module")
def six_characters(synth_folder, tmp_path_factory):
    game = tmp_path_factory.mktemp("six")
    for new in range(6):
        _copy_character(synth_folder, new % 2, game, new)
    os.link(next(synth_folder.rglob("[Cc]haracter.amb")), game / "character.amb")
    return game


@pytest.mark.parametrize("target", ["command", "process group"])
def test_ctrl_c_leaves_only_complete_files(six_characters, tmp_path, target):
    """SIGINT while workers write (to the command alone, or to its whole process group as
    a terminal's Ctrl-C does): exit 130 soon, no temporary files, no worker left, every
    file present is complete."""
    game = six_characters
    out_dir = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "meteor_anim", "export", str(game), "--all", "-o", str(out_dir),
                             "--jobs", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if out_dir.exists() and (list(out_dir.glob("*.glb")) or list(out_dir.glob(".*.tmp"))):
            break
        time.sleep(0.05)
    time.sleep(0.2)
    if proc.poll() is None:
        if target == "command":
            proc.send_signal(signal.SIGINT)
        else:
            os.killpg(proc.pid, signal.SIGINT)
    t_int = time.monotonic()
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail("export did not stop after Ctrl-C")
    assert proc.returncode in (130, 0), err.decode()
    if proc.returncode == 130:
        assert b"interrupted" in err and b"Traceback" not in err, err.decode()
        assert time.monotonic() - t_int < 15
    try:   # no worker of that session is left
        os.killpg(proc.pid, 0)
        pytest.fail("worker processes survived the interrupt")
    except ProcessLookupError:
        pass
    time.sleep(0.2)
    assert not list(out_dir.glob(".*.tmp"))
    for p in out_dir.glob("*.glb"):
        assert _glb_complete(p), p
