"""Issue 15, model level: non-finite .amb values refused wherever frames are used, a
truncated .amb under a loaded character (no SIGBUS), End 2147483647 through the CLI."""
from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import textwrap
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from meteor_anim import formats
from meteor_anim.errors import FormatError
from meteor_anim.formats import amb
from meteor_anim.formats import pos as posfmt
from meteor_anim.model import load_character

ROOT = Path(__file__).resolve().parents[2]


def _copy(sample_folder: Path, dest: Path) -> Path:
    shutil.copytree(sample_folder, dest)
    return dest


def _poison(path: Path, record: int, value: float, field: str = "root_position") -> None:
    a = formats.read(path)
    rec = a.records.copy()
    if field == "root_position":
        rec["root_position"][record, 0] = value
    else:
        rec["dummies"]["position"][record, 0, 1] = value
    formats.write(amb.AmbFile(a.num_bones, a.num_dummies, a.fps, rec), path)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), 1e30])
def test_nonfinite_amb_frame_refused_in_clip_and_sample(sample_folder: Path, tmp_path: Path, value: float) -> None:
    folder = _copy(sample_folder, tmp_path / "g")
    _poison(folder / "p0.amb", 3, value)
    ch = load_character(folder, 0)
    with pytest.raises(FormatError, match=r"p0\.amb @ byte \d+: record 3 \(frame 3\) field root_position\.x"):
        ch.clip(0)                     # pose 0 plays frames 1..61 of p0.amb
    from meteor_anim.play.character import sample_world
    with pytest.raises(FormatError, match="record 3"):
        sample_world(ch, frame=3, source=1)
    rot, pos = sample_world(ch, frame=5, source=1)        # other records still play
    assert np.isfinite(rot).all() and np.isfinite(pos).all()
    assert np.isfinite(ch.clip(1).translations).all()      # a pose from character.amb


@pytest.mark.parametrize("argv", [
    ["sample", "{f}", "-c", "0", "--frame", "4", "--json"],
    ["sample", "{f}", "-c", "0", "--pose", "0", "--time", "0.1", "--json"],
    ["render", "{f}", "-c", "0", "--pose", "0", "--time", "0.1", "--size", "64", "-o", "{o}/r.png"],
    ["export", "{f}", "-c", "0", "-o", "{o}/out", "-q"],
    ["export", "{f}", "-c", "0", "--format", "bvh", "-o", "{o}/bvh", "-q"],
])
def test_nonfinite_amb_cli_exit_2_and_no_output(sample_folder: Path, tmp_path: Path, capsys, argv) -> None:
    from meteor_anim.cli.main import main
    folder = _copy(sample_folder, tmp_path / "g")
    _poison(folder / "p0.amb", 4, float("nan"), field="dummy")
    args = [a.format(f=folder, o=tmp_path) for a in argv]
    assert main(args) == 2
    cap = capsys.readouterr()
    lines = [ln for ln in cap.err.splitlines() if "error" in ln]
    assert len(lines) == 1 and "p0.amb @ byte" in lines[0] and "dummies[0].position.y" in lines[0], cap.err
    assert "nan" not in cap.out.lower()
    for out in tmp_path.rglob("*"):
        if out.is_file() and out.parent.name in ("out", "bvh") or out.name == "r.png":
            pytest.fail(f"an output was written: {out}")


_TRUNCATE = textwrap.dedent("""
    import os, sys
    from meteor_anim.model import load_character
    folder = sys.argv[1]
    ch = load_character(folder, 0)
    for name in ("p0.amb", "character.amb"):
        with open(os.path.join(folder, name), "r+b") as f:
            f.truncate(100)
    clips = [ch.clip(p.id) for p in ch.playable_poses()]
    print(len(clips), sum(c.num_keys for c in clips))
""")


def test_truncated_amb_under_a_loaded_character_is_not_sigbus(sample_folder: Path, tmp_path: Path) -> None:
    """The frames are a copy: truncating the files after loading changes nothing (a memory
    map would kill the process with SIGBUS on the first clip)."""
    folder = _copy(sample_folder, tmp_path / "g")
    r = subprocess.run([sys.executable, "-c", _TRUNCATE, str(folder)], capture_output=True, text=True,
                       timeout=120, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert r.returncode != -signal.SIGBUS, "killed by SIGBUS"
    assert r.returncode == 0, r.stderr
    n, keys = map(int, r.stdout.split())
    assert n == 13 and keys > 300
    # and reading the truncated files afresh is a FormatError naming the size
    with pytest.raises(FormatError, match="shorter than|expected .* bytes"):
        load_character(folder, 0)


def test_open_mmap_of_a_truncated_file_is_refused_at_open(tmp_path: Path, sample_folder: Path) -> None:
    p = tmp_path / "p0.amb"
    data = (sample_folder / "p0.amb").read_bytes()
    p.write_bytes(data[:len(data) - 10])
    with pytest.raises(FormatError, match="expected"):
        amb.open_mmap(p)


def test_huge_end_through_the_cli_costs_nothing(sample_folder: Path, tmp_path: Path, capsys) -> None:
    """Item 1 (the clock's frame-count bound) end to end: `poses`, `export` and `sample`
    with a pose of End 2147483647 in bounded memory; the pose is reported unplayable."""
    from meteor_anim.cli.main import main
    folder = _copy(sample_folder, tmp_path / "g")
    pp = folder / "P0.pos"
    pf = posfmt.parse(pp.read_bytes(), pp)
    pf.get(0).end = 2147483647
    pp.write_bytes(posfmt.serialize(pf))
    tracemalloc.start()
    try:
        assert main(["poses", str(folder), "-c", "0", "--json"]) == 0
        rows = json.loads(capsys.readouterr().out)
        assert [r["playable"] for r in rows if r["id"] == 0] == [False]
        assert main(["sample", str(folder), "-c", "0", "--pose", "0", "--json"]) == 2
        assert "not playable" in capsys.readouterr().err
        assert main(["export", str(folder), "-c", "0", "--poses", "0,1", "-o", str(tmp_path / "o"), "-q"]) == 0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 256 << 20
