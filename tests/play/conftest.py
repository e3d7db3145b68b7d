"""Fixtures of the player tests: the generated sample character (no game data needed)
and, for the tests on the real characters, the real P0/P1 with a synthetic character.amb."""
from __future__ import annotations

from pathlib import Path

import pytest

from meteor_anim.model.character import Character, load_character
from meteor_anim.play.table import PoseTable
from meteor_anim.synthetic import make_sample_folder


@pytest.fixture(scope="session")
def sample_dir(tmp_path_factory) -> Path:
    return make_sample_folder(tmp_path_factory.mktemp("sample"))


@pytest.fixture(scope="session")
def sample(sample_dir: Path) -> Character:
    return load_character(sample_dir, 0, with_mesh=False)


@pytest.fixture(scope="session")
def sample_table(sample: Character) -> PoseTable:
    return PoseTable.build(sample)
