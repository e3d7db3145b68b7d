"""Issue 15, command line: every numeric option checked at parse time (hypothesis over
finite, inf, NaN, zero, negative, huge), conflicting options refused, one-line errors,
nothing usable -> non-zero, output folders only after the inputs, a stray-worker check."""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import List, Tuple

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from meteor_anim.cli.main import main
from meteor_anim.cli.registry import build_parser

ROOT = Path(__file__).resolve().parents[2]


def _numeric_options() -> List[Tuple[str, str, argparse.Action]]:
    """(command, option, action) of every option whose type is a number check."""
    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for name, sp in sub.choices.items():
        for a in sp._actions:
            if a.option_strings and a.type is not None and a.type not in (Path, str) and a.choices is None:
                tn = getattr(a.type, "__name__", "")
                if tn.endswith("_in_range") or tn in ("_fps",):
                    out.append((name, a.option_strings[-1], a))
    return out


NUMERIC = _numeric_options()

#: a valid command line per command into which one option is put (options checked at parse)
BASE = {
    "sample": ["sample", "F", "-c", "0", "--pose", "0"],
    "poses": ["poses", "F", "-c", "0"],
    "export": ["export", "F", "--all", "-o", "O"],
    "view": ["view", "F"],
    "render": ["render", "F", "-c", "0", "-o", "O/x.gif"],
    "import-anim": ["import-anim", "a.bnc", "b.bvh", "-o", "O/x.amb"],
    "import-mesh": ["import-mesh", "a.bnc", "b.glb", "-o", "O/x.skc"],
    "edit-pose": ["edit-pose", "F.pos", "--pose", "0", "--set", "start=1"],
    "simulate": ["simulate", "F", "-c", "0", "--script", "s.json"],
    "edit-pose": ["edit-pose", "F.pos", "--set", "link=1"],      # --set is required
}


def test_every_numeric_option_uses_the_shared_check() -> None:
    """No command parses a number with a bare int/float (a NaN or -1 would get through)."""
    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    bare = [(name, a.option_strings) for name, sp in sub.choices.items() for a in sp._actions
            if a.option_strings and a.type in (int, float) and a.choices is None]
    assert not bare, bare
    assert {c for c, _, _ in NUMERIC} >= {"sample", "export", "render", "import-anim"}


def _without_rivals(argv: List[str], command: str, action: argparse.Action) -> List[str]:
    """``argv`` without the options that share a mutually exclusive group with ``action``."""
    p = build_parser()
    sp = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    rivals = {o: r for g in sp._mutually_exclusive_groups if action.dest in {x.dest for x in g._group_actions}
              for r in g._group_actions if r.dest != action.dest for o in r.option_strings}
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in rivals:
            skip = rivals[a].nargs != 0
            continue
        out.append(a)
    return out


_VALUES = st.one_of(
    st.sampled_from(["nan", "NaN", "inf", "-inf", "0", "-0", "-1", "1e308", "1e400", "-1e400",
                     "99999999999999999999", "9" * 5000, "1_0", "0x10", "", " ", "1e", "abc", "\x00"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(1 << 70), max_value=1 << 70).map(str),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=st.sampled_from(NUMERIC), value=_VALUES)
def test_numeric_options_exit_2_with_one_line_or_parse(case, value: str) -> None:
    """Parsing alone (no files are read): a bad value is exit 2 with one short line naming
    the option and the range; a value that parses is finite and within the range."""
    import contextlib
    import io
    command, option, action = case
    argv = _without_rivals(list(BASE.get(command, [command, "F"])), command, action) + [f"{option}={value}"]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as e:
            assert e.code == 2
            text = err.getvalue()
            assert text.count("\n") == 1 and len(text) < 400, text
            assert option in text and ("in " in text or "greater than" in text), text
            return
    v = getattr(args, action.dest)
    assert isinstance(v, (int, float)) and v == v and abs(v) != float("inf")


@pytest.mark.parametrize("argv,msg", [
    (["sample", "F", "-c", "0", "--rest", "--time", "1"], "--time needs --pose"),
    (["sample", "F", "-c", "0", "--pose", "0", "--source", "0"], "--source needs --frame"),
    (["sample", "F", "-c", "0", "--rest", "--scale", "2"], "--scale needs --space=gltf or --space=unity"),
    (["render", "F", "-c", "0", "--rest", "--time", "1", "-o", "x.png"], "--time needs --pose"),
    (["render", "F", "-c", "0", "--pose", "1", "--sheet", "4", "--time", "1", "-o", "x.png"],
     "--time cannot be used with --sheet"),
    (["render", "F", "-c", "0", "--pose", "1", "--time", "1", "-o", "x.gif"], "--time is for a still"),
    (["render", "F", "-c", "0", "--pose", "1", "--columns", "2", "-o", "x.png"], "--columns needs --sheet"),
    (["render", "F", "-c", "0", "--pose", "1", "--fps", "10", "-o", "x.png"], "--fps needs --pose and a .gif"),
    (["render", "F", "-c", "0", "--sheet", "2", "-o", "x.png"], "--sheet needs --pose"),
    (["export", "F", "-c", "0", "--jobs", "2", "-o", "O"], "--jobs needs --all"),
])
def test_conflicting_options_are_an_error(argv, msg: str, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1, err


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_scale_and_yaw_are_checked(value: str, capsys) -> None:
    for argv in (["sample", "F", "-c", "0", "--rest", "--space", "gltf", "--scale", value],
                 ["render", "F", "-c", "0", "--yaw", value if value in ("nan", "inf") else "361", "-o", "x.png"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("out", ["x.jpg", "x.gif.txt", "x"])
def test_render_output_extension_is_checked(out: str, capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["render", "F", "-c", "0", "-o", out])
    assert e.value.code == 2 and "extension" in capsys.readouterr().err


# ------------------------------------------------------------------------- messages

def test_binary_junk_bnc_gives_a_short_line(tmp_path: Path, capsys) -> None:
    p = tmp_path / "junk.bnc"
    p.write_bytes(bytes(range(1, 256)) * 80)              # ~20 KB, one "line" per \n
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) < 300 + len(str(p)) and str(p) in err, err


def test_unknown_extension_names_the_file(tmp_path: Path, capsys) -> None:
    p = tmp_path / "notes.txt"
    p.write_text("hello")
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr().err
    assert str(p) in err and "<bytes>" not in err


# ------------------------------------------------------------------------- nothing usable

def test_info_on_an_empty_folder_fails(tmp_path: Path, capsys) -> None:
    (tmp_path / "e").mkdir()
    assert main(["info", str(tmp_path / "e")]) == 2
    assert "no game files found" in capsys.readouterr().err


def test_info_on_a_broken_folder_fails(tmp_path: Path, capsys) -> None:
    d = tmp_path / "b"
    d.mkdir()
    (d / "P0.bnc").write_bytes(b"\x00garbage")
    (d / "P0.pos").write_bytes(b"")
    assert main(["info", str(d)]) == 2
    assert "could be loaded" in capsys.readouterr().err


def test_empty_pos_is_said_and_a_bvh_of_nothing_fails(sample_folder: Path, tmp_path: Path, capsys) -> None:
    d = tmp_path / "g"
    shutil.copytree(sample_folder, d)
    (d / "P0.pos").write_bytes(b"")
    assert main(["export", str(d), "-c", "0", "-o", str(tmp_path / "o")]) == 0     # the mesh is still usable
    err = capsys.readouterr().err
    assert "P0.pos: holds no poses" in err
    assert main(["export", str(d), "-c", "0", "--format", "bvh", "-o", str(tmp_path / "b")]) == 2
    assert "nothing can be exported" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()            # no folder made for a failed export


# ------------------------------------------------------------------------- output folders

def test_export_makes_no_folder_for_bad_input(tmp_path: Path, capsys) -> None:
    d = tmp_path / "g"
    d.mkdir()
    (d / "P0.bnc").write_bytes(b"junk")
    assert main(["export", str(d), "-c", "0", "-o", str(tmp_path / "new" / "out")]) != 0
    assert not (tmp_path / "new").exists()


def test_unwritable_output_fails_before_any_work(sample_folder: Path, tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    t0 = time.perf_counter()
    assert main(["export", str(sample_folder), "--all", "-o", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert "not a folder" in err and err.count("error") == 1
    assert time.perf_counter() - t0 < 30
    assert main(["render", str(sample_folder), "-c", "0", "--size", "32", "-o", str(blocker / "x.png")]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_render_creates_its_folder_like_export(sample_folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "new" / "dir" / "x.png"
    assert main(["render", str(sample_folder), "-c", "0", "--size", "32", "--supersample", "1", "-o", str(out)]) == 0
    assert out.is_file() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------------------- stray workers

_PARENT = textwrap.dedent("""
    import sys
    from meteor_anim.outputs.batch import export_folder
    from meteor_anim.outputs.options import ExportOptions
    print("started", flush=True)
    export_folder(sys.argv[1], sys.argv[2], ExportOptions(force=True), jobs=2)
""")


def _group_alive(pgid: int) -> List[int]:
    pids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat", "rb") as f:
                    fields = f.read().rsplit(b")", 1)[1].split()
                if int(fields[2]) == pgid and fields[0] != b"Z":
                    pids.append(int(d))
            except (OSError, IndexError, ValueError):
                pass
    return pids


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_exit_when_the_parent_dies(sample_folder: Path, tmp_path: Path, sig: int) -> None:
    d = tmp_path / "g"
    shutil.copytree(sample_folder, d)
    for n in range(1, 8):                        # 8 characters keep two workers busy
        for src in ("P0.bnc", "p0.skc", "p0.amb", "P0.pos"):
            shutil.copy(d / src, d / src.replace("0", str(n)))
    proc = subprocess.Popen([sys.executable, "-c", _PARENT, str(d), str(tmp_path / "out")],
                            stdout=subprocess.PIPE, start_new_session=True,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == b"started"
        deadline = time.monotonic() + 60
        while len(_group_alive(proc.pid)) < 3 and time.monotonic() < deadline:   # parent + 2 workers
            time.sleep(0.05)
        assert len(_group_alive(proc.pid)) >= 3, "the workers did not start"
        os.kill(proc.pid, sig)
        proc.wait(10)
        deadline = time.monotonic() + 10
        while _group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = _group_alive(proc.pid)
        assert not left, f"workers still alive 10 s after the parent died: {left}"
    finally:
        for pid in _group_alive(proc.pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        proc.kill()
        proc.wait()
