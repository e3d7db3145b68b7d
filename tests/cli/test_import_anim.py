"""meteor-anim import-anim: the options of the issue, files written, errors in one line."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from meteor_anim import formats
from meteor_anim.cli.main import main

OPTIONS = ["-o", "--pos", "--pose-id", "--name", "--animation", "--append-to", "--bone-map", "--fps", "--force"]


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def p0_bvh(data_dir: Path, tmp_path_factory) -> Path:
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_character
    out = tmp_path_factory.mktemp("cli_import")
    return Path(export_character(data_dir, 0, out, ExportOptions(format="bvh", poses=[0, 140])).paths[0])


def test_help_lists_exactly_the_issue_options() -> None:
    r = subprocess.run([sys.executable, "-m", "meteor_anim", "import-anim", "--help"], capture_output=True,
                       text=True)
    assert r.returncode == 0
    usage = r.stdout.split("\n\n")[0]
    assert sorted(set(re.findall(r"\[(-[-\w]+)", usage)) | {"-o"}) == sorted(OPTIONS + ["-h"])
    assert "SKELETON.bnc ANIM" in usage and "-o OUT.amb" in usage


def test_import_writes_amb_and_pos(capsys, p0_bvh: Path, chars_dir: Path, tmp_path: Path) -> None:
    out, pos = tmp_path / "p0.amb", tmp_path / "P0.pos"
    code, stdout, err = run(capsys, "import-anim", chars_dir / "P0.bnc", p0_bvh, "-o", out, "--pos", pos,
                            "--animation", "140", "--pose-id", "600", "--name", "新招式", "--append-to",
                            chars_dir / "p0.amb")
    assert code == 0, err
    assert "frames 650..740" in stdout and "pose 600 #新招式" in stdout and "loop 671..714" in stdout
    amb, table = formats.read(out), formats.read(pos)
    assert amb.num_frames == 650 + 91
    p = table.get(600)
    assert p is not None and (p.source, p.start, p.end, p.loop_start, p.loop_end) == (1, 650, 740, 671, 714)
    # again without --force: refused, nothing changed
    before = out.read_bytes()
    code, _, err = run(capsys, "import-anim", chars_dir / "P0.bnc", p0_bvh, "-o", out)
    assert code == 2 and err.count("\n") == 1 and "exists" in err and out.read_bytes() == before


@pytest.mark.parametrize("argv, words", [
    (["--animation", "nope"], "no clip named 'nope'"),
    (["--bone-map", "MISSING.json"], "MISSING.json: file not found"),
    (["--fps", "25", "--append-to", "AMB"], "differs"),
])
def test_errors_one_line_exit_2_nothing_written(capsys, argv, words, p0_bvh, chars_dir, tmp_path) -> None:
    argv = [str(chars_dir / "p0.amb") if a == "AMB" else str(tmp_path / a) if a.endswith(".json") else a
            for a in argv]
    code, out, err = run(capsys, "import-anim", chars_dir / "P0.bnc", p0_bvh, "-o", tmp_path / "x.amb",
                         "--pos", tmp_path / "x.pos", *argv)
    assert code == 2 and out == "" and err.count("\n") == 1 and words in err, err
    assert "Traceback" not in err and not list(tmp_path.iterdir())


@pytest.mark.parametrize("opt, value", [("--fps", "0"), ("--fps", "1001"), ("--fps", "nan"), ("--pose-id", "-1"),
                                        ("--pose-id", "2147483648")])
def test_numbers_checked_at_parse_time(capsys, opt, value, tmp_path) -> None:
    with pytest.raises(SystemExit) as e:
        main(["import-anim", "a.bnc", "b.bvh", "-o", str(tmp_path / "x.amb"), opt, value])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert opt in err and ("1..1000" in err or "0..2147483647" in err or "whole number" in err)


@pytest.mark.parametrize("case, words", [("no-common", "no joint matches"), ("too-long", "at most 600 s"),
                                         ("nan", "unexpected character 'n'"), ("no-folder", "does not exist")])
def test_issue_errors_from_the_command_line(capsys, case, words, chars_dir, tmp_path) -> None:
    """The errors of the issue: one line on stderr, exit 2, no file written."""
    import json as _json
    from tests.inputs.test_import import BONE_MAP, OTHER_RIG
    anim = tmp_path / "a.bvh"
    argv = ["--bone-map", tmp_path / "map.json"]
    (tmp_path / "map.json").write_text(_json.dumps(BONE_MAP))
    out = tmp_path / "x.amb"
    if case == "no-common":
        anim.write_text(OTHER_RIG)
        argv = []
    elif case == "too-long":
        anim.write_text(OTHER_RIG.replace("Frame Time: 0.0333333", "Frame Time: 1.0").replace(
            "Frames: 3", "Frames: 700") + "\n".join(["0 0.9 0" + " 0" * 18] * 697) + "\n")
    elif case == "nan":
        anim.write_text(OTHER_RIG.replace("0.5 0.95 0.0 0 0 0", "0.5 nan 0.0 0 0 0"))
    else:
        anim.write_text(OTHER_RIG)
        out = tmp_path / "missing" / "x.amb"
    code, stdout, err = run(capsys, "import-anim", chars_dir / "P0.bnc", anim, "-o", out, "--pos",
                            tmp_path / "x.pos", *argv)
    assert code == 2 and stdout == "" and err.count("\n") == 1 and words in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bvh", "map.json"]


def test_a_failed_pos_write_puts_the_amb_back(chars_dir, tmp_path, monkeypatch) -> None:
    """--force over an existing .amb, then the .pos cannot be written: the .amb is as before."""
    from meteor_anim.errors import OutputError
    from meteor_anim.inputs import import_files
    from tests.inputs.test_import import BONE_MAP, OTHER_RIG
    anim = tmp_path / "a.bvh"
    anim.write_text(OTHER_RIG)
    out = tmp_path / "x.amb"
    out.write_bytes(b"old bytes")
    import errno
    import os
    real = os.fsync
    calls = [0]

    def failing(fd):    # the pair goes through _atomic.atomic_write_files: the .pos (second) fails
        calls[0] += 1
        if calls[0] == 2:
            raise OSError(errno.ENOSPC, "disk full (planted)")
        return real(fd)
    monkeypatch.setattr(os, "fsync", failing)
    with pytest.raises(OutputError, match="planted"):
        import_files(chars_dir / "P0.bnc", anim, out, pos=tmp_path / "x.pos", bone_map=BONE_MAP, force=True)
    assert out.read_bytes() == b"old bytes" and not (tmp_path / "x.pos").exists()
