"""The command line, third hardening pass (issue 27): outputs written together, empty
folders, the right file blamed, non-UTF-8 stdout, --scale, and MemoryError /
RecursionError as one line."""
from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from meteor_anim import _atomic
from meteor_anim.cli.main import main


def _script(tmp_path: Path, seconds: float = 0.5) -> Path:
    p = tmp_path / "walk.json"
    p.write_text(json.dumps({"dt": 1 / 30, "duration": seconds, "commands": [{"t": 0, "move": "forward"}]}))
    return p


def _full_disk_on_fsync(monkeypatch, after: int) -> None:
    """ENOSPC from the fsync after ``after`` good ones (what a nearly full disk does)."""
    real, calls = os.fsync, [0]

    def fsync(fd: int) -> None:
        calls[0] += 1
        if calls[0] > after:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)
    monkeypatch.setattr(_atomic.os, "fsync", fsync)


def test_simulate_csv_and_plot_are_written_all_or_nothing(sample_folder: Path, tmp_path: Path, monkeypatch,
                                                          capsys) -> None:
    """``--csv --plot --force`` on a nearly full disk left a new CSV beside the old plot."""
    csv, png = tmp_path / "t.csv", tmp_path / "t.png"
    csv.write_bytes(b"old csv\n")
    png.write_bytes(b"old png")
    _full_disk_on_fsync(monkeypatch, after=1)          # the CSV's temporary fits, the plot's does not
    code = main(["simulate", str(sample_folder), "-c", "0", "--script", str(_script(tmp_path)), "--csv", str(csv),
                 "--plot", str(png), "--force"])
    err = capsys.readouterr().err
    assert code == 2 and "No space left on device" in err and err.count("\n") == 1
    assert csv.read_bytes() == b"old csv\n" and png.read_bytes() == b"old png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.png", "walk.json"]


def test_csv_and_plot_on_one_path_refused_before_work(tmp_path: Path, capsys) -> None:
    """Was: the CSV written, then the plot failing.  Refused before the script or the game
    folder is even read (the folder given does not exist)."""
    same = tmp_path / "out.dat"
    code = main(["simulate", str(tmp_path / "no-game"), "-c", "0", "--script", str(tmp_path / "none.json"),
                 "--csv", str(same), "--plot", str(tmp_path / "." / "out.dat")])
    err = capsys.readouterr().err
    assert code == 2 and "--csv and --plot name the same file" in err
    assert not same.exists()


def test_failed_demo_leaves_no_empty_folder(tmp_path: Path, capsys) -> None:
    game = tmp_path / "not-a-game"
    game.mkdir()
    out = tmp_path / "deep" / "demo-out"
    assert main(["demo", str(game), "--out", str(out)]) == 2
    capsys.readouterr()
    assert not out.exists() and not out.parent.exists()


def test_bvh_export_on_a_full_disk_leaves_no_empty_folder(sample_folder: Path, tmp_path: Path, monkeypatch,
                                                          capsys) -> None:
    out = tmp_path / "new" / "bvh"
    _full_disk_on_fsync(monkeypatch, after=0)
    code = main(["export", str(sample_folder), "-c", "0", "--format", "bvh", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "No space left on device" in err, err
    assert not out.exists() and not out.parent.exists()


def test_failed_mp4_into_a_new_folder_leaves_none(sample_folder: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "missing-ffmpeg"))
    out = tmp_path / "movies" / "x.mp4"
    assert main(["render", str(sample_folder), "-c", "0", "--pose", "0", "--frames", "2", "--size", "32",
                 "--supersample", "1", "-o", str(out)]) == 2
    capsys.readouterr()
    assert not out.parent.exists()


def test_a_long_name_is_blamed_not_the_users_table(p0_bnc_export: dict, tmp_path: Path, capsys) -> None:
    """A 70,000-character --name was refused by the read-back check "at line 18252" of the
    user's existing table."""
    table = tmp_path / "P0.pos"
    table.write_bytes(p0_bnc_export["pos"].read_bytes())
    before = table.read_bytes()
    code = main(["import-anim", str(p0_bnc_export["bnc"]), str(p0_bnc_export["bvh"]), "-o", str(tmp_path / "n.amb"),
                 "--pos", str(table), "--force", "--name", "a" * 70_000])
    err = capsys.readouterr().err
    assert code == 2 and "pose name" in err and "at most 255" in err and "P0.pos" not in err, err
    assert len(err) < 400 and table.read_bytes() == before


@pytest.fixture
def p0_bnc_export(sample_folder: Path, tmp_path: Path) -> dict:
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_character
    out = tmp_path / "exp"
    bvh = export_character(sample_folder, 0, out, ExportOptions(format="bvh", poses=[0])).paths[0]
    return {"bnc": sample_folder / "P0.bnc", "pos": sample_folder / "P0.pos", "bvh": Path(bvh)}


@pytest.mark.parametrize("encoding", ["cp1252", "ascii"])
def test_non_utf8_stdout_is_no_traceback(sample_folder: Path, encoding: str) -> None:
    """``poses P0.pos`` into a Windows redirect (cp1252) raised UnicodeEncodeError."""
    env = dict(os.environ, PYTHONIOENCODING=encoding)
    for extra in ([], ["--json"]):
        r = subprocess.run([sys.executable, "-m", "meteor_anim", "poses", str(sample_folder / "P0.pos"), *extra],
                           capture_output=True, env=env, timeout=120)
        assert r.returncode == 0, r.stderr.decode(errors="replace")[-500:]
        assert b"Traceback" not in r.stderr
        text = r.stdout.decode(encoding)
        if extra:
            rows = json.loads(text)
            names = [p["name"] for p in (rows["poses"] if isinstance(rows, dict) else rows)]
            assert "待機" in names                      # \\u escapes: the JSON keeps every name
        else:
            assert "\\u5f85\\u6a5f" in text                # the table escapes what it cannot encode


@pytest.mark.parametrize("value", ["1e-300", "1e-7", "2e6"])
def test_scale_has_a_sane_range(value: str, capsys) -> None:
    """``export --scale 1e-300`` wrote a GLB whose every position was 0."""
    with pytest.raises(SystemExit) as e:
        main(["export", "F", "-c", "0", "--scale", value, "-o", "O"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--scale" in err and "1e-06..1e+06" in err and err.count("\n") == 1


@pytest.mark.parametrize("error,said", [(MemoryError, "out of memory"), (RecursionError, "nested too deeply")])
def test_memory_and_recursion_errors_are_one_line(error, said: str, sample_folder: Path, monkeypatch,
                                                  capsys) -> None:
    import meteor_anim.cli.info as info

    def boom(*a, **k):
        raise error()
    monkeypatch.setattr(info, "folder_info", boom, raising=False)
    monkeypatch.setattr(info, "file_info", boom, raising=False)
    assert main(["info", str(sample_folder / "P0.pos")]) == 2
    err = capsys.readouterr().err
    assert said in err and err.count("\n") == 1 and "Traceback" not in err
