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
def sample(tmp_path_factory) -> Character:
    """The sample character without its combo table: these tests queue moves for their
    timing (a queue is judged by the NextPose window and Blend segments alone), moves the
    sample's table does not chain.  The controls tests use :func:`sample_with_combos`."""
    from meteor_anim.model.character import load_character
    from meteor_anim.synthetic import make_sample_folder
    d = make_sample_folder(tmp_path_factory.mktemp("sample-no-combos"))
    (d / "characteract").unlink()
    return load_character(d, 0)


@pytest.fixture(scope="session")
def sample_with_combos(sample_character: Character) -> Character:
    """The sample character with its combo table (295 -> 296 -> 297 on J)."""
    assert sample_character.combos is not None
    return sample_character


@pytest.fixture(scope="session")
def sample_table(sample: Character) -> PoseTable:
    return PoseTable.build(sample)
