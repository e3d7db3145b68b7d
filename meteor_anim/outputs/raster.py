"""The CPU preview's triangle rasteriser: one compiled loop over triangles and their pixels.

Screen-space vertices in, colour and depth buffers updated in place: barycentric coverage at
pixel centres, a depth test, perspective-free (orthographic) attribute interpolation,
bilinear texture filtering with wrap-around, and per material either an alpha test at 0.5
("mask"), alpha blending over what is there without writing depth ("blend"), or opaque.
Textures are packed into one flat RGBA array (:func:`pack_textures`) so the kernel takes
plain arrays.  A coverage-only mode draws the ground shadow.
"""
from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np
from numba import njit

from ..runtime import _numba_cache

_numba_cache.install()   # compiled kernels in the per-user cache, not in site-packages

__all__ = ["MODE_OPAQUE", "MODE_MASK", "MODE_BLEND", "pack_textures", "draw_triangles", "cover_triangles",
           "shade_ground", "finish"]

MODE_OPAQUE = 0
MODE_MASK = 1
MODE_BLEND = 2


def pack_textures(images: Sequence[Optional[np.ndarray]]) -> Tuple[np.ndarray, np.ndarray]:
    """(flat uint8 RGBA texels, (T,3) int64 [offset, width, height]) for (H,W,4) images;
    a None image is a 1x1 grey texel (untextured material)."""
    parts: List[np.ndarray] = []
    meta = np.zeros((len(images), 3), np.int64)
    off = 0
    for i, im in enumerate(images):
        if im is None:
            a = np.full((1, 1, 4), 200, np.uint8)
            a[..., 3] = 255
        else:
            a = np.ascontiguousarray(im, np.uint8)
        meta[i] = (off, a.shape[1], a.shape[0])
        parts.append(a.reshape(-1))
        off += a.size
    flat = np.concatenate(parts) if parts else np.zeros(4, np.uint8)
    return flat, meta


@njit(cache=True, nogil=True, error_model="numpy")
def _texel(flat: np.ndarray, off: int, tw: int, th: int, u: float, v: float, out: np.ndarray) -> None:
    """Bilinear sample at (u, v) (v from the bottom, as the files store it), wrapping."""
    x = u * tw - 0.5
    y = (1.0 - v) * th - 0.5
    x0 = math.floor(x)
    y0 = math.floor(y)
    fx = x - x0
    fy = y - y0
    for c in range(4):
        out[c] = 0.0
    for dy in range(2):
        wy = fy if dy else 1.0 - fy
        yy = int(y0 + dy) % th
        for dx in range(2):
            wx = fx if dx else 1.0 - fx
            xx = int(x0 + dx) % tw
            base = off + 4 * (yy * tw + xx)
            w = wx * wy
            for c in range(4):
                out[c] += w * flat[base + c]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _box(x0: float, y0: float, x1: float, y1: float, x2: float, y2: float, w: int, h: int
         ) -> Tuple[float, int, int, int, int]:
    """Twice the signed area of a screen triangle and the columns xa..xb, rows ya..yb of its
    bounding box clamped to a w x h frame (empty when it is off screen): what the drawing
    and the coverage loops both start a triangle with."""
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    xa = max(int(math.floor(min(x0, min(x1, x2)))), 0)
    xb = min(int(math.ceil(max(x0, max(x1, x2)))), w - 1)
    ya = max(int(math.floor(min(y0, min(y1, y2)))), 0)
    yb = min(int(math.ceil(max(y0, max(y1, y2)))), h - 1)
    return area, xa, xb, ya, yb


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _bary(gx: float, gy: float, x0: float, y0: float, x1: float, y1: float, x2: float, y2: float,
          inv: float) -> Tuple[float, float]:
    """The barycentric weights of corners 1 and 2 at the point (gx, gy); ``inv`` is one
    over the triangle's doubled signed area."""
    return (((gx - x0) * (y2 - y0) - (x2 - x0) * (gy - y0)) * inv,
            ((x1 - x0) * (gy - y0) - (gx - x0) * (y1 - y0)) * inv)


@njit(cache=True, nogil=True, error_model="numpy")
def draw_triangles(tris: np.ndarray, order: np.ndarray, px: np.ndarray, py: np.ndarray, depth: np.ndarray,
                   shade: np.ndarray, uv: np.ndarray, tri_tex: np.ndarray, tri_mode: np.ndarray,
                   flat: np.ndarray, meta: np.ndarray, rgb: np.ndarray, zbuf: np.ndarray) -> int:
    """Draw triangles ``order`` (indices into ``tris``) into ``rgb`` (H,W,3 float32) and
    ``zbuf`` (H,W float64).  Returns the number of pixels written."""
    h, w = zbuf.shape
    texel = np.empty(4, np.float64)
    written = 0
    for oi in range(order.shape[0]):
        t = order[oi]
        i, j, k = tris[t, 0], tris[t, 1], tris[t, 2]
        x0, y0, x1, y1, x2, y2 = px[i], py[i], px[j], py[j], px[k], py[k]
        area, xa, xb, ya, yb = _box(x0, y0, x1, y1, x2, y2, w, h)
        if abs(area) < 1e-12:
            continue
        if xa > xb or ya > yb:
            continue
        tex = tri_tex[t]
        mode = tri_mode[t]
        off, tw, th = meta[tex, 0], meta[tex, 1], meta[tex, 2]
        inv = 1.0 / area
        for yy in range(ya, yb + 1):
            gy = yy + 0.5
            for xx in range(xa, xb + 1):
                b1, b2 = _bary(xx + 0.5, gy, x0, y0, x1, y1, x2, y2, inv)
                b0 = 1.0 - b1 - b2
                if b0 < 0.0 or b1 < 0.0 or b2 < 0.0:
                    continue
                z = b0 * depth[i] + b1 * depth[j] + b2 * depth[k]
                if z >= zbuf[yy, xx]:
                    continue
                u = b0 * uv[i, 0] + b1 * uv[j, 0] + b2 * uv[k, 0]
                v = b0 * uv[i, 1] + b1 * uv[j, 1] + b2 * uv[k, 1]
                _texel(flat, off, tw, th, u, v, texel)
                s = b0 * shade[i] + b1 * shade[j] + b2 * shade[k]
                a = texel[3] / 255.0
                if mode == MODE_MASK and a < 0.5:
                    continue
                if mode == MODE_BLEND:
                    for c in range(3):
                        rgb[yy, xx, c] = rgb[yy, xx, c] * (1.0 - a) + min(texel[c] * s, 255.0) * a
                else:
                    zbuf[yy, xx] = z
                    for c in range(3):
                        rgb[yy, xx, c] = min(texel[c] * s, 255.0)
                written += 1
    return written


@njit(cache=True, nogil=True, error_model="numpy")
def cover_triangles(tris: np.ndarray, px: np.ndarray, py: np.ndarray, mask: np.ndarray) -> None:
    """Set ``mask`` (H,W float32) to 1 where any triangle covers a pixel centre."""
    h, w = mask.shape
    for t in range(tris.shape[0]):
        i, j, k = tris[t, 0], tris[t, 1], tris[t, 2]
        x0, y0, x1, y1, x2, y2 = px[i], py[i], px[j], py[j], px[k], py[k]
        area, xa, xb, ya, yb = _box(x0, y0, x1, y1, x2, y2, w, h)
        if abs(area) < 1e-12:
            continue
        inv = 1.0 / area
        for yy in range(ya, yb + 1):
            gy = yy + 0.5
            for xx in range(xa, xb + 1):
                b1, b2 = _bary(xx + 0.5, gy, x0, y0, x1, y1, x2, y2, inv)
                if b1 >= 0.0 and b2 >= 0.0 and b1 + b2 <= 1.0:
                    mask[yy, xx] = 1.0


@njit(cache=True, nogil=True, error_model="numpy")
def draw_ground(rgb: np.ndarray, depth: np.ndarray, cam: np.ndarray, floor: float, step: float, half: float,
                cx: float, cy: float, radius: float, base: np.ndarray, line: np.ndarray, bg: np.ndarray) -> None:
    """The floor plane z = ``floor`` seen by an orthographic camera, into ``rgb``/``depth``:
    grid lines ``step`` apart (``half`` wide each side), fading out ``radius`` from (cx, cy).
    ``cam`` rows: right, up, forward (world axes), then [screen centre x, y, pixels per
    unit, 0]."""
    h, w = depth.shape
    fz = cam[2, 2]
    if abs(fz) < 1e-6:
        return
    for yy in range(h):
        sy = cam[3, 1] - (yy + 0.5 - h / 2) / cam[3, 2]
        for xx in range(w):
            sx = (xx + 0.5 - w / 2) / cam[3, 2] + cam[3, 0]
            d = (floor - sy * cam[1, 2]) / fz
            gx = sx * cam[0, 0] + sy * cam[1, 0] + d * cam[2, 0]
            gy = sx * cam[0, 1] + sy * cam[1, 1] + d * cam[2, 1]
            r = math.hypot(gx - cx, gy - cy) / radius
            if r >= 1.0:
                continue
            fade = (1.0 - r) ** 1.5
            on = abs(gx - step * round(gx / step)) < half or abs(gy - step * round(gy / step)) < half
            for c in range(3):
                col = line[c] if on else base[c]
                rgb[yy, xx, c] = bg[c] + (col - bg[c]) * fade
            depth[yy, xx] = d


@njit(cache=True, nogil=True, error_model="numpy")
def shade_ground(ground: np.ndarray, shadow: np.ndarray, out: np.ndarray) -> None:
    """``out = ground * (1 - 0.45 shadow)``: the floor darkened under the character, in
    float32 as numpy did it (``rgb *= (1.0 - 0.45 * shadow)[..., None]``), in one pass
    instead of a copy and three array temporaries."""
    h, w = shadow.shape
    k = np.float32(0.45)
    one = np.float32(1.0)
    for y in range(h):
        for x in range(w):
            f = one - k * shadow[y, x]
            for c in range(3):
                out[y, x, c] = ground[y, x, c] * f


@njit(cache=True, nogil=True, error_model="numpy")
def finish(rgb: np.ndarray, ss: int, out: np.ndarray) -> None:
    """The (h,w,4) uint8 picture from the (h*ss, w*ss, 3) float32 drawing: each pixel the
    mean of its ss x ss samples (summed in float32, row by row), rounded half to even,
    clipped to 0..255, alpha 255.  One pass; numpy's ``mean(axis=(1, 3))`` over the
    reshaped buffer took a third of a GIF frame's time."""
    h, w = out.shape[0], out.shape[1]
    inv = np.float32(ss * ss)
    for y in range(h):
        for x in range(w):
            for c in range(3):
                acc = np.float32(0.0)
                for dy in range(ss):
                    for dx in range(ss):
                        acc += rgb[y * ss + dy, x * ss + dx, c]
                v = np.rint(acc / inv)
                out[y, x, c] = np.uint8(min(max(v, np.float32(0.0)), np.float32(255.0)))
            out[y, x, 3] = 255
