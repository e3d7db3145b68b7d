"""Quaternion math: algebraic properties (hypothesis) and a few known values."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from meteor_anim.runtime import quat

SETTINGS = settings(max_examples=60, deadline=None)

_comp = st.floats(-1.0, 1.0, allow_nan=False, width=64)


@st.composite
def unit_quats(draw, n: int = 1):
    """(n, 4) float64 unit quaternions, away from zero before normalising."""
    q = draw(arrays(np.float64, (n, 4), elements=_comp))
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(norm < 1e-3, np.array([1.0, 0, 0, 0]), q)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


vectors = arrays(np.float64, (5, 3), elements=st.floats(-100, 100, allow_nan=False, width=64))
times = st.floats(0.0, 1.0, allow_nan=False)


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    """a == b or a == -b, row by row."""
    return bool(np.all(np.minimum(np.abs(a - b).max(-1), np.abs(a + b).max(-1)) <= atol))


@SETTINGS
@given(unit_quats(5), unit_quats(5))
def test_mul_preserves_unit_length(a, b):
    assert np.allclose(np.linalg.norm(quat.mul(a, b), axis=-1), 1, atol=1e-12)
    for t in (0.0, 0.3, 1.0):
        assert np.allclose(np.linalg.norm(quat.slerp(a, b, t), axis=-1), 1, atol=1e-12)
        assert np.allclose(np.linalg.norm(quat.nlerp(a, b, t), axis=-1), 1, atol=1e-12)


@SETTINGS
@given(unit_quats(5), vectors)
def test_rotate_agrees_with_matrix(q, v):
    m = quat.to_matrix(q)
    assert np.allclose(quat.rotate(q, v), np.einsum("nij,nj->ni", m, v), atol=1e-9)
    # matrices are proper rotations
    assert np.allclose(m @ np.swapaxes(m, -1, -2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(m), 1, atol=1e-12)


@SETTINGS
@given(unit_quats(5), vectors, st.sampled_from([np.float32, np.float64]))
def test_rotate_is_the_cross_product_formula_bit_for_bit(q, v, dt):
    """The written-out cross products do exactly what ``np.cross`` does (same operations,
    same order): the numpy forward kinematics did not change a bit when it stopped
    calling ``np.cross``."""
    q, v = q.astype(dt), v.astype(dt)
    u = q[..., 1:]
    t = 2 * np.cross(u, v)
    ref = v + q[..., :1] * t + np.cross(u, t)
    got = quat.rotate(q, v)
    assert got.dtype == ref.dtype and np.array_equal(got, ref)
    assert np.array_equal(quat.rotate(q[0], v), v + q[0, :1] * (2 * np.cross(u[0], v))
                          + np.cross(u[0], 2 * np.cross(u[0], v)))   # one quaternion, many vectors


@SETTINGS
@given(unit_quats(4), unit_quats(4), unit_quats(4))
def test_mul_is_associative_and_composes_rotations(a, b, c):
    assert np.allclose(quat.mul(quat.mul(a, b), c), quat.mul(a, quat.mul(b, c)), atol=1e-12)
    v = np.array([1.0, -2.0, 0.5])
    # Hamilton: (a*b) applies b first, then a
    assert np.allclose(quat.rotate(quat.mul(a, b), v), quat.rotate(a, quat.rotate(b, v)), atol=1e-12)


@SETTINGS
@given(unit_quats(5))
def test_conj_and_inverse(q):
    ident = quat.mul(q, quat.conj(q))
    assert np.allclose(ident, quat.identity(5, np.float64), atol=1e-12)
    assert np.allclose(quat.inverse(2 * q), quat.conj(q) / 2, atol=1e-12)


@SETTINGS
@given(unit_quats(6))
def test_from_matrix_roundtrip(q):
    back = quat.from_matrix(quat.to_matrix(q))
    assert same_rotation(back, q, 1e-9)
    assert np.all(back[:, 0] >= 0)


@SETTINGS
@given(unit_quats(5), unit_quats(5))
def test_slerp_endpoints_and_midpoint(a, b):
    assert same_rotation(quat.slerp(a, b, 0.0), a, 1e-12)
    assert same_rotation(quat.slerp(a, b, 1.0), b, 1e-12)
    mid = quat.slerp(a, b, 0.5)
    # the midpoint is equally far from both ends, half the total angle
    total = quat.angle_between(a, b)
    assert np.allclose(quat.angle_between(a, mid), total / 2, atol=1e-7)
    assert np.allclose(quat.angle_between(mid, b), total / 2, atol=1e-7)


@SETTINGS
@given(unit_quats(5), unit_quats(5), times)
def test_slerp_is_sign_blind_and_constant_speed(a, b, t):
    s1 = quat.slerp(a, b, t)
    # (at dot(a, b) == 0 both ways round are equally short, and either may be taken)
    clear = np.abs(np.sum(a * b, axis=-1)) > 1e-9
    assert np.allclose(s1[clear], quat.slerp(a, -b, t)[clear], atol=1e-12)
    total = quat.angle_between(a, b)
    assert np.allclose(quat.angle_between(a, s1), t * total, atol=1e-7)


def test_slerp_nearly_parallel_falls_back_cleanly():
    a = np.array([1.0, 0.0, 0.0, 0.0])
    b = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), 1e-9)
    s = quat.slerp(a, b, 0.5)
    assert np.all(np.isfinite(s))
    assert np.isclose(quat.angle_between(a, s), 0.5e-9, rtol=1e-3, atol=1e-15)
    # identical inputs
    assert np.allclose(quat.slerp(a, a, 0.7), a)


def test_slerp_broadcasts_t():
    a = quat.identity((3,), np.float64)
    b = np.broadcast_to(quat.from_axis_angle(np.array([1.0, 0, 0]), math.pi / 2), (3, 4))
    t = np.array([0.0, 0.5, 1.0])
    ang = quat.angle_between(a, quat.slerp(a, b, t))
    assert np.allclose(ang, [0, math.pi / 4, math.pi / 2])


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_dtype_is_preserved(dtype):
    q = np.array([[0.5, 0.5, 0.5, 0.5]], dtype)
    v = np.array([[1.0, 2.0, 3.0]], dtype)
    for out in (quat.mul(q, q), quat.conj(q), quat.normalize(q), quat.rotate(q, v), quat.slerp(q, q, 0.5),
                quat.nlerp(q, q, 0.5), quat.to_matrix(q), quat.from_matrix(quat.to_matrix(q)),
                quat.angle_between(q, q), quat.inverse(q), quat.canonical(q)):
        assert out.dtype == dtype
    assert quat.identity(2).dtype == np.float32


def test_known_rotations():
    qz = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), math.pi / 2)
    assert np.allclose(quat.rotate(qz, np.array([1.0, 0.0, 0.0])), [0, 1, 0], atol=1e-15)
    axis, angle = quat.to_axis_angle(qz)
    assert np.allclose(axis, [0, 0, 1]) and np.isclose(angle, math.pi / 2)
    assert np.isclose(quat.angle_between(qz, -qz), 0.0)
    assert np.isclose(quat.angle_between(quat.identity((), np.float64), qz), math.pi / 2)


def test_normalize_zero_gives_identity():
    out = quat.normalize(np.zeros((2, 4)))
    assert np.array_equal(out, quat.identity(2, np.float64))


def test_bad_shapes_raise_value_error():
    with pytest.raises(ValueError, match=r"\(\.\.\., 4\)"):
        quat.mul(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        quat.rotate(np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError):
        quat.from_matrix(np.zeros((2, 2)))
