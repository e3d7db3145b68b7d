"""The blend jobs: pair slerp, ramp, Bollo's inertialization polynomial (property tests)."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from meteor_anim.play.blend import Inertialization, bollo_coefficients, bollo_eval, pair_blend, ramp
from meteor_anim.runtime import jobs, quat

finite = st.floats(-50, 50, allow_nan=False)


def _rand_pose(rng, c, n):
    r = quat.normalize(rng.normal(size=(c, n, 4))).astype(np.float32)
    t = rng.normal(size=(c, n, 3)).astype(np.float32)
    return r, t


def test_pair_blend_is_the_shortest_arc_slerp() -> None:
    rng = np.random.default_rng(1)
    a_r, a_t = _rand_pose(rng, 5, 7)
    b_r, b_t = _rand_pose(rng, 5, 7)
    pr, pt = np.concatenate([a_r, b_r]), np.concatenate([a_t, b_t])
    rows = np.array([0, 2, 4])
    w = np.array([0.0, 0.25, 1.0])
    o_r, o_t = pair_blend(pr, pt, rows, w)
    want = quat.slerp(a_r[rows].astype(np.float64), b_r[rows].astype(np.float64), w[:, None])
    assert np.max(quat.angle_between(o_r, want)) < 1e-5
    np.testing.assert_allclose(o_t, a_t[rows] + w[:, None, None] * (b_t[rows] - a_t[rows]), atol=1e-6)


def test_pair_blend_checks_its_rows() -> None:
    pr = np.zeros((4, 2, 4), np.float32)
    pr[..., 0] = 1
    pt = np.zeros((4, 2, 3), np.float32)
    try:
        pair_blend(pr, pt, np.array([2]), np.array([0.5]))
    except jobs.JobError as e:
        assert "rows" in str(e)
    else:
        raise AssertionError("rows past C accepted")


def test_ramp_clamps() -> None:
    assert list(ramp(np.array([0.0, 0.05, 0.2, 1.0]), np.array([0.1, 0.1, 0.1, 0.0]))) == [0.0, 0.5, 1.0, 1.0]


@settings(max_examples=200, deadline=None)
@given(x0=st.floats(0, 3), v0=finite, t1=st.floats(0.02, 1.0))
def test_bollo_curve_starts_at_the_offset_and_ends_at_zero_without_crossing(x0, v0, t1) -> None:
    c = bollo_coefficients(np.array(x0), np.array(v0), np.array(t1))
    if c[..., 6] == 0:                                       # would be gone within a microsecond
        assert x0 < 2e-7 * abs(v0) + 1e-12                    # t_cross = -5 x0 / v0 < 1 µs
        assert bollo_eval(c, np.array(0.0)) == 0.0
        return
    assert bollo_eval(c, np.array(0.0)) == np.float64(x0) or abs(bollo_eval(c, np.array(0.0)) - x0) < 1e-12
    end = c[..., 6]
    assert end <= t1 + 1e-12
    ts = np.linspace(0, float(end), 200)
    xs = bollo_eval(np.broadcast_to(c, (200, 7)), ts)
    assert np.all(xs >= -1e-6 * max(1.0, x0))              # never overshoots past the new pose
    assert abs(bollo_eval(c, np.array(float(end)))) < 1e-6 * max(1.0, x0)
    assert bollo_eval(c, np.array(float(end) + 0.01)) == 0.0
    if x0 > 1e-9:                                            # a speed towards zero is kept, one away dropped
        assert c[..., 4] == min(v0, 0.0)
    if v0 <= 0 and end == t1 and x0 > 1e-9:
        h = 1e-7
        slope = (bollo_eval(c, np.array(h)) - x0) / h
        assert abs(slope - v0) < 1e-3 * max(1.0, abs(v0)) + 1e-2


def test_inertialization_starts_on_the_old_pose_and_ends_on_the_new() -> None:
    rng = np.random.default_rng(3)
    c, n = 4, 6
    prev_r, prev_t = _rand_pose(rng, c, n)
    cur_r = quat.normalize(prev_r + 0.01 * rng.normal(size=prev_r.shape)).astype(np.float32)
    cur_t = (prev_t + 0.01).astype(np.float32)
    new_r, new_t = _rand_pose(rng, c, n)
    ine = Inertialization(c, n)
    rows = np.arange(c)
    ine.start(rows, prev_r, prev_t, cur_r, cur_t, new_r, new_t, 1 / 30, np.full(c, 0.2))
    o_r = np.empty_like(new_r)
    o_t = np.empty_like(new_t)
    ine.apply(rows, np.zeros(c), new_r, new_t, o_r, o_t)
    assert np.max(quat.angle_between(o_r, cur_r)) < 1e-4      # no pop
    np.testing.assert_allclose(o_t, cur_t, atol=1e-5)
    ine.apply(rows, np.full(c, 0.2), new_r, new_t, o_r, o_t)
    assert np.max(quat.angle_between(o_r, new_r)) < 1e-5      # nothing left over
    np.testing.assert_allclose(o_t, new_t, atol=1e-6)
    assert np.all(ine.duration(rows) <= 0.2 + 1e-12)


def test_inertialization_numba_and_numpy_agree() -> None:
    if "numba" not in jobs.available_backends():
        import pytest
        pytest.skip("numba unavailable")
    rng = np.random.default_rng(5)
    c, n = 6, 9
    prev_r, prev_t = _rand_pose(rng, c, n)
    cur_r = quat.normalize(prev_r + 0.05 * rng.normal(size=prev_r.shape)).astype(np.float32)
    cur_t = (prev_t + 0.05 * rng.normal(size=prev_t.shape)).astype(np.float32)
    new_r, new_t = _rand_pose(rng, c, n)
    rows = np.array([0, 2, 3, 5])
    outs = []
    for backend in ("numba", "numpy"):
        with jobs.use_backend(backend):
            ine = Inertialization(c, n)
            ine.start(rows, prev_r[rows], prev_t[rows], cur_r[rows], cur_t[rows], new_r[rows], new_t[rows], 1 / 30,
                      np.full(rows.size, 0.25))
            res = []
            for e in (0.0, 0.05, 0.1, 0.3):
                o_r = np.empty((rows.size, n, 4), np.float32)
                o_t = np.empty((rows.size, n, 3), np.float32)
                ine.apply(rows, np.full(rows.size, e), new_r[rows], new_t[rows], o_r, o_t)
                res.append((o_r, o_t))
            outs.append((ine, res))
    (a, ra), (b, rb) = outs
    np.testing.assert_allclose(a.rcoef[rows, :, 5:], b.rcoef[rows, :, 5:], atol=1e-9)   # x0, t1
    for (ar, at), (br, bt) in zip(ra, rb):
        assert np.max(quat.angle_between(ar, br)) < 1e-5
        np.testing.assert_allclose(at, bt, atol=1e-5)
