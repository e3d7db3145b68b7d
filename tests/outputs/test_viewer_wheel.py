"""A plain install works offline: a wheel built from a clean checkout (tracked files only),
installed with no index into a fresh virtual environment, serves a page that loads in
headless Chromium with every request staying on loopback."""
from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from typing import Any, Iterator, List
from urllib.parse import urlparse

import pytest

from tests.conftest import clean_checkout, fresh_venv_with

from .browser import Page, launch

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    yield from launch()


def test_wheel_in_a_fresh_venv_serves_the_viewer_offline(browser: Any, sample_folder: Path, tmp_path: Path) -> None:
    src = clean_checkout(tmp_path / "src")
    assert not (src / "tools" / "viewer" / "node_modules").exists()
    dist = tmp_path / "dist"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                        "--no-index", "-w", str(dist), str(src)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    wheel = next(dist.glob("meteor_anim-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    vend = "meteor_anim/outputs/viewer/static/vendor/three/"
    for rel in ("LICENSE", "SHA256SUMS", "VERSION", "build/three.module.js", "build/three.core.js",
                "examples/jsm/loaders/GLTFLoader.js", "examples/jsm/controls/OrbitControls.js"):
        assert vend + rel in names, rel
    fonts = "meteor_anim/outputs/viewer/static/vendor/fonts/"
    for rel in ("LICENSE", "SHA256SUMS", "VERSION", "meteor-cjk.css"):
        assert fonts + rel in names, rel
    assert sum(n.startswith(fonts) and n.endswith(".woff2") for n in names) > 50
    for rel in ("index.html", "boot.js", "viewer.js", "blend.js", "timeline.js"):
        assert "meteor_anim/outputs/viewer/static/" + rel in names, rel

    venv = tmp_path / "venv"
    py = fresh_venv_with(wheel, venv)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "METEOR_THREE_DIR")}
    env.update(PYTHONUNBUFFERED="1", http_proxy="http://127.0.0.1:9", https_proxy="http://127.0.0.1:9",
               NO_PROXY="127.0.0.1,localhost")
    where = subprocess.run([str(py), "-c", "import meteor_anim; print(meteor_anim.__file__)"], cwd=tmp_path,
                           env=env, capture_output=True, text=True, check=True).stdout.strip()
    assert where.startswith(str(venv)), where

    p = subprocess.Popen([str(venv / "bin" / "meteor-anim"), "view", str(sample_folder), "--port", "0",
                          "--no-browser"], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        line = ""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and "http://" not in line:
            ready, _, _ = select.select([p.stdout], [], [], 1.0)
            if ready:
                line = p.stdout.readline() if p.stdout else ""
                if not line:
                    break
        assert "http://127.0.0.1:" in line, (line, p.poll())
        url = "http://" + line.split("http://", 1)[1].split()[0]
        page = Page(browser, url)
        blocked: List[str] = []

        def only_loopback(route: Any) -> None:
            if urlparse(route.request.url).hostname in ("127.0.0.1", "localhost"):
                route.continue_()
            else:
                blocked.append(route.request.url)
                route.abort()
        page.page.route("**/*", only_loopback)
        try:
            page.page.reload()
            page.ready()
            from meteor_anim.synthetic import POSES
            assert page.js("() => window.meteorViewer.characters()") == [0]
            assert sorted(q["id"] for q in page.js("() => window.meteorViewer.poses()")) == sorted(q.id for q in POSES)
            assert any(u.endswith("/vendor/three/build/three.core.js") for u in page.requests)
            assert any("/vendor/fonts/" in u and u.endswith(".woff2") for u in page.requests)   # Chinese names
            assert blocked == [] and all(urlparse(u).hostname == "127.0.0.1" for u in page.requests
                                         if not u.startswith(("data:", "blob:")))
            assert page.errors() == []
        finally:
            page.close()
    finally:
        p.send_signal(signal.SIGINT)
        try:
            _, err = p.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            _, err = p.communicate(timeout=5)
    assert p.returncode == 0, err[-2000:]
