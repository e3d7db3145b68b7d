"""The lane transposes of the fused kernel (LLVM vector IR) against plain numpy indexing."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

numba = pytest.importorskip("numba")
if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
    pytest.skip("numba JIT disabled", allow_module_level=True)

from numba import njit  # noqa: E402

from meteor_anim.runtime._simd import FULL_ARC_DOT, LANES, gather_keys, scatter_lanes, scatter_matrices  # noqa: E402


@njit(cache=False)
def _gather(rot, trans, off, alpha, n, dst, last):  # type: ignore[no-untyped-def]
    return gather_keys(rot, trans, off, alpha, n, dst, last)


@njit(cache=False)
def _matrices(src, out, base, stride, count):  # type: ignore[no-untyped-def]
    scatter_matrices(src, out, base, stride, count)


@njit(cache=False)
def _scatter(src, width, out, base, stride, n, count, last):  # type: ignore[no-untyped-def]
    if width == 3:
        scatter_lanes(src, 3, out, base, stride, n, 3, count, last)
    else:
        scatter_lanes(src, 4, out, base, stride, n, 4, count, last)


def _expected_rows(qa: np.ndarray, qb: np.ndarray, ta: np.ndarray, tb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(11, 16): key a's rotation, key b's, the lerped translation, one lane per column."""
    t = (ta.astype(np.float64) + alpha[:, None].astype(np.float64) * (tb - ta).astype(np.float64)).astype(np.float32)
    return np.concatenate([qa.T, qb.T, t.T]).astype(np.float32)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(1, 30), st.integers(0, 2**32 - 1))
def test_gather_puts_each_lanes_keys_in_rows(k: int, n_nodes: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    rot = rng.normal(size=(k, n_nodes, 4)).astype(np.float32)
    trans = (rng.normal(size=(k, n_nodes, 3)) * 50).astype(np.float32)
    ka, kb = rng.integers(0, k, LANES), rng.integers(0, k, LANES)
    alpha = rng.random(LANES).astype(np.float32)
    n = int(rng.integers(0, n_nodes))
    want = _expected_rows(rot[ka, n], rot[kb, n], trans[ka, n], trans[kb, n], alpha)
    off = np.stack([ka * 4 * n_nodes, kb * 4 * n_nodes, ka * 3 * n_nodes, kb * 3 * n_nodes]).astype(np.int64)
    got = np.full(11 * LANES + 5, np.nan, np.float32)
    _gather(rot.reshape(-1), trans.reshape(-1), off.reshape(-1), alpha, n, got, n == n_nodes - 1)
    assert np.array_equal(got[:8 * LANES].reshape(8, LANES), want[:8])          # moved bits, exactly
    # the lerp is one fused multiply-add: within one float32 rounding of the exact value
    assert np.allclose(got[8 * LANES:11 * LANES].reshape(3, LANES), want[8:], rtol=1e-6, atol=1e-5)
    assert np.isnan(got[11 * LANES:]).all()                                       # nothing past the rows


def _rotated(rng: np.random.Generator, q: np.ndarray, max_deg: float, min_deg: float = 0.0) -> np.ndarray:
    """Each of the unit quaternions ``q`` (M, 4) turned by an angle in [min_deg, max_deg] about a random axis."""
    axis = rng.normal(size=(len(q), 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    half = np.radians(rng.uniform(min_deg, max_deg, len(q))) / 2
    r = np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis], axis=1)
    w1, v1 = r[:, :1], r[:, 1:]
    w2, v2 = q[:, :1], q[:, 1:]
    return np.concatenate([w1 * w2 - (v1 * v2).sum(1, keepdims=True), w1 * v2 + w2 * v1 + np.cross(v1, v2)], axis=1)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["near", "one far", "flipped"]), st.integers(0, 2**32 - 1))
def test_gather_gate_says_whether_every_pair_may_take_the_full_arc(case: str, seed: int) -> None:
    """1 only when all 16 pairs are at most 90 degrees apart (either sign)."""
    rng = np.random.default_rng(seed)
    qa = rng.normal(size=(LANES, 4))
    qa /= np.linalg.norm(qa, axis=1, keepdims=True)
    qb = _rotated(rng, qa, 85.0)                 # well inside the gate (dot >= cos 42.5 deg)
    lane = int(rng.integers(0, LANES))
    if case == "one far":
        qb[lane] = _rotated(rng, qa[lane:lane + 1], 140.0, 95.0)[0]
    elif case == "flipped":
        qb[rng.random(LANES) < 0.5] *= -1        # the other hemisphere is the same rotation
    rot = np.concatenate([qa, qb]).astype(np.float32)[:, None]    # keys: 16 a's, 16 b's; one node
    trans = np.zeros((2 * LANES, 1, 3), np.float32)
    lanes = np.arange(LANES)
    off = np.concatenate([lanes * 4, (LANES + lanes) * 4, lanes * 3, (LANES + lanes) * 3]).astype(np.int64)
    got = np.empty(11 * LANES, np.float32)
    gate = _gather(rot.reshape(-1), trans.reshape(-1), off, np.zeros(LANES, np.float32), 0, got, True)
    assert gate == (1 if case in ("near", "flipped") else 0)
    assert FULL_ARC_DOT == np.float32(np.cos(np.pi / 4))


@settings(max_examples=60, deadline=None)
@given(st.sampled_from([3, 4]), st.integers(1, LANES), st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_scatter_writes_each_lanes_row_and_nothing_else(width: int, count: int, n_nodes: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    chars = count + int(rng.integers(0, 3))          # rows after the block must stay untouched
    out = np.full((chars + 1, n_nodes, width), -7.0, np.float32)
    want = out.copy()
    for n in range(n_nodes):                           # node order, as the kernel stores
        src = rng.normal(size=(width, LANES)).astype(np.float32)
        _scatter(src.reshape(-1), width, out.reshape(-1), 1 * n_nodes * width, n_nodes * width, n, count,
                 n == n_nodes - 1)
        want[1:1 + count, n] = src[:, :count].T
    assert np.array_equal(out, want)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, LANES), st.integers(0, 2**32 - 1))
def test_scatter_matrices_writes_each_lanes_matrix_and_nothing_else(count: int, seed: int) -> None:
    """Rows 11..14 (world rotation) and 15..17 (position) of a node's lanes -> each lane's
    4x4 matrix (column vectors), the first ``count`` lanes, 20 floats apart."""
    from meteor_anim.runtime import quat
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(LANES, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = rng.normal(scale=50, size=(LANES, 3))
    src = np.full(19 * LANES, np.nan, np.float32)
    src[11 * LANES:15 * LANES] = q.T.reshape(-1)
    src[15 * LANES:18 * LANES] = p.T.reshape(-1)
    stride = 20
    out = np.full(3 + LANES * stride, -7.0, np.float32)
    _matrices(src, out, 3, stride, count)
    want = np.zeros((LANES, 4, 4))
    want[:, :3, :3] = quat.to_matrix(q.astype(np.float32).astype(np.float64))
    want[:, :3, 3] = p.astype(np.float32)
    want[:, 3, 3] = 1
    got = out[3:].reshape(LANES, stride)
    assert np.allclose(got[:count, :16].reshape(-1, 4, 4), want[:count], rtol=1e-6, atol=1e-5)
    assert np.array_equal(got[:count, 16:], np.full((count, 4), -7.0, np.float32))   # the gaps
    assert (got[count:] == -7.0).all() and (out[:3] == -7.0).all()                 # later lanes, before base
