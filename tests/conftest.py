"""Shared fixtures: the real game data, found through METEOR_DATA."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

_DEFAULT = Path(__file__).resolve().parents[1] / ".." / "shared" / "meteor-data"
DATA = Path(os.environ.get("METEOR_DATA", _DEFAULT)).resolve()
REQUIRE = os.environ.get("METEOR_REQUIRE_DATA") == "1"


def _need(path: Path) -> Path:
    if not path.exists():
        msg = f"real game data not found at {path} (set METEOR_DATA to the meteor-data folder)"
        if REQUIRE:
            pytest.fail(msg + "; METEOR_REQUIRE_DATA=1 forbids skipping")
        pytest.skip(msg)
    return path


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """The meteor-data folder (holds characters/ and textures/)."""
    return _need(DATA)


@pytest.fixture(scope="session")
def chars_dir(data_dir: Path) -> Path:
    return _need(data_dir / "characters")


def real_file(name: str) -> Path:
    """Path of one real file under characters/, skipping (or failing in CI) if absent."""
    return _need(DATA / "characters" / name)


@pytest.fixture(scope="session")
def synth_folder(data_dir: Path, tmp_path_factory) -> Path:
    """The real P0/P1 files re-written by our writers in a game-like layout (mixed case,
    subfolders), plus a synthetic character.amb so source-0 poses can play."""
    from meteor_anim.synthetic import make_game_folder
    return make_game_folder(data_dir, tmp_path_factory.mktemp("game"), layout="game")


@pytest.fixture(scope="session")
def sample_folder(tmp_path_factory) -> Path:
    """The generated sample character (seed 0) as a game folder; needs no game data, never
    skips.  Its poses and their parameters: meteor_anim.synthetic.POSES, docs/synthetic.md."""
    from meteor_anim.synthetic import make_sample_folder
    return make_sample_folder(tmp_path_factory.mktemp("sample"))


@pytest.fixture(scope="session")
def sample_character(sample_folder: Path):
    """Character 0 of :func:`sample_folder`, loaded (mesh, both frame sources, 13 poses)."""
    from meteor_anim.model import load_character
    return load_character(sample_folder, 0)


def clean_checkout(dst: Path) -> Path:
    """The repository's files copied to ``dst`` as a clone would have them (committed or added,
    not ignored): what a wheel built from a fresh clone is made of."""
    root = Path(__file__).resolve().parents[1]
    git = shutil.which("git")
    if git is None or not (root / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run([git, "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=root,
                         capture_output=True, check=True).stdout
    for rel in filter(None, out.decode().split("\0")):
        src = root / rel
        if src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst / rel)
    return dst


def fresh_venv(venv: Path) -> Path:
    """A new venv at ``venv`` without pip and without meteor_anim; its dependencies come from
    this environment as plain paths (its site-packages and what its .pth files add, e.g.
    coal's cmeel prefix), never from the checkout (an editable meteor_anim).  Install into it
    with ``sys.executable -m pip --python PY install --no-index ...``.  Returns its python."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    deps |= {p for p in sys.path if p and Path(p).is_dir() and "site-packages" in p
             and not (Path(p) / "meteor_anim").is_dir()}   # a venv inside the checkout (CI) is fine
    Path(site, "_deps.pth").write_text("\n".join(sorted(deps)) + "\n")
    return py


def fresh_venv_with(wheel: Path, venv: Path) -> Path:
    """:func:`fresh_venv` holding ``wheel``.  Returns its python."""
    py = fresh_venv(venv)
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-index",
                        "--no-deps", str(wheel)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return py
