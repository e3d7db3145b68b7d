"""The fused job's outputs through the lane transposes: every output, strided outputs,
partial blocks, roots -- the same bits as sample + local_to_model on the numba backend."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim.runtime import jobs, quat

BACKENDS = jobs.available_backends()


def _bank(rng: np.random.Generator, k: int, n: int):
    rot = quat.normalize(rng.normal(size=(k, n, 4))).astype(np.float32)
    rot[rng.random((k, n)) < 0.3] *= -1                       # keys in both hemispheres
    trans = rng.normal(scale=30, size=(k, n, 3)).astype(np.float32)
    parents = np.array([-1] + [int(rng.integers(-1 if rng.random() < 0.1 else 0, i)) for i in range(1, n)], np.int32)
    return parents, rot, trans


def _strided(c: int, n: int) -> dict:
    """Every output as a view of every other float of a bigger array (NaN elsewhere)."""
    shapes = {"out_rot": (c, n, 8), "out_pos": (c, n, 6), "out_local_rot": (c, n, 8), "out_local_trans": (c, n, 6),
              "out_mat": (c, n, 4, 8)}
    return {k: np.full(s, np.nan, np.float32)[..., ::2] for k, s in shapes.items()}


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(BACKENDS), st.integers(1, 70), st.integers(1, 40), st.booleans(), st.booleans(),
       st.integers(0, 2**32 - 1))
def test_fused_outputs_match_separate_jobs(backend, c, n, roots, strided, seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 12))
    parents, rot, trans = _bank(rng, k, n)
    ka, kb = rng.integers(0, k, c), rng.integers(0, k, c)
    al = rng.random(c).astype(np.float32)
    al[: c // 3] = rng.choice([0.0, 0.5, 1.0], c // 3)
    rr = quat.normalize(rng.normal(size=(c, 4))).astype(np.float32) if roots else None
    rt = rng.normal(size=(c, 3)).astype(np.float32) if roots else None
    outs = _strided(c, n) if strided else {"out_local_rot": np.empty((c, n, 4), np.float32),
                                           "out_local_trans": np.empty((c, n, 3), np.float32)}
    with jobs.use_backend(backend):
        fused = jobs.sample_to_model(parents, rot, trans, ka, kb, al, root_rot=rr, root_trans=rt,
                                     want_matrices=True, **outs)
        plain = jobs.sample_to_model(parents, rot, trans, ka, kb, al, root_rot=rr, root_trans=rt)
        lr, lt = jobs.sample(rot, trans, ka, kb, al)
        sep = jobs.local_to_model(parents, lr, lt, root_rot=rr, root_trans=rt, want_matrices=True)
    assert fused.mat is not None and sep.mat is not None
    assert np.array_equal(fused.rot, plain.rot) and np.array_equal(fused.pos, plain.pos)
    assert np.isfinite(fused.mat).all() and np.isfinite(outs["out_local_trans"]).all()
    if strided:                                    # the caller's views were written, not replaced
        assert fused.rot is outs["out_rot"] and fused.mat is outs["out_mat"]
    if backend == "numba" and c >= 16:             # the same operations in the same order
        for a, b in ((fused.rot, sep.rot), (fused.pos, sep.pos), (fused.mat, sep.mat),
                     (outs["out_local_rot"], lr), (outs["out_local_trans"], lt)):
            assert np.array_equal(a, b)
    else:                                          # scalar kernels / numpy: a float32 rounding apart
        assert np.abs(fused.rot - sep.rot).max() <= 1e-6 and np.allclose(fused.pos, sep.pos, rtol=1e-6, atol=1e-4)
        assert np.allclose(fused.mat, sep.mat, rtol=1e-6, atol=1e-4)
        assert np.allclose(outs["out_local_rot"], lr, atol=1e-6) and np.allclose(outs["out_local_trans"], lt, atol=1e-4)
