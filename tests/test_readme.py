"""The README starts a newcomer: a GIF of the sample character at the top and the two
commands for a fresh machine, the second being the one CI runs."""
from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from typing import List

import pytest

from tests.conftest import clean_checkout, fresh_venv

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

INSTALL_AND_DEMO = "python -m pip install . && meteor-anim demo"
INSTALL_AND_TEST = "python -m pip install -e '.[test]' && python -m pytest -q"


def test_the_top_image_is_an_animated_gif_of_the_sample():
    first = re.search(r'<img src="([^"]+)"|!\[[^\]]*\]\(([^)]+)\)', README)
    assert first is not None and README.index(first.group(0)) < README.index("## ")
    path = ROOT / (first.group(1) or first.group(2))
    from PIL import Image
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames > 1
    assert "sample" in path.name           # rendered from the generated sample (tools/readme_gif.py)


def test_the_two_fresh_machine_commands():
    block = README[README.index("## Try it on a fresh machine"):]
    block = block[:block.index("\n## ", 3)]
    lines = [ln.strip() for ln in re.search(r"```bash\n(.*?)```", block, re.S).group(1).splitlines() if ln.strip()]
    assert lines == [INSTALL_AND_DEMO, INSTALL_AND_TEST]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "python -m pip install -q -e '.[test]'" in ci and "\npython -m pytest -q\n" in ci
    assert "skip" in block                 # says that tests needing game files skip without them


def test_every_command_has_an_example():
    from meteor_anim.cli.registry import build_parser as _parser
    sub = next(a for a in _parser()._actions if a.dest == "command")
    for name in sub.choices:
        assert f"meteor-anim {name} " in README, name


def _fresh_machine_commands() -> List[List[str]]:
    block = README[README.index("## Try it on a fresh machine"):]
    code = re.search(r"```bash\n(.*?)```", block, re.S)
    assert code is not None
    return [shlex.split(part) for line in code.group(1).splitlines() if line.strip()
            for part in line.split("&&")]


def _offline(cmd: List[str], py: Path, venv: Path) -> List[str]:
    """One README command as run in the fresh venv, without the network: ``pip install``
    from this environment's wheels (``--no-index``, the dependencies already on the path),
    ``meteor-anim`` from the venv's scripts; ``pytest`` is left out (CI runs it)."""
    if cmd[:4] == ["python", "-m", "pip", "install"]:
        return [sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-index", "--no-deps",
                "--no-build-isolation", *cmd[4:]]
    if cmd[0] == "meteor-anim":
        return [str(venv / "bin" / "meteor-anim"), *cmd[1:]]
    assert cmd[:3] == ["python", "-m", "pytest"], cmd
    return []


def _strays(venv: Path) -> List[str]:
    """Files under the venv's ``site-packages/meteor_anim`` that no installed RECORD lists
    (what an uninstall leaves behind)."""
    site = next((venv / "lib").glob("python*/site-packages"))
    pkg = site / "meteor_anim"
    if not pkg.exists():
        return []
    owned = set()
    for record in site.glob("meteor_anim-*.dist-info/RECORD"):
        for row in record.read_text(encoding="utf-8").splitlines():
            owned.add((site / row.split(",")[0]).resolve())
    return sorted(str(p.relative_to(site)) for p in pkg.rglob("*") if p.is_file() and p.resolve() not in owned)


def test_the_fresh_machine_commands_in_order_then_back(tmp_path: Path) -> None:
    """Issue 26: the two commands as the README writes them, on a clean clone in a new venv
    (offline), then ``meteor-anim --help`` and an example from a folder outside the clone;
    then the first install again (the other order: editable, then plain) and the demo from
    outside.  The numba cache goes to the per-user cache folder (XDG_CACHE_HOME here), so
    switching installs leaves no stray ``site-packages/meteor_anim`` behind."""
    (install_demo, demo, install_test, pytest_cmd) = _fresh_machine_commands()
    src = clean_checkout(tmp_path / "clone")
    venv = tmp_path / "venv"
    py = fresh_venv(venv)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "METEOR_DATA", "METEOR_REQUIRE_DATA", "NUMBA_CACHE_DIR", "METEOR_ANIM_CACHE_DIR")}
    env.update(XDG_CACHE_HOME=str(tmp_path / "cache"), http_proxy="http://127.0.0.1:9",
               https_proxy="http://127.0.0.1:9", NO_PROXY="127.0.0.1,localhost", PYTHONDONTWRITEBYTECODE="")
    outside = tmp_path / "elsewhere"
    outside.mkdir()

    def run(cmd: List[str], cwd: Path) -> subprocess.CompletedProcess:
        r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, (cmd, r.stdout[-2000:], r.stderr[-3000:])
        return r

    def where() -> str:
        return run([str(py), "-c", "import meteor_anim.outputs.options as m; print(m.__file__)"], outside).stdout

    # 1. python -m pip install . && meteor-anim demo  (from the cloned folder)
    run(_offline(install_demo, py, venv), src)
    r = run(_offline(demo, py, venv), src)
    assert (src / "meteor-demo" / "p0.glb").is_file() and "done" in r.stdout
    assert where().startswith(str(venv))
    assert not _strays(venv)                                   # the kernels' cache is elsewhere:
    assert list((tmp_path / "cache" / "meteor-anim" / "numba").glob("*/*.nbi"))
    # 2. python -m pip install -e '.[test]'  (pytest itself is what CI runs)
    run(_offline(install_test, py, venv), src)
    assert pytest_cmd[:3] == ["python", "-m", "pytest"] and not _offline(pytest_cmd, py, venv)
    site = next((venv / "lib").glob("python*/site-packages"))
    assert not (site / "meteor_anim").exists(), _strays(venv)
    assert where().startswith(str(src))                        # the editable install, from anywhere
    r = run([str(venv / "bin" / "meteor-anim"), "--help"], outside)
    assert "export" in r.stdout and "demo" in r.stdout
    r = run([str(py), str(src / "examples" / "make_sample.py"), "sample"], outside)
    assert "pose 295" in r.stdout and (outside / "sample").is_dir()
    # 3. the other order: from the editable install back to a plain one, the demo from outside
    run(_offline(install_demo, py, venv), src)
    assert where().startswith(str(venv))
    r = run(_offline(demo, py, venv) + ["--out", "demo2"], outside)
    assert (outside / "demo2" / "p0.glb").is_file()
    assert not _strays(venv)


def test_the_demo_folder_is_ignored_by_git() -> None:
    """``meteor-anim demo`` run in the clone (as the README says) writes ./meteor-demo:
    git must not offer it for a commit."""
    git = shutil.which("git")
    if git is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    r = subprocess.run([git, "check-ignore", "-q", "meteor-demo/p0.glb"], cwd=ROOT)
    assert r.returncode == 0


#: what the Quick start's placeholder paths are, relative to the game data folder
_PLACES = {"path/to/game": "", "path/to/P0.pos": "characters/P0.pos", "path/to/P0.bnc": "characters/P0.bnc",
           "path/to/p0.amb": "characters/p0.amb"}


def _quick_start() -> List[str]:
    block = README[README.index("## Quick start"):]
    block = block[:block.index("\n## ", 3)]
    code = re.search(r"```bash\n(.*?)```", block, re.S)
    assert code is not None
    return [ln.split("  #")[0].strip() for ln in code.group(1).splitlines() if ln.startswith("meteor-anim ")]


def _inputs(data_dir: Path, here: Path) -> None:
    """The files the Quick start assumes the user has: a move made elsewhere (here a GLB of
    pose 140 exported by the project), a simulate script and a level mesh."""
    from meteor_anim.cli.main import main
    assert main(["export", str(data_dir), "-c", "0", "--poses", "140", "-o", str(here / "prep"), "-q"]) == 0
    (here / "prep" / "p0.glb").rename(here / "move.glb")
    (here / "moves.json").write_text(json.dumps({"dt": 1 / 30, "duration": 3.0, "commands": [
        {"t": 0, "play": 140}, {"t": 0, "move": "forward"}, {"t": 2.2, "jump": 447.2}]}), encoding="utf-8")
    import numpy as np
    import trimesh
    floor = trimesh.creation.box(extents=(600, 600, 2))
    floor.apply_translation((0, 0, -1))
    wall = trimesh.creation.box(extents=(600, 10, 80))
    wall.apply_translation((0, -120, 40))
    level = trimesh.util.concatenate([floor, wall])
    to_gltf = np.eye(4)                    # game units, Z up -> glTF's metres (0.05 per unit), Y up
    to_gltf[:3, :3] = 0.05 * np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    level.apply_transform(to_gltf)
    level.export(str(here / "level.glb"))


def _view(argv: List[str], cwd: Path) -> None:
    """``view`` serves until Ctrl-C: on a free port (``--port 0``, not the default 8000,
    which CI may have taken), check the page and the character list, then Ctrl-C."""
    import signal
    import urllib.request
    proc = subprocess.Popen([sys.executable, "-m", "meteor_anim", *argv, "--port", "0"], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1", "DISPLAY": "",
                                 "BROWSER": "true"})
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        url = re.search(r"http://127\.0\.0\.1:\d+/", line)
        assert url, (line, proc.stderr.read() if proc.poll() is not None and proc.stderr else "")
        with urllib.request.urlopen(url.group(0), timeout=30) as r:
            assert r.status == 200 and b"<html" in r.read().lower()
        with urllib.request.urlopen(url.group(0) + "api/characters.json", timeout=30) as r:
            assert [c["number"] for c in json.loads(r.read())["characters"]] == [0, 1]
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_the_quick_start_runs_top_to_bottom_as_written(data_dir: Path, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    """Issue 26: every Quick start command, in its written order, on the shared data, from an
    empty folder: each exits 0 and writes what it says (the placeholders become the data's
    paths; `view` gets --port 0 and is stopped with Ctrl-C)."""
    from meteor_anim.cli.main import main
    monkeypatch.chdir(tmp_path)
    _inputs(data_dir, tmp_path)
    commands = _quick_start()
    assert len(commands) >= 20 and any("--skip-existing" in c for c in commands)
    for line in commands:
        argv = []
        for word in shlex.split(line)[1:]:
            for place, rel in _PLACES.items():
                if word == place or word.startswith(place + "/"):
                    word = str(data_dir / rel) + word[len(place):]
            argv.append(word)
        if argv[0] == "view":
            _view(argv, tmp_path)
            continue
        capsys.readouterr()
        code = main(argv)
        out, err = capsys.readouterr()
        assert code == 0, (line, err[-2000:])
    made = ["out/p0.glb", "out/p1.glb", "out/p1.bvh", "out/p1.bvh.json", "edit/p0.gltf", "edit/p0.bin",
            "edit/p1-pose20.bvh", "out/P0.pos", "p0.amb", "P0.pos", "meteor-demo/demo.json", "p1.png",
            "p1_pose20.png", "p1_pose20.gif", "path.csv", "path.png"]
    assert [m for m in made if not (tmp_path / m).is_file()] == []
    from meteor_anim.formats import read
    assert [p.name for p in read(tmp_path / "P0.pos").poses][:1] == ["新招式"]     # the first import's pose
    import csv
    with open(tmp_path / "path.csv", newline="", encoding="utf-8") as f:
        ticks = list(csv.DictReader(f))
    assert len(ticks) > 80 and any(t["touching_wall"] == "1" for t in ticks)        # the walk reached the wall
