"""Quaternion math, vectorised over any leading axes.

Quaternions are ``(..., 4)`` arrays stored ``w x y z`` (the files' order) and compose
as Hamilton quaternions, so ``mul(parent, local)`` is the rotation "``local`` first,
then ``parent``" and ``rotate(q, v)`` equals ``to_matrix(q) @ v`` (column vectors).

Every function keeps the floating dtype it is given (float32 in -> float32 out,
float64 -> float64; integer input is promoted to float64).  Where float32 would lose
accuracy (slerp's trigonometry, matrix -> quaternion), the work is done in float64
and cast back, so the answer is the correctly rounded float32 of the exact result.
"""
from __future__ import annotations

from typing import Tuple, Union

import numpy as np

ArrayLike = Union[np.ndarray, "list[float]", "tuple[float, ...]"]

__all__ = ["identity", "dot", "mul", "conj", "inverse", "normalize", "rotate", "nlerp", "slerp",
           "to_matrix", "from_matrix", "from_axis_angle", "to_axis_angle", "angle_between",
           "canonical", "IDENTITY"]

#: the identity rotation, ``w x y z``
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])

# below this sin(theta) slerp's weights are replaced by lerp's (error ~ theta^2/6 < 1e-13)
_SLERP_SIN_EPS = 1e-7


def _float_dtype(*arrays: np.ndarray) -> np.dtype:
    """The float dtype results take: float32 only if every input is float32 (or narrower)."""
    dt = np.result_type(*[a.dtype for a in arrays], np.float32)
    return np.dtype(dt) if np.issubdtype(dt, np.floating) else np.dtype(np.float64)


def _q(q: ArrayLike, what: str = "q") -> np.ndarray:
    a = np.asarray(q)
    if a.ndim == 0 or a.shape[-1] != 4:
        raise ValueError(f"{what} must have shape (..., 4) (w x y z), got {a.shape}")
    return a


def _v(v: ArrayLike, what: str = "v") -> np.ndarray:
    a = np.asarray(v)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{what} must have shape (..., 3), got {a.shape}")
    return a


def identity(shape: Union[int, Tuple[int, ...]] = (), dtype: "np.typing.DTypeLike" = np.float32) -> np.ndarray:
    """An array of identity quaternions of the given leading shape."""
    shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
    out = np.zeros(shape + (4,), dtype=dtype)
    out[..., 0] = 1
    return out


def dot(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """4D dot product (cosine of half the angle between unit rotations, up to sign)."""
    a, b = _q(a, "a"), _q(b, "b")
    dt = _float_dtype(a, b)
    return np.sum(a.astype(dt, copy=False) * b.astype(dt, copy=False), axis=-1)


def mul(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``); broadcasts."""
    a, b = _q(a, "a"), _q(b, "b")
    dt = _float_dtype(a, b)
    a = a.astype(dt, copy=False)
    b = b.astype(dt, copy=False)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conj(q: ArrayLike) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)``: the inverse rotation of a unit quaternion."""
    q = _q(q)
    out = q.astype(_float_dtype(q), copy=True)
    out[..., 1:] *= -1
    return out


def inverse(q: ArrayLike) -> np.ndarray:
    """Multiplicative inverse ``conj(q) / |q|^2`` (equals ``conj`` for unit quaternions)."""
    q = _q(q)
    c = conj(q)
    return c / np.sum(c * c, axis=-1, keepdims=True)


def normalize(q: ArrayLike, eps: float = 1e-12) -> np.ndarray:
    """Unit-length quaternions; a (near) zero quaternion becomes the identity instead of NaN."""
    q = _q(q)
    dt = _float_dtype(q)
    q = q.astype(dt, copy=False)
    n = np.sqrt(np.sum(q.astype(np.float64) ** 2, axis=-1, keepdims=True))
    ok = n > eps
    out = np.where(ok, q / np.where(ok, n, 1.0), IDENTITY)
    return out.astype(dt, copy=False)


def canonical(q: ArrayLike) -> np.ndarray:
    """``q`` or ``-q``, whichever has ``w >= 0`` (same rotation; handy for comparisons)."""
    q = _q(q)
    q = q.astype(_float_dtype(q), copy=False)
    return np.where(q[..., :1] < 0, -q, q)


def rotate(q: ArrayLike, v: ArrayLike) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``; broadcasts.

    Uses ``v + w t + u x t`` with ``t = 2 u x v`` (u = vector part): no matrix is built.
    The cross products are written out, not ``np.cross`` (the same operations, so the same
    bits, at a tenth of the fixed cost: the numpy forward kinematics calls this per level)."""
    q, v = _q(q), _v(v)
    dt = _float_dtype(q, v)
    q = q.astype(dt, copy=False)
    v = v.astype(dt, copy=False)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    a, b, c = v[..., 0], v[..., 1], v[..., 2]
    tx = 2 * (y * c - z * b)
    ty = 2 * (z * a - x * c)
    tz = 2 * (x * b - y * a)
    return np.stack([a + w * tx + (y * tz - z * ty),
                     b + w * ty + (z * tx - x * tz),
                     c + w * tz + (x * ty - y * tx)], axis=-1)


def nlerp(a: ArrayLike, b: ArrayLike, t: ArrayLike) -> np.ndarray:
    """Normalised lerp on the shortest arc (``b`` flipped when ``dot(a, b) < 0``)."""
    a, b = _q(a, "a"), _q(b, "b")
    dt = _float_dtype(a, b)
    a = a.astype(dt, copy=False)
    b = b.astype(dt, copy=False)
    t = np.asarray(t, dtype=dt)[..., None]
    b = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -b, b)
    return normalize(a + t * (b - a))


def slerp(a: ArrayLike, b: ArrayLike, t: ArrayLike) -> np.ndarray:
    """Spherical linear interpolation on the shortest arc; broadcasts ``t`` over ``(...)``.

    ``b`` is flipped when ``dot(a, b) < 0`` so the path takes the short way round (and
    ``slerp(a, b, t) == slerp(a, -b, t)``); nearly parallel inputs fall back to nlerp,
    where slerp's ``sin(t*theta)/sin(theta)`` weights lose precision.  Inputs are
    expected to be unit quaternions; the result is normalised."""
    a, b = _q(a, "a"), _q(b, "b")
    dt = _float_dtype(a, b)
    a64 = a.astype(np.float64, copy=False)
    b64 = b.astype(np.float64, copy=False)
    t64 = np.asarray(t, dtype=np.float64)[..., None]
    d = np.sum(a64 * b64, axis=-1, keepdims=True)
    b64 = np.where(d < 0, -b64, b64)
    d = np.minimum(np.abs(d), 1.0)
    theta = np.arccos(d)
    s = np.sin(theta)
    near = s < _SLERP_SIN_EPS
    s_safe = np.where(near, 1.0, s)
    w0 = np.where(near, 1.0 - t64, np.sin((1.0 - t64) * theta) / s_safe)
    w1 = np.where(near, t64, np.sin(t64 * theta) / s_safe)
    return normalize(w0 * a64 + w1 * b64).astype(dt, copy=False)


def to_matrix(q: ArrayLike) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` (column-vector convention: ``R @ v``).

    Scaled by ``2/|q|^2`` so any non-zero quaternion gives a proper rotation."""
    q = _q(q)
    dt = _float_dtype(q)
    q = q.astype(dt, copy=False)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    n = w * w + x * x + y * y + z * z
    s = np.where(n > 0, 2.0 / np.where(n > 0, n, 1.0), 0.0).astype(dt, copy=False)
    xx, yy, zz = s * x * x, s * y * y, s * z * z
    xy, xz, yz = s * x * y, s * x * z, s * y * z
    wx, wy, wz = s * w * x, s * w * y, s * w * z
    m = np.stack([1 - (yy + zz), xy - wz, xz + wy,
                  xy + wz, 1 - (xx + zz), yz - wx,
                  xz - wy, yz + wx, 1 - (xx + yy)], axis=-1)
    return m.reshape(q.shape[:-1] + (3, 3))


def from_matrix(m: ArrayLike) -> np.ndarray:
    """Unit quaternions (``w >= 0``) of rotation matrices ``(..., 3, 3)`` (or the 3x3 part of 4x4).

    Shepperd's method: build the quaternion from the largest of ``w, x, y, z`` so no
    branch divides by a small number."""
    m = np.asarray(m)
    if m.ndim < 2 or m.shape[-2:] not in ((3, 3), (4, 4)):
        raise ValueError(f"m must have shape (..., 3, 3) or (..., 4, 4), got {m.shape}")
    dt = _float_dtype(m)
    r = m[..., :3, :3].astype(np.float64)
    m00, m01, m02 = r[..., 0, 0], r[..., 0, 1], r[..., 0, 2]
    m10, m11, m12 = r[..., 1, 0], r[..., 1, 1], r[..., 1, 2]
    m20, m21, m22 = r[..., 2, 0], r[..., 2, 1], r[..., 2, 2]
    tr = m00 + m11 + m22
    # four candidate (unnormalised) quaternions, each accurate when its lead term is large
    cands = np.stack([
        np.stack([1 + tr, m21 - m12, m02 - m20, m10 - m01], -1),
        np.stack([m21 - m12, 1 + m00 - m11 - m22, m01 + m10, m02 + m20], -1),
        np.stack([m02 - m20, m01 + m10, 1 - m00 + m11 - m22, m12 + m21], -1),
        np.stack([m10 - m01, m02 + m20, m12 + m21, 1 - m00 - m11 + m22], -1),
    ], -2)
    pick = np.argmax(np.stack([tr, m00, m11, m22], -1), axis=-1)
    q = np.take_along_axis(cands, pick[..., None, None], axis=-2)[..., 0, :]
    q = canonical(normalize(q))
    return q.astype(dt, copy=False)


def from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> np.ndarray:
    """Rotation by ``angle`` radians about ``axis (..., 3)`` (normalised here)."""
    axis = _v(axis, "axis")
    dt = _float_dtype(axis, np.asarray(angle))
    ax = axis.astype(np.float64)
    n = np.linalg.norm(ax, axis=-1, keepdims=True)
    ax = np.where(n > 0, ax / np.where(n > 0, n, 1.0), 0.0)
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * ax], axis=-1).astype(dt, copy=False)


def to_axis_angle(q: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
    """``(axis (..., 3), angle (...))`` with angle in ``[0, pi]``; identity gives axis +X."""
    q = canonical(normalize(_q(q)))
    dt = q.dtype
    q64 = q.astype(np.float64)
    s = np.linalg.norm(q64[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q64[..., 0])
    axis = np.where(s[..., None] > 1e-15, q64[..., 1:] / np.where(s > 1e-15, s, 1.0)[..., None],
                    np.array([1.0, 0.0, 0.0]))
    return axis.astype(dt), angle.astype(dt)


def angle_between(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Angle in radians ``[0, pi]`` of the rotation taking ``a`` to ``b`` (sign-blind).

    ``2 atan2(|vec(conj(a) b)|, |dot(a, b)|)`` stays accurate for tiny angles, where
    ``2 acos(dot)`` loses half the digits."""
    a, b = _q(a, "a"), _q(b, "b")
    dt = _float_dtype(a, b)
    a64 = normalize(a.astype(np.float64))
    b64 = normalize(b.astype(np.float64))
    r = mul(conj(a64), b64)
    ang = 2.0 * np.arctan2(np.linalg.norm(r[..., 1:], axis=-1), np.abs(r[..., 0]))
    return ang.astype(dt, copy=False)
