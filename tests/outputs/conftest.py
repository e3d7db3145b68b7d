"""Exports made once per session and shared by the output tests."""
from __future__ import annotations

from pathlib import Path

import pytest

from meteor_anim.outputs import ExportOptions
from meteor_anim.outputs.batch import export_character


@pytest.fixture(scope="session")
def real_glb(data_dir: Path, tmp_path_factory) -> dict:
    """P0 and P1 of the real data folder (own frames only) as GLB."""
    out = tmp_path_factory.mktemp("real_glb")
    return {n: Path(export_character(data_dir, n, out, ExportOptions()).paths[0]) for n in (0, 1)}


@pytest.fixture(scope="session")
def synth_glb(synth_folder: Path, tmp_path_factory) -> Path:
    """P0 of the synthetic folder (character.amb present): every playable pose, ~480."""
    out = tmp_path_factory.mktemp("synth_glb")
    return Path(export_character(synth_folder, 0, out, ExportOptions()).paths[0])


@pytest.fixture(scope="session")
def synth_character(synth_folder: Path):
    from meteor_anim.model.character import load_character
    return load_character(synth_folder, 0)


@pytest.fixture(scope="session")
def real_character(data_dir: Path):
    from meteor_anim.model.character import load_character
    return load_character(data_dir, 0)
