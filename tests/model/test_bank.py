"""ClipBank.locate must agree with each clip's own locate (both are TimingTable.locate)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from meteor_anim.model import load_character
from meteor_anim.model.bank import ClipBank


@pytest.fixture(scope="module")
def bank_and_clips(synth_folder: Path):
    ch = load_character(synth_folder, 0, with_mesh=False)
    clips = [ch.clip(i) for i in (0, 1, 23, 24, 201, 227)]   # loops, one-shots, speeds 0.25/2
    return ClipBank.build(clips), clips


def test_bank_locate_equals_per_clip_locate(bank_and_clips):
    bank, clips = bank_and_clips
    rng = np.random.default_rng(3)
    which = rng.integers(0, len(clips), 2000)
    t = rng.uniform(0, 6, 2000)
    ka, kb, al = bank.locate(which, t)
    for i, c in enumerate(clips):
        sel = which == i
        a, b, alpha = c.locate(t[sel])
        assert np.array_equal(ka[sel], a + bank.offsets[i]) and np.array_equal(kb[sel], b + bank.offsets[i])
        assert np.allclose(al[sel], alpha, atol=1e-5)
    assert np.array_equal(bank.rotations[bank.offsets[2]], clips[2].rotations[0])


def test_bank_rejects_bad_input(bank_and_clips):
    bank, _ = bank_and_clips
    with pytest.raises(ValueError, match=r"indices must be in \[0, 6\)"):
        bank.locate(np.array([99]), np.array([0.0]))
    with pytest.raises(ValueError, match="one shape"):
        bank.locate(np.array([0, 1]), np.array([0.0]))
    with pytest.raises(ValueError, match="at least one"):
        ClipBank.build([])
