"""The rasteriser's per-frame passes (outputs/raster.py): the floor darkened by the shadow
and the supersampled drawing averaged down, against the numpy expressions they replace."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim.outputs.raster import finish, shade_ground

SETTINGS = settings(max_examples=40, deadline=None)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), h=st.integers(1, 9), w=st.integers(1, 9))
def test_shade_ground_is_the_numpy_expression_bit_for_bit(seed, h, w):
    rng = np.random.default_rng(seed)
    ground = rng.uniform(0, 255, (h, w, 3)).astype(np.float32)
    shadow = rng.uniform(0, 1, (h, w)).astype(np.float32)
    ref = ground.copy()
    ref *= (1.0 - 0.45 * shadow)[..., None]
    out = np.empty_like(ground)
    shade_ground(ground, shadow, out)
    assert np.array_equal(out, ref)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), h=st.integers(1, 7), w=st.integers(1, 7), ss=st.integers(1, 4),
       integral=st.booleans())
def test_finish_is_the_rounded_clipped_mean(seed, h, w, ss, integral):
    """Each pixel is the mean of its ss x ss samples, rounded half to even and clipped to
    0..255 (samples outside that range, as additive shading can make, included); exact
    against a float64 mean for whole-number samples, within one level otherwise (float32
    summation can only move a mean that sits on a rounding boundary)."""
    rng = np.random.default_rng(seed)
    rgb = rng.uniform(-20, 280, (h * ss, w * ss, 3)).astype(np.float32)
    if integral:
        rgb = np.rint(rgb)
    out = np.zeros((h, w, 4), np.uint8)
    finish(rgb, ss, out)
    mean = rgb.astype(np.float64).reshape(h, ss, w, ss, 3).mean(axis=(1, 3))
    ref = np.clip(np.rint(mean), 0, 255).astype(np.uint8)
    assert np.all(out[..., 3] == 255)
    diff = np.abs(out[..., :3].astype(int) - ref)
    assert diff.max() <= (0 if integral else 1)
    numpy32 = np.clip(np.rint(rgb.reshape(h, ss, w, ss, 3).mean(axis=(1, 3))), 0, 255).astype(np.uint8)
    assert np.abs(out[..., :3].astype(int) - numpy32).max() <= 1      # what draw() did before
