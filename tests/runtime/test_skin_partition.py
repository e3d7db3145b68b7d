"""The influence-count partition :func:`prepare_weights` builds for the skinning kernel."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim.runtime import jobs
from meteor_anim.runtime.skin import SKIN_TILE


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), v=st.integers(0, 60), k=st.integers(1, 7))
def test_partition_groups_each_tile_by_used_influences(seed, v, k):
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, 9, (v, k))
    w = rng.random((v, k)) * (rng.random((v, k)) < 0.6)       # many zero weights, some zero rows
    sw = jobs.prepare_weights(idx, w, 9)
    used = sw.weights > 0
    count = used.sum(axis=1)
    assert sorted(sw.order.tolist()) == list(range(v))         # a permutation of the vertices
    kmax = int(count.max(initial=0))
    tiles = -(-v // SKIN_TILE)
    assert sw.group_indices.shape == sw.group_weights.shape == (kmax, v)
    assert sw.starts.shape == (tiles * kmax + 1,) and sw.starts[0] == 0 and sw.starts[-1] == v
    assert np.all(np.diff(sw.starts) >= 0)
    for t in range(tiles):                                     # tile t: its own 16 vertices, by count
        lo, hi = sw.starts[t * kmax], sw.starts[(t + 1) * kmax]
        members = sw.order[lo:hi]
        assert sorted(members.tolist()) == list(range(SKIN_TILE * t, min(v, SKIN_TILE * (t + 1))))
        for g in range(1, kmax + 1):                           # group g: exactly the g-influence vertices
            grp = sw.order[sw.starts[t * kmax + g - 1]:sw.starts[t * kmax + g]]
            assert np.all(count[grp] == g) and np.all(np.diff(grp) > 0)   # in their original order
    for col, vert in enumerate(sw.order):                      # used slots, in their order, then zeros
        n = count[vert]
        assert sw.group_indices[:n, col].tolist() == sw.indices[vert][used[vert]].tolist()
        assert sw.group_weights[:n, col].tolist() == sw.weights[vert][used[vert]].tolist()
        assert not sw.group_weights[n:, col].any()


def test_prepared_weights_skin_like_raw_arrays():
    rng = np.random.default_rng(3)
    v, b = 50, 5
    pos = rng.normal(size=(v, 3)).astype(np.float32)
    nrm = rng.normal(size=(v, 3)).astype(np.float32)
    idx = rng.integers(0, b, (v, 4))
    w = rng.random((v, 4)) * (rng.random((v, 4)) < 0.5)
    mats = np.tile(np.eye(4, dtype=np.float32), (37, b, 1, 1))    # 37 poses: two full SIMD blocks and a partial one
    mats[:, :, :3, :] += rng.normal(scale=0.2, size=(37, b, 3, 4)).astype(np.float32)
    for backend in jobs.available_backends():
        with jobs.use_backend(backend):
            p1, n1 = jobs.skin(pos, nrm, idx, w, mats)
            p2, n2 = jobs.skin(pos, nrm, jobs.prepare_weights(idx, w, b), None, mats)
        assert np.array_equal(p1, p2) and np.array_equal(n1, n2)


def test_strided_outputs_are_filled():
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(30, 3)).astype(np.float32)
    nrm = rng.normal(size=(30, 3)).astype(np.float32)
    idx, w = rng.integers(0, 4, (30, 2)), rng.random((30, 2))
    mats = np.tile(np.eye(4, dtype=np.float32), (5, 4, 1, 1))
    mats[:, :, :3, 3] = rng.normal(size=(5, 4, 3))
    with jobs.use_backend("numpy"):
        ref_p, ref_n = jobs.skin(pos, nrm, idx, w, mats)
    for backend in jobs.available_backends():
        big_p, big_n = np.zeros((5, 30, 6), np.float32), np.zeros((5, 30, 6), np.float32)
        with jobs.use_backend(backend):
            p, n = jobs.skin(pos, nrm, idx, w, mats, out_pos=big_p[:, :, ::2], out_nrm=big_n[:, :, 1::2])
        assert np.abs(big_p[:, :, ::2] - ref_p).max() < 1e-5 and np.abs(big_n[:, :, 1::2] - ref_n).max() < 1e-5
        assert not big_p[:, :, 1::2].any() and not big_n[:, :, ::2].any()
