"""The batched jobs: results against float64 references, numba == numpy, single == batched,
input checking, and the allocation-free tick."""
from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim.errors import MeteorError
from meteor_anim.runtime import jobs, quat
from meteor_anim.runtime.jobs import JobError

SETTINGS = settings(max_examples=40, deadline=None)
BACKENDS = jobs.available_backends()
needs_numba = pytest.mark.skipif("numba" not in BACKENDS, reason="numba not installed")


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------
def rand_quats(rng: np.random.Generator, shape) -> np.ndarray:
    q = rng.normal(size=tuple(shape) + (4,))
    return (q / np.linalg.norm(q, axis=-1, keepdims=True)).astype(np.float32)


def rand_parents(rng: np.random.Generator, n: int, roots: int = 1) -> np.ndarray:
    p = [-1] * min(roots, n)
    for i in range(len(p), n):
        p.append(int(rng.integers(-1 if rng.random() < 0.05 else 0, i)))
    return np.array(p, np.int32)


def bank(rng: np.random.Generator, k: int = 20, n: int = 7):
    return rand_quats(rng, (k, n)), rng.normal(scale=5, size=(k, n, 3)).astype(np.float32)


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    return bool(np.all(np.minimum(np.abs(a - b).max(-1), np.abs(a + b).max(-1)) <= atol))


def fk_reference(parents, lr, lt, root_rot=None, root_trans=None):
    """Plain float64 forward kinematics, one node at a time."""
    lr = lr.astype(np.float64)
    lt = lt.astype(np.float64)
    wr = np.empty_like(lr)
    wp = np.empty_like(lt)
    for i, p in enumerate(parents):
        if p >= 0:
            pr, pp = wr[:, p], wp[:, p]
        else:
            pr = np.broadcast_to(quat.IDENTITY if root_rot is None else root_rot, lr[:, i].shape)
            pp = np.zeros_like(lt[:, i]) if root_trans is None else np.broadcast_to(root_trans, lt[:, i].shape)
        wr[:, i] = quat.mul(pr, lr[:, i])
        wp[:, i] = pp + quat.rotate(pr, lt[:, i])
    return wr, wp


def _traced_tick(tick) -> tuple:
    """(memory before, after, peak) of one warm numba tick, traced with tracemalloc."""
    with jobs.use_backend("numba"):
        tick()
        tick()
        tracemalloc.start()
        try:
            tick()
            tracemalloc.reset_peak()
            before = tracemalloc.get_traced_memory()[0]
            tick()
            now, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
    return before, now, peak


def test_job_error_is_a_value_error_and_meteor_error():
    assert issubclass(JobError, ValueError) and issubclass(JobError, MeteorError)


def test_backend_switching():
    assert jobs.get_backend() in BACKENDS
    with jobs.use_backend("numpy"):
        assert jobs.get_backend() == "numpy"
    with pytest.raises(ValueError, match="numba"):
        jobs.set_backend("cuda")


# --------------------------------------------------------------------------------------
# sample
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), c=st.integers(0, 30))
def test_sample_matches_float64_slerp(backend, seed, c):
    rng = np.random.default_rng(seed)
    rot, trans = bank(rng)
    ka = rng.integers(0, len(rot), c)
    kb = rng.integers(0, len(rot), c)
    alpha = rng.random(c).astype(np.float32)
    alpha[: c // 4] = rng.choice([0.0, 0.5, 1.0], c // 4)
    with jobs.use_backend(backend):
        r, t = jobs.sample(rot, trans, ka, kb, alpha)
    assert r.shape == (c, rot.shape[1], 4) and r.dtype == np.float32
    ref = quat.slerp(rot[ka].astype(np.float64), rot[kb].astype(np.float64), alpha[:, None].astype(np.float64))
    assert np.abs(r - ref).max(initial=0) < 1e-6
    ref_t = trans[ka] + alpha[:, None, None] * (trans[kb] - trans[ka])
    assert np.abs(t - ref_t).max(initial=0) < 1e-5
    assert np.allclose(np.linalg.norm(r, axis=-1), 1, atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), far=st.booleans())
def test_sample_near_keys_match_float64_slerp(backend, seed, far):
    """Keys at most 90 degrees apart (a clip's neighbouring frames): the numba kernel's full-arc
    series; with one pair per block far apart, its half arc."""
    rng = np.random.default_rng(seed)
    c, n = 40, 5
    qa = quat.normalize(rng.normal(size=(c * n, 4)))
    axis = rng.normal(size=(c * n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    half = np.radians(rng.uniform(0, 90, c * n)) / 2
    if far:
        half[::16] = np.radians(rng.uniform(95, 179, len(half[::16]))) / 2
    turn = np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis], axis=1)
    qb = quat.mul(turn, qa) * np.where(rng.random(c * n) < 0.3, -1, 1)[:, None]
    rot = np.stack([qa, qb]).reshape(2, c, n, 4).transpose(1, 0, 2, 3).reshape(2 * c, n, 4).astype(np.float32)
    trans = rng.normal(size=(2 * c, n, 3)).astype(np.float32)
    ka = np.arange(c) * 2
    kb = ka + 1
    alpha = rng.random(c).astype(np.float32)
    alpha[:5] = [0.0, 0.5, 1.0, 0.25, 0.75]
    with jobs.use_backend(backend):
        r, _ = jobs.sample(rot, trans, ka, kb, alpha)
    ref = quat.slerp(rot[ka].astype(np.float64), rot[kb].astype(np.float64), alpha[:, None].astype(np.float64))
    err = np.minimum(np.abs(r - ref).max(-1), np.abs(r + ref).max(-1))
    assert err.max() < 4e-7
    assert np.allclose(np.linalg.norm(r, axis=-1), 1, atol=3e-7)


@needs_numba
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_sample_numba_equals_numpy(seed):
    rng = np.random.default_rng(seed)
    rot, trans = bank(rng, k=8, n=int(rng.integers(1, 40)))
    c = 25
    ka, kb = rng.integers(0, 8, c), rng.integers(0, 8, c)
    alpha = rng.random(c).astype(np.float32)
    with jobs.use_backend("numba"):
        r1, t1 = jobs.sample(rot, trans, ka, kb, alpha)
    with jobs.use_backend("numpy"):
        r2, t2 = jobs.sample(rot, trans, ka, kb, alpha)
    assert np.abs(r1 - r2).max() < 1e-6
    assert np.abs(t1 - t2).max() < 1e-5


@pytest.mark.parametrize("backend", BACKENDS)
def test_sample_endpoints_shortest_arc_and_antipodes(backend):
    rng = np.random.default_rng(1)
    rot, trans = bank(rng, k=4, n=5)
    rot[1] = -rot[0]                                    # same rotations, opposite signs
    rot[3] = rot[2]
    with jobs.use_backend(backend):
        r0, t0 = jobs.sample(rot, trans, np.array([0, 2]), np.array([3, 1]), np.array([0.0, 1.0], np.float32))
        assert np.allclose(r0[0], rot[0], atol=3e-7) and np.allclose(t0[0], trans[0])
        assert same_rotation(r0[1], rot[1], 3e-7) and np.allclose(t0[1], trans[1])
        # q and -q: every alpha gives the same rotation (the short way round is no motion)
        r, _ = jobs.sample(rot, trans, np.zeros(5, int), np.ones(5, int), np.linspace(0, 1, 5).astype(np.float32))
        assert all(same_rotation(r[i], rot[0], 1e-6) for i in range(5))
        # flipping the sign of key b never changes the result
        flipped = rot.copy()
        flipped[2] = -rot[3]
        a1, _ = jobs.sample(rot, trans, np.array([0]), np.array([3]), np.array([0.3], np.float32))
        a2, _ = jobs.sample(flipped, trans, np.array([0]), np.array([2]), np.array([0.3], np.float32))
        assert np.allclose(a1, a2, atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_sample_single_character_and_out_arrays(backend):
    rng = np.random.default_rng(2)
    rot, trans = bank(rng, k=6, n=9)
    ka, kb, al = np.array([1, 4]), np.array([2, 5]), np.array([0.25, 0.75], np.float32)
    with jobs.use_backend(backend):
        r, t = jobs.sample(rot, trans, ka, kb, al)
        r1, t1 = jobs.sample(rot, trans, 4, 5, 0.75)
        assert r1.shape == (9, 4) and t1.shape == (9, 3)
        assert np.array_equal(r1, r[1]) and np.array_equal(t1, t[1])
        o_r, o_t = np.empty((2, 9, 4), np.float32), np.empty((2, 9, 3), np.float32)
        rr, tt = jobs.sample(rot, trans, ka, kb, al, out_rot=o_r, out_trans=o_t)
        assert rr is o_r and tt is o_t and np.array_equal(o_r, r)
        # strided outputs and inputs work too
        big = np.zeros((2, 9, 8), np.float32)
        jobs.sample(rot[:, :, :], trans, ka, kb, al, out_rot=big[:, :, :4], out_trans=o_t)
        assert np.array_equal(big[:, :, :4], r) and not big[:, :, 4:].any()
        jobs.sample(np.asfortranarray(rot), trans[::1], ka.astype(np.int32), kb.astype(np.int32), al,
                    out_rot=o_r, out_trans=o_t)
        assert np.allclose(o_r, r, atol=1e-7)


@pytest.mark.parametrize("backend", BACKENDS)
def test_sample_rejects_bad_input(backend):
    rng = np.random.default_rng(3)
    rot, trans = bank(rng, k=4, n=3)
    one, a = np.array([0]), np.array([0.5], np.float32)
    with jobs.use_backend(backend):
        with pytest.raises(JobError, match="float32"):
            jobs.sample(rot.astype(np.float64), trans, one, one, a)
        with pytest.raises(JobError, match="translations"):
            jobs.sample(rot, trans[:, :2], one, one, a)
        with pytest.raises(JobError, match=r"key_b\[1\] = 4"):
            jobs.sample(rot, trans, np.array([0, 1]), np.array([1, 4]), np.array([0.5, 0.5], np.float32))
        with pytest.raises(JobError, match=r"key_a\[0\] = -1"):
            jobs.sample(rot, trans, np.array([-1]), one, a)
        with pytest.raises(JobError, match="alpha"):
            jobs.sample(rot, trans, one, one, np.array([1.5], np.float32))
        with pytest.raises(JobError, match="alpha"):
            jobs.sample(rot, trans, one, one, np.array([np.nan], np.float32))
        with pytest.raises(JobError, match="integers"):
            jobs.sample(rot, trans, np.array([0.0]), one, a)
        with pytest.raises(JobError, match="shape"):
            jobs.sample(rot, trans, one, np.array([0, 1]), a)
        with pytest.raises(JobError, match="out_rot"):
            jobs.sample(rot, trans, one, one, a, out_rot=np.empty((1, 3, 3), np.float32))
        with pytest.raises(JobError, match="read-only"):
            ro = np.empty((1, 3, 4), np.float32)
            ro.flags.writeable = False
            jobs.sample(rot, trans, one, one, a, out_rot=ro)


# --------------------------------------------------------------------------------------
# locate
# --------------------------------------------------------------------------------------
def test_locate_clamps_and_interpolates():
    kt = np.array([0.0, 1.0, 3.0])
    a, b, al = jobs.locate(kt, np.array([-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 9.0]))
    assert a.tolist() == [0, 0, 0, 1, 1, 2, 2]
    assert b.tolist() == [1, 1, 1, 2, 2, 2, 2]
    assert np.allclose(al, [0, 0, 0.5, 0, 0.5, 0, 0])
    assert al.dtype == np.float32 and a.dtype == np.int64
    a, b, al = jobs.locate(kt, 2.0, offset=10)
    assert (int(a), int(b), float(al)) == (11, 12, 0.5)
    a, b, al = jobs.locate(np.array([0.5]), np.array([0.0, 7.0]))
    assert a.tolist() == [0, 0] and b.tolist() == [0, 0] and not al.any()


def test_locate_loops_after_loop_end():
    kt = np.arange(11, dtype=np.float64) * 0.1           # keys at 0.0 .. 1.0
    t = np.array([0.1, 0.8, 0.85, 1.05, 1.25])
    a, b, al = jobs.locate(kt, t, loop=(0.4, 0.8))
    # up to 0.8 plays straight; after it, wraps into [0.4, 0.8)
    wrapped = np.array([0.1, 0.8, 0.45, 0.65, 0.45])
    a2, b2, al2 = jobs.locate(kt, wrapped)
    assert a.tolist() == a2.tolist() and b.tolist() == b2.tolist()
    assert np.allclose(al, al2, atol=1e-5)


def test_locate_rejects_bad_input():
    with pytest.raises(JobError, match="increasing"):
        jobs.locate(np.array([0.0, 0.0, 1.0]), np.array([0.5]))
    with pytest.raises(JobError, match="key_times"):
        jobs.locate(np.array([]), np.array([0.5]))
    with pytest.raises(JobError, match="loop"):
        jobs.locate(np.array([0.0, 1.0]), np.array([0.5]), loop=(0.8, 0.2))
    with pytest.raises(JobError, match="finite"):
        jobs.locate(np.array([0.0, 1.0]), np.array([np.nan]))


def test_locate_feeds_sample():
    rng = np.random.default_rng(4)
    rot, trans = bank(rng, k=5, n=4)
    kt = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    ka, kb, al = jobs.locate(kt, np.array([0.05, 0.4, 0.25]))
    r, t = jobs.sample(rot, trans, ka, kb, al)
    assert np.allclose(t[1], trans[4]) and np.allclose(t[2], (trans[2] + trans[3]) / 2, atol=1e-5)


# --------------------------------------------------------------------------------------
# blend
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), per_node=st.booleans())
def test_blend_matches_reference_and_backends_agree(backend, seed, per_node):
    rng = np.random.default_rng(seed)
    l, c, n = 3, 4, 5
    rot = rand_quats(rng, (l, c, n))
    trans = rng.normal(size=(l, c, n, 3)).astype(np.float32)
    w = rng.random((l, c, n) if per_node else (l, c)).astype(np.float32)
    with jobs.use_backend(backend):
        r, t = jobs.blend(rot, trans, w)
    wn = w if per_node else np.broadcast_to(w[:, :, None], (l, c, n))
    wn = wn / wn.sum(0)
    sign = np.where(np.sum(rot * rot[:1], -1) < 0, -1.0, 1.0)
    q = np.sum((wn * sign)[..., None] * rot, 0)
    assert np.allclose(r, q / np.linalg.norm(q, axis=-1, keepdims=True), atol=1e-5)
    assert np.allclose(t, np.sum(wn[..., None] * trans, 0), atol=1e-5)
    if "numba" in BACKENDS and backend == "numpy":
        with jobs.use_backend("numba"):
            r2, t2 = jobs.blend(rot, trans, w)
        assert np.abs(r - r2).max() < 1e-6 and np.abs(t - t2).max() < 1e-5


@pytest.mark.parametrize("backend", BACKENDS)
def test_blend_hemisphere_zero_weights_and_single(backend):
    rng = np.random.default_rng(5)
    q = rand_quats(rng, (1, 2, 3))
    rot = np.concatenate([q, -q])                   # the same pose, opposite signs
    trans = rng.normal(size=(2, 2, 3, 3)).astype(np.float32)
    trans[1] = trans[0]
    with jobs.use_backend(backend):
        r, t = jobs.blend(rot, trans, np.array([[0.5, 0.5], [0.5, 0.5]], np.float32))
        assert np.allclose(r, q[0], atol=1e-6)         # without the flip they would cancel
        r, t = jobs.blend(rot, trans, np.zeros((2, 2), np.float32))
        assert np.array_equal(r, rot[0]) and np.array_equal(t, trans[0])
        r, _ = jobs.blend(rot, trans, np.array([[0.0, 0.0], [2.0, 3.0]], np.float32))
        assert same_rotation(r, rot[1], 1e-6)
        # single character: (L,N,4) poses, (L,) or (L,N) weights
        r1, t1 = jobs.blend(rot[:, 1], trans[:, 1], np.array([1.0, 1.0]))
        assert r1.shape == (3, 4) and np.allclose(r1, q[0, 1], atol=1e-6)
        r1, t1 = jobs.blend(rot[:, 1], trans[:, 1], np.ones((2, 3)))
        assert np.allclose(t1, trans[0, 1], atol=1e-6)
        with pytest.raises(JobError, match=">= 0"):
            jobs.blend(rot, trans, np.array([[1.0, -1.0], [0.5, 0.5]]))
        with pytest.raises(JobError, match="weights"):
            jobs.blend(rot, trans, np.ones((2, 5)))
        with pytest.raises(JobError, match="poses_trans"):
            jobs.blend(rot, trans[:1], np.ones((2, 2)))


# --------------------------------------------------------------------------------------
# local_to_model
# --------------------------------------------------------------------------------------
def _fk_inputs(rng: np.random.Generator, n: int, c: int, with_root: bool, max_roots: int):
    """Random parents (1..max_roots roots), local poses and (optionally) root placements."""
    parents = rand_parents(rng, n, roots=int(rng.integers(1, max_roots + 1)))
    lr = rand_quats(rng, (c, n))
    lt = rng.normal(scale=3, size=(c, n, 3)).astype(np.float32)
    rr = rand_quats(rng, (c,)) if with_root else None
    rt = rng.normal(size=(c, 3)).astype(np.float32) if with_root else None
    return parents, lr, lt, rr, rt


@pytest.mark.parametrize("backend", BACKENDS)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40), c=st.integers(1, 6), with_root=st.booleans())
def test_local_to_model_matches_reference(backend, seed, n, c, with_root):
    parents, lr, lt, rr, rt = _fk_inputs(np.random.default_rng(seed), n, c, with_root, max_roots=2)
    with jobs.use_backend(backend):
        out = jobs.local_to_model(parents, lr, lt, root_rot=rr, root_trans=rt, want_matrices=True)
    wr, wp = fk_reference(parents, lr, lt, rr, rt)
    assert np.abs(out.rot - wr).max() < 2e-5
    assert np.abs(out.pos - wp).max() < 1e-4 * max(1.0, float(np.abs(wp).max()))
    assert out.mat.shape == (c, n, 4, 4) and out.mat.dtype == np.float32
    assert np.allclose(out.mat[..., :3, :3], quat.to_matrix(out.rot), atol=1e-5)
    assert np.array_equal(out.mat[..., :3, 3], out.pos)
    assert np.array_equal(out.mat[..., 3, :], np.broadcast_to([0, 0, 0, 1], (c, n, 4)))


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40), c=st.integers(1, 4), with_root=st.booleans())
def test_local_to_model_numpy_levels_equal_node_by_node(seed, n, c, with_root):
    """The numpy path composes a whole skeleton level per step; node by node, with the
    same float32 operations, gives the same bits (and roots anywhere in the order)."""
    parents, lr, lt, rr, rt = _fk_inputs(np.random.default_rng(seed), n, c, with_root, max_roots=3)
    wr, wp = np.empty_like(lr), np.empty_like(lt)
    for i, p in enumerate(parents.tolist()):
        if p >= 0:
            wr[:, i] = quat.mul(wr[:, p], lr[:, i])
            wp[:, i] = wp[:, p] + quat.rotate(wr[:, p], lt[:, i])
        elif with_root:
            wr[:, i] = quat.mul(rr, lr[:, i])
            wp[:, i] = rt + quat.rotate(rr, lt[:, i])
        else:
            wr[:, i], wp[:, i] = lr[:, i], lt[:, i]
    with jobs.use_backend("numpy"):
        out = jobs.local_to_model(parents, lr, lt, root_rot=rr, root_trans=rt)
    assert np.array_equal(out.rot, wr) and np.array_equal(out.pos, wp)


@needs_numba
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_local_to_model_numba_equals_numpy(seed):
    rng = np.random.default_rng(seed)
    n, c = 36, 9
    parents = rand_parents(rng, n)
    lr, lt = rand_quats(rng, (c, n)), rng.normal(size=(c, n, 3)).astype(np.float32)
    rr = rand_quats(rng, (c,))
    res = []
    for b in ("numba", "numpy"):
        with jobs.use_backend(b):
            res.append(jobs.local_to_model(parents, lr, lt, root_rot=rr, want_matrices=True))
    for x, y in zip(res[0], res[1], strict=True):
        assert np.abs(x - y).max() < 1e-5


@needs_numba
@pytest.mark.parametrize("with_root", [False, True])
def test_local_to_model_blocked_kernel_equals_scalar_kernel(with_root):
    """Many characters go through the kernel vectorised over characters (blocks of 16,
    here with a partial last block); it must match the per-character kernel exactly."""
    from meteor_anim.runtime import _kernels
    rng = np.random.default_rng(12)
    n, c = 36, 2 * _kernels.FK_BLOCK + 5
    parents = rand_parents(rng, n, roots=2)
    lr, lt = rand_quats(rng, (c, n)), rng.normal(size=(c, n, 3)).astype(np.float32)
    rr = rand_quats(rng, (c,)) if with_root else None
    rt = rng.normal(size=(c, 3)).astype(np.float32) if with_root else None
    with jobs.use_backend("numba"):
        batched = jobs.local_to_model(parents, lr, lt, root_rot=rr, root_trans=rt, want_matrices=True)
        for i in (0, 17, c - 1):                  # one at a time: the scalar kernel
            one = jobs.local_to_model(parents, lr[i], lt[i], root_rot=None if rr is None else rr[i],
                                      root_trans=None if rt is None else rt[i], want_matrices=True)
            # Same arithmetic; with FMA contraction the two kernels may round a few float32 ulps apart.
            assert np.allclose(one.rot, batched.rot[i], rtol=0, atol=4e-6)
            assert np.allclose(one.pos, batched.pos[i], rtol=0, atol=4e-5)   # positions up to ~40 units
            assert np.allclose(one.mat, batched.mat[i], rtol=0, atol=4e-5)
    wr, wp = fk_reference(parents, lr, lt, rr, rt)
    assert np.abs(batched.rot - wr).max() < 2e-5 and np.abs(batched.pos - wp).max() < 1e-4


@pytest.mark.parametrize("backend", BACKENDS)
def test_local_to_model_single_roots_and_outputs(backend):
    rng = np.random.default_rng(6)
    parents = np.array([-1, 0, 1, 0, -1], np.int32)
    lr, lt = rand_quats(rng, (3, 5)), rng.normal(size=(3, 5, 3)).astype(np.float32)
    with jobs.use_backend(backend):
        full = jobs.local_to_model(parents, lr, lt)
        assert full.mat is None
        one = jobs.local_to_model(parents, lr[2], lt[2], want_matrices=True)
        assert one.rot.shape == (5, 4) and one.mat.shape == (5, 4, 4)
        assert np.array_equal(one.rot, full.rot[2]) and np.array_equal(one.pos, full.pos[2])
        # a root transform moves the whole character rigidly
        q = quat.from_axis_angle(np.array([0.0, 0, 1]), 0.7).astype(np.float32)
        shift = np.array([10.0, -2.0, 3.0], np.float32)
        moved = jobs.local_to_model(parents, lr, lt, root_rot=q, root_trans=shift)
        assert np.allclose(moved.pos, quat.rotate(q, full.pos) + shift, atol=1e-4)
        only_t = jobs.local_to_model(parents, lr, lt, root_trans=np.tile(shift, (3, 1)))
        assert np.allclose(only_t.pos, full.pos + shift, atol=1e-5)
        o = [np.empty((3, 5, 4), np.float32), np.empty((3, 5, 3), np.float32), np.empty((3, 5, 4, 4), np.float32)]
        res = jobs.local_to_model(parents, lr, lt, out_rot=o[0], out_pos=o[1], out_mat=o[2])
        assert res.rot is o[0] and res.pos is o[1] and res.mat is o[2]


@pytest.mark.parametrize("backend", BACKENDS)
def test_local_to_model_rejects_bad_input(backend):
    lr, lt = quat.identity((2, 3)), np.zeros((2, 3, 3), np.float32)
    with jobs.use_backend(backend):
        with pytest.raises(JobError, match=r"parents\[1\] = 1"):
            jobs.local_to_model(np.array([-1, 1, 0]), lr, lt)
        with pytest.raises(JobError, match=r"parents\[2\] = -2"):
            jobs.local_to_model(np.array([-1, 0, -2]), lr, lt)
        with pytest.raises(JobError, match="parents"):
            jobs.local_to_model(np.array([-1, 0]), lr, lt)
        with pytest.raises(JobError, match="local_trans"):
            jobs.local_to_model(np.array([-1, 0, 0]), lr, lt[:, :2])
        with pytest.raises(JobError, match="float32"):
            jobs.local_to_model(np.array([-1, 0, 0]), lr.astype(np.float64), lt)
        with pytest.raises(JobError, match="root_rot"):
            jobs.local_to_model(np.array([-1, 0, 0]), lr, lt, root_rot=np.zeros((3, 4)))
        with pytest.raises(JobError, match="out_mat"):
            jobs.local_to_model(np.array([-1, 0, 0]), lr, lt, out_mat=np.zeros((2, 3, 4, 4)))


@needs_numba
def test_tick_allocates_nothing_after_warm_up():
    """sample + local_to_model with out= arrays: no array is allocated per tick."""
    rng = np.random.default_rng(7)
    c, n = 1000, 36
    rot, trans = bank(rng, k=50, n=n)
    parents = rand_parents(rng, n)
    ka = rng.integers(0, 49, c)
    kb = ka + 1
    al = rng.random(c).astype(np.float32)
    lr, lt = np.empty((c, n, 4), np.float32), np.empty((c, n, 3), np.float32)
    wr, wp = np.empty((c, n, 4), np.float32), np.empty((c, n, 3), np.float32)
    wm = np.empty((c, n, 4, 4), np.float32)

    def tick():
        jobs.sample(rot, trans, ka, kb, al, out_rot=lr, out_trans=lt)
        jobs.local_to_model(parents, lr, lt, out_rot=wr, out_pos=wp, out_mat=wm)

    before, now, peak = _traced_tick(tick)
    # numba's dispatch and the result tuples create ~1 KB of small Python objects, but
    # no array: the smallest per-tick array here, one (C,) float32, would be 4000 bytes
    assert peak - before < 3000
    assert now - before <= 0


# --------------------------------------------------------------------------------------
# sample_to_model (fused sample + local_to_model)
# --------------------------------------------------------------------------------------
def separate_jobs(parents, rot, trans, ka, kb, al, rr=None, rt=None):
    lr, lt = jobs.sample(rot, trans, ka, kb, al)
    return (lr, lt), jobs.local_to_model(parents, lr, lt, root_rot=rr, root_trans=rt)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("c", [1, 15, 16, 2 * 16 + 5, 200])
@pytest.mark.parametrize("roots", ["none", "both", "rot", "trans", "shared"])
def test_sample_to_model_equals_separate_jobs(backend, c, roots):
    """Fused == sample then local_to_model, on each backend (numba: bit for bit)."""
    rng = np.random.default_rng(40 + c)
    n, k = 36, 30
    rot, trans = bank(rng, k=k, n=n)
    rot[rng.random((k, n)) < 0.3] *= -1                      # keys in both hemispheres
    parents = rand_parents(rng, n, roots=2)
    ka = rng.integers(0, k, c)
    kb = rng.integers(0, k, c)
    al = rng.random(c).astype(np.float32)
    al[: c // 4] = rng.choice([0.0, 0.5, 1.0], c // 4)
    rr = rand_quats(rng, (c,)) if roots in ("both", "rot") else None
    rt = rng.normal(size=(c, 3)).astype(np.float32) if roots in ("both", "trans") else None
    if roots == "shared":
        rr, rt = rand_quats(rng, ()), np.array([1.0, -2.0, 3.0])
    with jobs.use_backend(backend):
        (lr, lt), sep = separate_jobs(parents, rot, trans, ka, kb, al, rr, rt)
        fused = jobs.sample_to_model(parents, rot, trans, ka, kb, al, root_rot=rr, root_trans=rt)
        o_lr, o_lt = np.full((c, n, 4), np.nan, np.float32), np.full((c, n, 3), np.nan, np.float32)
        with_local = jobs.sample_to_model(parents, rot, trans, ka, kb, al, root_rot=rr, root_trans=rt,
                                          out_local_rot=o_lr, out_local_trans=o_lt)
    assert isinstance(fused, jobs.ModelPose) and fused.mat is None
    assert fused.rot.shape == (c, n, 4) and fused.pos.shape == (c, n, 3) and fused.rot.dtype == np.float32
    if backend == "numba" and c >= 16:
        # the same operations in the same order as sample + the blocked FK kernel: identical
        assert np.array_equal(fused.rot, sep.rot) and np.array_equal(fused.pos, sep.pos)
    elif backend == "numba":
        # below a block local_to_model takes its scalar kernel, whose multiply-adds LLVM may
        # fuse differently from the vector lanes: a float32 rounding apart
        assert np.abs(fused.rot - sep.rot).max() <= 3e-7 and np.allclose(fused.pos, sep.pos, rtol=1e-6, atol=1e-5)
    else:
        assert np.allclose(fused.rot, sep.rot, atol=1e-6) and np.allclose(fused.pos, sep.pos, atol=1e-5)
    assert np.array_equal(with_local.rot, fused.rot) and np.array_equal(with_local.pos, fused.pos)
    assert np.array_equal(o_lr, lr) and np.array_equal(o_lt, lt)


@needs_numba
@pytest.mark.parametrize("seed", range(3))
def test_sample_to_model_numba_equals_numpy(seed):
    rng = np.random.default_rng(seed)
    n, k, c = 36, 25, 50
    rot, trans = bank(rng, k=k, n=n)
    parents = rand_parents(rng, n)
    ka, kb = rng.integers(0, k, c), rng.integers(0, k, c)
    al = rng.random(c).astype(np.float32)
    rr, rt = rand_quats(rng, (c,)), rng.normal(size=(c, 3)).astype(np.float32)
    res = {}
    for b in ("numba", "numpy"):
        with jobs.use_backend(b):
            res[b] = jobs.sample_to_model(parents, rot, trans, ka, kb, al, root_rot=rr, root_trans=rt)
    assert same_rotation(res["numba"].rot, res["numpy"].rot, 2e-6)
    assert np.abs(res["numba"].pos - res["numpy"].pos).max() < 1e-4
    wr, wp = fk_reference(parents, *jobs.sample(rot, trans, ka, kb, al), rr, rt)
    assert same_rotation(res["numba"].rot, wr, 2e-5) and np.abs(res["numba"].pos - wp).max() < 1e-4


@pytest.mark.parametrize("backend", BACKENDS)
def test_sample_to_model_single_character_and_out_arrays(backend):
    rng = np.random.default_rng(8)
    n, k, c = 9, 12, 20
    rot, trans = bank(rng, k=k, n=n)
    parents = rand_parents(rng, n)
    ka, kb = rng.integers(0, k, c), rng.integers(0, k, c)
    al = rng.random(c).astype(np.float32)
    o_r, o_p = np.empty((c, n, 4), np.float32), np.empty((c, n, 3), np.float32)
    o_lr = np.empty((c, n, 4), np.float32)
    with jobs.use_backend(backend):
        res = jobs.sample_to_model(parents, rot, trans, ka, kb, al, out_rot=o_r, out_pos=o_p, out_local_rot=o_lr)
        assert res.rot is o_r and res.pos is o_p
        (lr, _), sep = separate_jobs(parents, rot, trans, ka, kb, al)
        assert np.allclose(o_lr, lr, atol=1e-7)          # only the local rotation asked for
        for i in (0, 7, c - 1):
            one = jobs.sample_to_model(parents, rot, trans, int(ka[i]), int(kb[i]), float(al[i]),
                                       root_rot=quat.IDENTITY, root_trans=np.zeros(3))
            assert one.rot.shape == (n, 4) and one.pos.shape == (n, 3) and one.mat is None
            assert np.allclose(one.rot, sep.rot[i], atol=1e-6) and np.allclose(one.pos, sep.pos[i], atol=1e-5)
        s_r, s_p, s_lt = np.empty((n, 4), np.float32), np.empty((n, 3), np.float32), np.empty((n, 3), np.float32)
        one = jobs.sample_to_model(parents, rot, trans, 3, 4, 0.25, out_rot=s_r, out_pos=s_p, out_local_trans=s_lt)
        assert one.rot is s_r and one.pos is s_p
        assert np.allclose(s_lt, trans[3] + np.float32(0.25) * (trans[4] - trans[3]), atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_sample_to_model_rejects_bad_input(backend):
    rng = np.random.default_rng(3)
    rot, trans = bank(rng, k=4, n=3)
    par = np.array([-1, 0, 0])
    one, a = np.array([0]), np.array([0.5], np.float32)
    with jobs.use_backend(backend):
        with pytest.raises(JobError, match="float32"):
            jobs.sample_to_model(par, rot.astype(np.float64), trans, one, one, a)
        with pytest.raises(JobError, match="translations"):
            jobs.sample_to_model(par, rot, trans[:, :2], one, one, a)
        with pytest.raises(JobError, match="parents"):
            jobs.sample_to_model(np.array([-1, 0]), rot, trans, one, one, a)
        with pytest.raises(JobError, match="integers"):
            jobs.sample_to_model(par.astype(np.float32), rot, trans, one, one, a)
        with pytest.raises(JobError, match=r"parents\[1\] = 1"):
            jobs.sample_to_model(np.array([-1, 1, 0]), rot, trans, one, one, a)
        with pytest.raises(JobError, match=r"parents\[2\] = -2"):
            jobs.sample_to_model(np.array([-1, 0, -2]), rot, trans, one, one, a)
        with pytest.raises(JobError, match=r"key_b\[1\] = 4"):
            jobs.sample_to_model(par, rot, trans, np.array([0, 1]), np.array([1, 4]), np.array([0.5, 0.5]))
        with pytest.raises(JobError, match=r"key_a\[0\] = -1"):
            jobs.sample_to_model(par, rot, trans, np.array([-1]), one, a)
        with pytest.raises(JobError, match="alpha"):
            jobs.sample_to_model(par, rot, trans, one, one, np.array([np.nan], np.float32))
        with pytest.raises(JobError, match="integers"):
            jobs.sample_to_model(par, rot, trans, np.array([0.0]), one, a)
        with pytest.raises(JobError, match="shape"):
            jobs.sample_to_model(par, rot, trans, one, np.array([0, 1]), a)
        with pytest.raises(JobError, match="scalars"):
            jobs.sample_to_model(par, rot, trans, 0, one, a)
        with pytest.raises(JobError, match="root_rot"):
            jobs.sample_to_model(par, rot, trans, one, one, a, root_rot=np.zeros((2, 4)))
        with pytest.raises(JobError, match="root_trans"):
            jobs.sample_to_model(par, rot, trans, 0, 0, 0.5, root_trans=np.zeros((1, 3)))
        with pytest.raises(JobError, match="out_pos"):
            jobs.sample_to_model(par, rot, trans, one, one, a, out_pos=np.empty((1, 3, 4), np.float32))
        with pytest.raises(JobError, match="out_local_trans"):
            jobs.sample_to_model(par, rot, trans, one, one, a, out_local_trans=np.empty((1, 3, 3)))
        with pytest.raises(JobError, match="read-only"):
            ro = np.empty((1, 3, 4), np.float32)
            ro.flags.writeable = False
            jobs.sample_to_model(par, rot, trans, one, one, a, out_local_rot=ro)


@needs_numba
def test_fused_tick_allocates_nothing_after_warm_up():
    """sample_to_model with out= arrays: no array is allocated per tick."""
    rng = np.random.default_rng(9)
    c, n = 1000, 36
    rot, trans = bank(rng, k=50, n=n)
    parents = rand_parents(rng, n)
    ka = rng.integers(0, 49, c)
    kb = ka + 1
    al = rng.random(c).astype(np.float32)
    rr = rand_quats(rng, (c,))
    wr, wp = np.empty((c, n, 4), np.float32), np.empty((c, n, 3), np.float32)
    lr, lt = np.empty((c, n, 4), np.float32), np.empty((c, n, 3), np.float32)

    def tick():
        jobs.sample_to_model(parents, rot, trans, ka, kb, al, out_rot=wr, out_pos=wp)
        jobs.sample_to_model(parents, rot, trans, ka, kb, al, root_rot=rr, out_rot=wr, out_pos=wp,
                             out_local_rot=lr, out_local_trans=lt)

    before, now, peak = _traced_tick(tick)
    # only numba's small call objects (~0.7 KB a call); one (C,3) root array would be 12000 bytes
    assert peak - before < 3000
    assert now - before <= 0


# --------------------------------------------------------------------------------------
# skinning
# --------------------------------------------------------------------------------------
def rand_skin(rng: np.random.Generator, v: int, k: int, b: int):
    pos = rng.normal(scale=10, size=(v, 3)).astype(np.float32)
    nrm = rng.normal(size=(v, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    idx = rng.integers(0, b, (v, k)).astype(np.int32)
    w = rng.random((v, k)).astype(np.float32)
    w[rng.random((v, k)) < 0.3] = 0
    return pos, nrm, idx, w


def rand_rigid(rng: np.random.Generator, shape) -> np.ndarray:
    m = np.zeros(tuple(shape) + (4, 4), np.float32)
    m[..., :3, :3] = quat.to_matrix(rand_quats(rng, shape))
    m[..., :3, 3] = rng.normal(scale=5, size=tuple(shape) + (3,))
    m[..., 3, 3] = 1
    return m


def skin_reference(pos, nrm, idx, w, mats):
    w = w.astype(np.float64)
    s = w.sum(1, keepdims=True)
    w = np.where(s > 0, w / np.where(s > 0, s, 1), 0)
    w[s[:, 0] <= 0, 0] = 1
    blended = np.einsum("vk,cvkij->cvij", w, mats.astype(np.float64)[:, idx])
    p = np.einsum("cvij,vj->cvi", blended[..., :3, :3], pos) + blended[..., :3, 3]
    n = np.einsum("cvij,vj->cvi", blended[..., :3, :3], nrm)
    return p, n / np.linalg.norm(n, axis=-1, keepdims=True)


@pytest.mark.parametrize("backend", BACKENDS)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 9), c=st.sampled_from([1, 3, 8, 21]))
def test_skin_matches_reference_for_any_influence_count(backend, seed, k, c):
    rng = np.random.default_rng(seed)
    v, b = 70, 6
    pos, nrm, idx, w = rand_skin(rng, v, k, b)
    w[:3] = 0                                        # rows without weight: bound to their first index
    mats = rand_rigid(rng, (c, b))
    with jobs.use_backend(backend):
        p, n = jobs.skin(pos, nrm, idx, w, mats)
    rp, rn = skin_reference(pos, nrm, idx, w, mats)
    assert p.shape == (c, v, 3) and p.dtype == np.float32
    assert np.abs(p - rp).max() < 1e-4
    assert np.abs(n - rn).max() < 1e-4
    assert np.allclose(np.linalg.norm(n, axis=-1), 1, atol=1e-5)
    first = mats[:, idx[:3, 0]]                      # (C,3,4,4)
    assert np.allclose(p[:, :3], np.einsum("cvij,vj->cvi", first[..., :3, :3], pos[:3]) + first[..., :3, 3],
                       atol=1e-4)


@needs_numba
@pytest.mark.parametrize("c", [1, 7, 8, 40])
def test_skin_numba_kernels_equal_numpy(c):
    rng = np.random.default_rng(c)
    pos, nrm, idx, w = rand_skin(rng, 133, 5, 11)
    mats = rand_rigid(rng, (c, 11))
    with jobs.use_backend("numba"):
        p1, n1 = jobs.skin(pos, nrm, idx, w, mats)
        q1, none = jobs.skin(pos, None, idx, w, mats)
    with jobs.use_backend("numpy"):
        p2, n2 = jobs.skin(pos, nrm, idx, w, mats)
    assert none is None and np.array_equal(p1, q1)
    assert np.abs(p1 - p2).max() < 1e-4 and np.abs(n1 - n2).max() < 1e-5


@pytest.mark.parametrize("backend", BACKENDS)
def test_skin_weights_are_normalised_single_and_out(backend):
    rng = np.random.default_rng(8)
    pos, nrm, idx, w = rand_skin(rng, 20, 3, 4)
    mats = rand_rigid(rng, (2, 4))
    with jobs.use_backend(backend):
        p, n = jobs.skin(pos, nrm, idx, w, mats)
        p3, n3 = jobs.skin(pos, nrm, idx, 3 * w, mats)
        assert np.allclose(p, p3, atol=1e-4) and np.allclose(n, n3, atol=1e-5)
        ps, ns = jobs.skin(pos, nrm, idx, w, mats[1])
        assert ps.shape == (20, 3) and np.allclose(ps, p[1], atol=1e-5)
        o_p, o_n = np.empty((2, 20, 3), np.float32), np.empty((2, 20, 3), np.float32)
        rp, rn = jobs.skin(pos, nrm, idx, w, mats, out_pos=o_p, out_nrm=o_n)
        assert rp is o_p and rn is o_n
        # one influence per vertex, given as (V,) vectors
        p1, _ = jobs.skin(pos, None, idx[:, 0], np.ones(20), mats)
        sel = mats[0][idx[:, 0]]
        assert np.allclose(p1[0], np.einsum("vij,vj->vi", sel[:, :3, :3], pos) + sel[:, :3, 3], atol=1e-4)


@pytest.mark.parametrize("backend", BACKENDS)
def test_skin_rejects_bad_input(backend):
    rng = np.random.default_rng(9)
    pos, nrm, idx, w = rand_skin(rng, 10, 2, 3)
    mats = rand_rigid(rng, (2, 3))
    with jobs.use_backend(backend):
        bad = idx.copy()
        bad[4, 1] = 3
        w2 = w.copy()
        w2[4, 1] = 0.5
        with pytest.raises(JobError, match=r"bone_indices\[4\]"):
            jobs.skin(pos, nrm, bad, w2, mats)
        w2[4, 1] = 0.0                               # an unused index may be anything
        jobs.skin(pos, nrm, bad, w2, mats)
        with pytest.raises(JobError, match=">= 0"):
            jobs.skin(pos, nrm, idx, -w, mats)
        with pytest.raises(JobError, match="float32"):
            jobs.skin(pos, nrm, idx, w, mats.astype(np.float64))
        with pytest.raises(JobError, match="normals"):
            jobs.skin(pos, nrm[:5], idx, w, mats)
        with pytest.raises(JobError, match="bone_weights"):
            jobs.skin(pos, nrm, idx, w[:, :1], mats)
        with pytest.raises(JobError, match="out_pos"):
            jobs.skin(pos, nrm, idx, w, mats, out_pos=np.empty((1, 10, 3), np.float32))


def test_skinning_and_inverse_bind_matrices():
    rng = np.random.default_rng(10)
    rest = rand_rigid(rng, (5,))
    inv = jobs.inverse_bind_matrices(rest)
    assert inv.dtype == np.float32
    assert np.allclose(rest @ inv, np.eye(4), atol=1e-5)
    world = rand_rigid(rng, (3, 5))
    sm = jobs.skinning_matrices(world, inv)
    assert np.allclose(sm, world @ inv, atol=1e-5)
    # at rest, skinning leaves the mesh where it is
    pos, nrm, idx, w = rand_skin(rng, 30, 4, 5)
    p, n = jobs.skin(pos, nrm, idx, w, jobs.skinning_matrices(rest, inv))
    assert np.allclose(p, pos, atol=1e-4) and np.allclose(n, nrm, atol=1e-5)
    # picking bones out of a larger node set
    nodes = np.array([4, 0, 2])
    sm2 = jobs.skinning_matrices(world, inv[:3], nodes=nodes)
    assert np.allclose(sm2, world[:, nodes] @ inv[:3], atol=1e-5)
    with pytest.raises(JobError, match="nodes="):
        jobs.skinning_matrices(world, inv[:3])
    with pytest.raises(JobError, match="singular"):
        jobs.inverse_bind_matrices(np.zeros((2, 4, 4)))


def _real_mesh():
    """The P0 mesh through the project's .skc reader (skip if it is not there yet)."""
    from tests.conftest import real_file
    path = real_file("p0.skc")
    try:
        from meteor_anim.formats import skc
    except ImportError:
        pytest.skip("meteor_anim.formats.skc not available")
    skin = skc.parse(path.read_bytes(), path).skins[0]
    return (skin.vertices.astype(np.float32), skin.influence_bones, skin.influence_weights.astype(np.float32),
            int(skin.influence_bones.max()) + 1)


@pytest.mark.parametrize("backend", BACKENDS)
def test_skin_real_p0_mesh(backend):
    pos, idx, w, b = _real_mesh()
    assert pos.shape[0] == 1290
    rng = np.random.default_rng(11)
    # every bone moved by the same rigid transform: the mesh moves rigidly with it
    m = rand_rigid(rng, (1,))[0]
    mats = np.broadcast_to(m, (16, b, 4, 4)).copy()
    with jobs.use_backend(backend):
        p, _ = jobs.skin(pos, None, idx, w, mats)
    assert np.allclose(p, np.broadcast_to(pos @ m[:3, :3].T + m[:3, 3], p.shape), atol=1e-3)
    # and per-bone transforms agree with the reference
    mats = rand_rigid(rng, (16, b))
    with jobs.use_backend(backend):
        p, n = jobs.skin(pos, pos / np.linalg.norm(pos, axis=1, keepdims=True), idx, w, mats)
    rp, rn = skin_reference(pos, pos / np.linalg.norm(pos, axis=1, keepdims=True), idx, w, mats)
    assert np.abs(p - rp).max() < 1e-3 and np.abs(n - rn).max() < 1e-4


@pytest.mark.parametrize("env", [{"NUMBA_DISABLE_JIT": "1"}, {"METEOR_ANIM_BACKEND": "numpy"}])
def test_numpy_fallback_is_automatic(env):
    """Without numba (here: JIT disabled) the jobs run on numpy, with the same API."""
    import os
    import subprocess
    import sys
    code = ("import numpy as np; from meteor_anim.runtime import jobs, quat; "
            "r, t = jobs.sample(quat.identity((2, 3)), np.zeros((2, 3, 3), np.float32), 0, 1, 0.5); "
            "w = jobs.local_to_model(np.array([-1, 0, 1]), r, t); "
            "print(jobs.get_backend(), jobs.available_backends(), w.rot.shape)")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, **env}, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[0] == "numpy"
    if "NUMBA_DISABLE_JIT" in env:
        assert "('numpy',)" in out.stdout
