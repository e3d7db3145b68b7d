"""Model matrices from the fused job: those local_to_model makes from the same pose."""
from __future__ import annotations

import numpy as np
import pytest

from meteor_anim.runtime import jobs, quat


def _bank(rng: np.random.Generator, k: int = 5, n: int = 9):
    rot = quat.normalize(rng.normal(size=(k, n, 4))).astype(np.float32)
    trans = rng.normal(scale=3, size=(k, n, 3)).astype(np.float32)
    parents = np.array([-1] + [int(rng.integers(0, i)) for i in range(1, n)], np.int32)
    return parents, rot, trans


@pytest.mark.parametrize("backend", jobs.available_backends())
@pytest.mark.parametrize("c", [1, 5, 16, 37])
def test_fused_matrices_match_separate_jobs(backend, c):
    rng = np.random.default_rng(c)
    parents, rot, trans = _bank(rng)
    ka = rng.integers(0, 4, c)
    al = rng.random(c).astype(np.float32)
    root = quat.normalize(rng.normal(size=(c, 4))).astype(np.float32)
    with jobs.use_backend(backend):
        fused = jobs.sample_to_model(parents, rot, trans, ka, ka + 1, al, root_rot=root, want_matrices=True)
        lr, lt = jobs.sample(rot, trans, ka, ka + 1, al)
        sep = jobs.local_to_model(parents, lr, lt, root_rot=root, want_matrices=True)
        plain = jobs.sample_to_model(parents, rot, trans, ka, ka + 1, al, root_rot=root)
    assert fused.mat is not None and fused.mat.shape == (c, 9, 4, 4)
    assert plain.mat is None
    np.testing.assert_allclose(fused.mat, sep.mat, atol=2e-5)
    assert np.array_equal(fused.rot, plain.rot) and np.array_equal(fused.pos, plain.pos)
    # the matrix is the world transform: rotation part from rot, translation from pos
    np.testing.assert_allclose(fused.mat[..., :3, :3], quat.to_matrix(fused.rot), atol=2e-6)
    assert np.array_equal(fused.mat[..., :3, 3], fused.pos)
    assert np.array_equal(fused.mat[..., 3, :], np.broadcast_to(np.float32([0, 0, 0, 1]), (c, 9, 4)))


@pytest.mark.parametrize("backend", jobs.available_backends())
def test_fused_matrices_single_character_and_out(backend):
    rng = np.random.default_rng(3)
    parents, rot, trans = _bank(rng)
    out = np.empty((9, 4, 4), np.float32)
    with jobs.use_backend(backend):
        one = jobs.sample_to_model(parents, rot, trans, 1, 2, 0.3, out_mat=out)
        lr, lt = jobs.sample(rot, trans, 1, 2, 0.3)
        ref = jobs.local_to_model(parents, lr, lt, want_matrices=True)
    assert one.mat is out
    np.testing.assert_allclose(out, ref.mat, atol=2e-5)
    with pytest.raises(jobs.JobError, match="out_mat"):
        jobs.sample_to_model(parents, rot, trans, 1, 2, 0.3, out_mat=np.empty((8, 4, 4), np.float32))
