"""The issue's newcomer check: a wheel built from a clean checkout, installed without an index
into a fresh virtual environment, runs ``meteor-anim demo`` with no game data and no network,
and its outputs are real (GLB valid, GIF animated, the simulate run stops at the wall)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from tests.conftest import clean_checkout, fresh_venv_with

from ..outputs.helpers import validate

ROOT = Path(__file__).resolve().parents[2]


def test_fresh_install_runs_the_demo_without_game_data_or_network(tmp_path: Path):
    src = clean_checkout(tmp_path / "src")
    dist = tmp_path / "dist"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                        "--no-index", "-w", str(dist), str(src)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    wheel = next(dist.glob("meteor_anim-*.whl"))
    venv = tmp_path / "venv"
    py = fresh_venv_with(wheel, venv)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "METEOR_DATA", "METEOR_REQUIRE_DATA")}
    env.update(http_proxy="http://127.0.0.1:9", https_proxy="http://127.0.0.1:9", NO_PROXY="127.0.0.1,localhost",
               NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    work = tmp_path / "work"
    work.mkdir()
    exe = venv / "bin" / "meteor-anim"
    r = subprocess.run([str(exe), "demo", "--out", "DIR"], cwd=work, env=env, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    out = work / "DIR"
    summary = json.loads((out / "demo.json").read_text(encoding="utf-8"))
    assert (work / summary["folder"]).resolve() == (out / "sample").resolve()
    rep = validate([out / "p0.glb"])[0]["issues"]
    assert rep["numErrors"] == 0 and rep["numWarnings"] == 0, rep["messages"]
    from PIL import Image
    with Image.open(out / "p0_walk_attack.gif") as im:
        assert im.n_frames > 1
    ticks = json.loads((out / "p0_wall_jump.json").read_text(encoding="utf-8"))["ticks"]
    assert any(tk["touching_wall"] for tk in ticks)
    # the installed package, not this checkout, ran
    where = subprocess.run([str(py), "-c", "import meteor_anim; print(meteor_anim.__file__)"], cwd=work,
                           env=env, capture_output=True, text=True, check=True).stdout.strip()
    assert where.startswith(str(venv)), where
    # and an example from the clean checkout runs on it without METEOR_DATA
    r = subprocess.run([str(py), str(src / "examples" / "make_sample.py")], cwd=work, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "pose 295" in r.stdout, r.stderr[-2000:]
