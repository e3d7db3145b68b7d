"""MP4 encodes that fail (issue 27): ffmpeg's status, its output's index and the program
itself are checked before anything replaces a good file; a killed encode leaves no folder.

A full temporary folder is simulated by a fake ffmpeg (a small script named by
``IMAGEIO_FFMPEG_EXE``) that reads the frames and then does what ffmpeg did on a full
disk: writes 8 KB of a movie with no ``moov`` index and says "No space left on device".
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from meteor_anim.cli.main import main
from meteor_anim.errors import OutputError
from meteor_anim.outputs.movie import encode

RENDER = ["-c", "0", "--pose", "0", "--frames", "3", "--size", "32", "--supersample", "1", "--no-texture"]


def _fake(tmp_path: Path, body: str, name: str = "ffmpeg") -> Path:
    exe = tmp_path / name
    exe.write_text(f"#!{sys.executable}\nimport sys, time\nargs = sys.argv[1:]\nout = args[-1]\n{body}\n")
    exe.chmod(0o755)
    return exe


FULL_DISK_STATUS_1 = """
sys.stdin.buffer.read()
open(out, "wb").write(b"\\x00\\x00\\x00\\x20ftypisom" + b"\\x00" * 20 + b"\\x00\\x00\\x1f\\xe0mdat" + b"\\x01" * 8152)
sys.stderr.write("[out#0/mp4] Error writing trailer: No space left on device\\n")
sys.exit(1)
"""
FULL_DISK_STATUS_0 = FULL_DISK_STATUS_1.replace("sys.exit(1)", "sys.exit(0)")
GONE_AT_ONCE = """
sys.stderr.write("Unknown encoder 'libx264'\\n")
sys.exit(1)
"""


def _good_movie(path: Path) -> bytes:
    data = encode([np.full((32, 32, 3), 40 * i, np.uint8) for i in range(3)], "mp4", 30)
    path.write_bytes(data)
    return data


@pytest.mark.parametrize("script", [FULL_DISK_STATUS_1, FULL_DISK_STATUS_0, GONE_AT_ONCE],
                         ids=["status-1", "status-0-no-moov", "exits-before-reading"])
def test_failed_encode_keeps_the_good_file(script: str, sample_folder: Path, tmp_path: Path, monkeypatch,
                                          capsys) -> None:
    out = tmp_path / "walk.mp4"
    good = _good_movie(out)
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(_fake(tmp_path, script)))
    code = main(["render", str(sample_folder), *RENDER, "-o", str(out), "--force"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert ("No space left on device" in err) or ("Unknown encoder" in err) or ("no moov box" in err), err
    assert out.read_bytes() == good
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".walk")] == []


def test_missing_ffmpeg_program_is_one_line(sample_folder: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no-such-ffmpeg"))
    out = tmp_path / "x.mp4"
    assert main(["render", str(sample_folder), *RENDER, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "IMAGEIO_FFMPEG_EXE" in err and "no such program" in err and err.count("\n") == 1
    assert not out.exists()


def test_mp4_index_check() -> None:
    from meteor_anim.outputs.movie import mp4_index_problem
    good = encode([np.zeros((16, 16, 3), np.uint8)] * 2, "mp4", 10)
    assert mp4_index_problem(good) is None
    assert "moov" in mp4_index_problem(good.replace(b"moov", b"free"))
    assert mp4_index_problem(good[:-5]) is not None               # cut short
    assert mp4_index_problem(b"\x00\x00\x00\x08ftyp") is not None
    assert mp4_index_problem(b"\x00\x00\x00\x09ftyp") is not None        # claims more than is there


def test_encode_error_is_an_output_error(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(_fake(tmp_path, FULL_DISK_STATUS_1)))
    with pytest.raises(OutputError, match="No space left on device"):
        encode([np.zeros((16, 16, 3), np.uint8)] * 2, "mp4", 10)


def test_killed_encode_leaves_no_temporary_folder(sample_folder: Path, tmp_path: Path) -> None:
    """SIGTERM during the encode: the command unwinds (ffmpeg killed, the temporary folder
    removed), exits 143 and leaves no output."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    hang = _fake(tmp_path, "sys.stdin.buffer.read()\nopen(out + '.started', 'wb').close()\ntime.sleep(60)")
    env = dict(os.environ, IMAGEIO_FFMPEG_EXE=str(hang), TMPDIR=str(tmp))
    out = tmp_path / "x.mp4"
    proc = subprocess.Popen([sys.executable, "-m", "meteor_anim", "render", str(sample_folder), *RENDER, "-q",
                             "-o", str(out)], env=env, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not list(tmp.glob("meteor-anim-mp4-*/out.mp4.started")):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert b"Traceback" not in err
    assert list(tmp.iterdir()) == [] and not out.exists()
