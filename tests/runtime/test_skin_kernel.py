"""The tiled skinning kernel against the numpy reference path (the package's own fallback).

Random meshes cover what the tiles must get right: partial last tiles (V not a multiple
of 16), several tiles (the next tile's prefetch), 1..5 influences (5 takes the plain
numba path), rows without weight, pose counts that are not multiples of the 16 lanes,
one pose given as (B,4,4), positions without normals, strided outputs.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim.runtime import jobs
from tests.runtime.test_jobs import needs_numba, rand_rigid


def _mesh(rng: np.random.Generator, v: int, k: int, b: int):
    pos = rng.normal(scale=10, size=(v, 3)).astype(np.float32)
    nrm = rng.normal(size=(v, 3)).astype(np.float32)
    idx = rng.integers(0, b, (v, k)).astype(np.int32)
    w = rng.random((v, k)).astype(np.float32) * (rng.random((v, k)) < 0.7)
    w[rng.random(v) < 0.1] = 0                      # some rows without any weight
    return pos, nrm, idx, w


@needs_numba
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), v=st.integers(0, 83), k=st.integers(1, 5),
       c=st.sampled_from([1, 5, 16, 17, 33]))
def test_tiled_kernel_matches_numpy(seed, v, k, c):
    rng = np.random.default_rng(seed)
    b = 7
    pos, nrm, idx, w = _mesh(rng, v, k, b)
    mats = rand_rigid(rng, (c, b))
    mats[..., :3, :3] *= rng.uniform(0.5, 2.0, (c, b, 1, 1)).astype(np.float32)   # scaled bones too
    sw = jobs.prepare_weights(idx, w, b)
    with jobs.use_backend("numba"):
        p, n = jobs.skin(pos, nrm, sw, None, mats)
        q, none = jobs.skin(pos, None, sw, None, mats)
    with jobs.use_backend("numpy"):
        rp, rn = jobs.skin(pos, nrm, sw, None, mats)
    assert none is None and np.array_equal(p, q)
    assert np.abs(p - rp).max(initial=0) < 1e-4 and np.abs(n - rn).max(initial=0) < 1e-5
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(n))


@needs_numba
@pytest.mark.parametrize("v", [16, 40, 97])
def test_single_pose_and_strided_outputs(v):
    rng = np.random.default_rng(v)
    b = 5
    pos, nrm, idx, w = _mesh(rng, v, 4, b)
    mats = rand_rigid(rng, (19, b))
    with jobs.use_backend("numba"):
        p, n = jobs.skin(pos, nrm, idx, w, mats)
        p1, n1 = jobs.skin(pos, nrm, idx, w, mats[18])                 # (B,4,4): one pose
        assert p1.shape == (v, 3) and np.array_equal(p1, p[18]) and np.array_equal(n1, n[18])
        big_p, big_n = np.zeros((19, v, 6), np.float32), np.zeros((19, v, 6), np.float32)
        jobs.skin(pos, nrm, idx, w, mats, out_pos=big_p[:, :, ::2], out_nrm=big_n[:, :, 1::2])
    assert np.array_equal(big_p[:, :, ::2], p) and np.array_equal(big_n[:, :, 1::2], n)
    assert not big_p[:, :, 1::2].any() and not big_n[:, :, ::2].any()
    strided = np.repeat(mats, 2, axis=1)[:, ::2]                      # non-contiguous matrices
    assert not strided.flags.c_contiguous
    with jobs.use_backend("numba"):
        ps, ns = jobs.skin(pos, nrm, idx, w, strided)
    assert np.array_equal(ps, p) and np.array_equal(ns, n)


@needs_numba
def test_zero_length_normal_stays_zero():
    """A normal the blended matrix maps to zero (a collapsed bone) comes out 0, not NaN."""
    pos = np.ones((20, 3), np.float32)
    nrm = np.tile(np.float32([0, 0, 1]), (20, 1))
    mats = np.tile(np.eye(4, dtype=np.float32), (3, 2, 1, 1))
    mats[:, 1, 2, 2] = 0                                               # bone 1 flattens z
    idx = np.ones((20, 1), np.int32)
    with jobs.use_backend("numba"):
        p, n = jobs.skin(pos, nrm, idx, np.ones((20, 1)), mats)
    assert np.array_equal(n, np.zeros_like(n)) and np.all(np.isfinite(p))


def test_scratch_lines_start_on_a_cache_line_and_are_reused():
    from meteor_anim.runtime._checks import _scratch_lines
    a = _scratch_lines("test-lines", 1000)
    assert a.shape == (1000,) and a.dtype == np.float32 and a.ctypes.data % 64 == 0
    assert _scratch_lines("test-lines", 1000) is a                     # allocated once
    b = _scratch_lines("test-lines", 77)
    assert b.shape == (77,) and b.ctypes.data % 64 == 0
