"""Fixtures of the player tests, on the generated sample character (tests/conftest.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from meteor_anim.model.character import Character
from meteor_anim.play.table import PoseTable


@pytest.fixture(scope="session")
def sample_dir(sample_folder: Path) -> Path:
    return sample_folder


@pytest.fixture(scope="session")
def sample(sample_character: Character) -> Character:
    return sample_character


@pytest.fixture(scope="session")
def sample_table(sample: Character) -> PoseTable:
    return PoseTable.build(sample)
