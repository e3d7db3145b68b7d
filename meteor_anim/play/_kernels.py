"""Numba kernels behind :class:`meteor_anim.play.blend.Inertialization` (optional).

Importing raises ImportError when numba is missing or disabled (``NUMBA_DISABLE_JIT=1``);
the blend module then uses its numpy code, which computes the same thing (tests compare
them).  One row (character) at a time, node by node, in float64: the result of a row does
not depend on how many rows share the call.
"""
from __future__ import annotations

import math
from typing import Literal, Set, TypedDict

import numba
import numpy as np
from numba import njit

from ..runtime import _numba_cache

_numba_cache.install()   # compiled kernels in the per-user cache, not in site-packages

if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
    raise ImportError("numba JIT disabled (NUMBA_DISABLE_JIT=1)")

class _JitOptions(TypedDict):
    cache: bool
    fastmath: Set[str]
    error_model: Literal["python", "numpy"]
    nogil: bool


_JIT: _JitOptions = dict(cache=True, fastmath={"contract"}, error_model="numpy", nogil=True)


@njit(**_JIT)
def bollo(x0: float, v0: float, t1: float, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Coefficients (A, B, C, a0/2, v0, x0, t1) into ``out`` (see blend.bollo_coefficients)."""
    if x0 < 0.0:
        x0 = 0.0
    if v0 > 0.0 or not x0 > 1e-12:
        v0 = 0.0
    if v0 < -1e-12:
        tc = -5.0 * x0 / v0
        if tc < t1:
            t1 = tc
    if not t1 >= 1e-6:
        for i in range(7):
            out[i] = 0.0
        return
    a0 = (-8.0 * v0 * t1 - 20.0 * x0) / (t1 * t1)
    if a0 < 0.0:
        a0 = 0.0
    t2 = t1 * t1
    t3 = t2 * t1
    out[0] = -(a0 * t2 + 6.0 * v0 * t1 + 12.0 * x0) / (2.0 * t3 * t2)
    out[1] = (3.0 * a0 * t2 + 16.0 * v0 * t1 + 30.0 * x0) / (2.0 * t2 * t2)
    out[2] = -(3.0 * a0 * t2 + 12.0 * v0 * t1 + 20.0 * x0) / (2.0 * t3)
    out[3] = 0.5 * a0
    out[4] = v0
    out[5] = x0
    out[6] = t1


@njit(inline="always", **_JIT)
def _eval(c: np.ndarray, t: float) -> float:  # pragma: no cover - compiled
    if not t < c[6]:
        return 0.0
    return ((((c[0] * t + c[1]) * t + c[2]) * t + c[3]) * t + c[4]) * t + c[5]


@njit(**_JIT)
def inert_start(rows, prev_r, prev_t, cur_r, cur_t, new_r, new_t, dt, length,
                axis, rcoef, dirn, tcoef):  # pragma: no cover - compiled
    n = new_r.shape[1]
    for i in range(rows.shape[0]):
        r = rows[i]
        t1 = length[i]
        for j in range(n):
            nw, nx, ny, nz = float(new_r[i, j, 0]), -float(new_r[i, j, 1]), -float(new_r[i, j, 2]), \
                -float(new_r[i, j, 3])
            # off = cur * conj(new), canonical (w >= 0)
            aw, ax, ay, az = float(cur_r[i, j, 0]), float(cur_r[i, j, 1]), float(cur_r[i, j, 2]), float(cur_r[i, j, 3])
            ow = aw * nw - ax * nx - ay * ny - az * nz
            ox = aw * nx + ax * nw + ay * nz - az * ny
            oy = aw * ny - ax * nz + ay * nw + az * nx
            oz = aw * nz + ax * ny - ay * nx + az * nw
            norm = math.sqrt(ow * ow + ox * ox + oy * oy + oz * oz)
            if norm > 1e-12:
                ow, ox, oy, oz = ow / norm, ox / norm, oy / norm, oz / norm
            else:
                ow, ox, oy, oz = 1.0, 0.0, 0.0, 0.0
            if ow < 0.0:
                ow, ox, oy, oz = -ow, -ox, -oy, -oz
            s = math.sqrt(ox * ox + oy * oy + oz * oz)
            x0 = 2.0 * math.atan2(s, ow)
            if s > 1e-15:
                ux, uy, uz = ox / s, oy / s, oz / s
            else:
                ux, uy, uz = 1.0, 0.0, 0.0
            axis[r, j, 0], axis[r, j, 1], axis[r, j, 2] = ux, uy, uz
            # the previous offset's signed angle about that axis
            bw, bx, by, bz = float(prev_r[i, j, 0]), float(prev_r[i, j, 1]), float(prev_r[i, j, 2]), \
                float(prev_r[i, j, 3])
            pw = bw * nw - bx * nx - by * ny - bz * nz
            px = bw * nx + bx * nw + by * nz - bz * ny
            py = bw * ny - bx * nz + by * nw + bz * nx
            pz = bw * nz + bx * ny - by * nx + bz * nw
            xp = 2.0 * math.atan2(px * ux + py * uy + pz * uz, pw)
            if xp > math.pi:
                xp -= 2.0 * math.pi
            elif xp < -math.pi:
                xp += 2.0 * math.pi
            bollo(x0, (x0 - xp) / dt, t1, rcoef[r, j])
            # translation offset along its direction
            dx = float(cur_t[i, j, 0]) - float(new_t[i, j, 0])
            dy = float(cur_t[i, j, 1]) - float(new_t[i, j, 1])
            dz = float(cur_t[i, j, 2]) - float(new_t[i, j, 2])
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            if d > 1e-12:
                ex, ey, ez = dx / d, dy / d, dz / d
            else:
                ex, ey, ez = 0.0, 0.0, 0.0
            dirn[r, j, 0], dirn[r, j, 1], dirn[r, j, 2] = ex, ey, ez
            xpt = (float(prev_t[i, j, 0]) - float(new_t[i, j, 0])) * ex + \
                (float(prev_t[i, j, 1]) - float(new_t[i, j, 1])) * ey + \
                (float(prev_t[i, j, 2]) - float(new_t[i, j, 2])) * ez
            bollo(d, (d - xpt) / dt, t1, tcoef[r, j])


@njit(**_JIT)
def inert_apply(rows, elapsed, new_r, new_t, axis, rcoef, dirn, tcoef, out_r, out_t):  # pragma: no cover
    n = new_r.shape[1]
    for i in range(rows.shape[0]):
        r = rows[i]
        e = elapsed[i]
        for j in range(n):
            h = 0.5 * _eval(rcoef[r, j], e)
            sw = math.cos(h)
            sn = math.sin(h)
            qw, qx, qy, qz = sw, sn * axis[r, j, 0], sn * axis[r, j, 1], sn * axis[r, j, 2]
            bw, bx, by, bz = float(new_r[i, j, 0]), float(new_r[i, j, 1]), float(new_r[i, j, 2]), float(new_r[i, j, 3])
            ow = qw * bw - qx * bx - qy * by - qz * bz
            ox = qw * bx + qx * bw + qy * bz - qz * by
            oy = qw * by - qx * bz + qy * bw + qz * bx
            oz = qw * bz + qx * by - qy * bx + qz * bw
            norm = math.sqrt(ow * ow + ox * ox + oy * oy + oz * oz)
            if norm > 1e-12:
                out_r[i, j, 0], out_r[i, j, 1], out_r[i, j, 2], out_r[i, j, 3] = ow / norm, ox / norm, oy / norm, \
                    oz / norm
            else:
                out_r[i, j, 0], out_r[i, j, 1], out_r[i, j, 2], out_r[i, j, 3] = 1.0, 0.0, 0.0, 0.0
            dist = _eval(tcoef[r, j], e)
            for k in range(3):
                out_t[i, j, k] = float(new_t[i, j, k]) + dirn[r, j, k] * dist
