"""The compiled kernels' on-disk cache lives in a per-user folder, never in the package
(issue 26: numba's files in site-packages/meteor_anim broke the switch to an editable install)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from meteor_anim.runtime import _numba_cache as nc

def test_the_cache_root_follows_the_platform_and_the_variable(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    monkeypatch.delenv(nc.CACHE_ENV, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert nc.cache_root() == tmp_path / "xdg" / "meteor-anim"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")      # the XDG spec: relative paths are invalid
    assert nc.cache_root() == Path.home() / ".cache" / "meteor-anim"
    monkeypatch.setattr(sys, "platform", "darwin")
    assert nc.cache_root() == Path.home() / "Library" / "Caches" / "meteor-anim"
    monkeypatch.setattr(sys, "platform", "win32")
    monkeypatch.setenv("LOCALAPPDATA", str(tmp_path / "local"))
    assert nc.cache_root() == tmp_path / "local" / "meteor-anim" / "Cache"
    monkeypatch.setenv(nc.CACHE_ENV, str(tmp_path / "mine"))
    assert nc.cache_root() == tmp_path / "mine" and nc.kernel_cache_dir() == tmp_path / "mine" / "numba"


def test_numba_cache_dir_is_honoured_unless_ours_is_set(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    monkeypatch.delenv(nc.CACHE_ENV, raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "nb"))
    assert nc.kernel_cache_dir() is None                            # numba's own locator decides
    monkeypatch.setenv(nc.CACHE_ENV, str(tmp_path / "mine"))
    assert nc.kernel_cache_dir() == tmp_path / "mine" / "numba"


def test_the_package_kernels_are_cached_outside_the_package(tmp_path: Path):
    """A fresh process compiles the rasteriser and a runtime kernel: the index files land in
    METEOR_ANIM_CACHE_DIR, and a function defined outside the package keeps numba's default."""
    code = (
        "import numpy as np, os\n"
        "from numba.core.caching import CacheImpl\n"
        "from meteor_anim.outputs import raster\n"
        "from meteor_anim.runtime import _kernels\n"
        "def f(x):\n    return x + 1\n"
        "here = os.path.abspath('outside.py')\n"
        "open(here, 'w').write('')\n"
        "ours = CacheImpl._locator_classes[0]\n"
        "print(ours.from_function(f, here) is None)\n"
        "print(ours.from_function(raster.pack_textures, raster.__file__).get_cache_path())\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                       env={**os.environ, nc.CACHE_ENV: str(tmp_path / "c")})
    assert r.returncode == 0, r.stderr[-2000:]
    declined, where = r.stdout.split()
    assert declined == "True"
    assert Path(where).parent == tmp_path / "c" / "numba" and Path(where).name.startswith("outputs_")

