"""Rendered previews: a skinned character drawn to a PNG on the CPU, no GPU, no window.

A small z-buffered triangle rasteriser over numpy: the mesh is skinned by the runtime at
the requested pose, projected orthographically from the front (the character faces -Y in
its native Z-up space), textured from its materials and lit with one directional light.
Enough to check an export, a pose or a texture at a glance, or to make contact sheets.
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .._atomic import atomic_write_bytes
from ..errors import MissingDataError
from ..model.character import Character
from ..play.character import local_pose, skin_pose

#: background colour (RGBA)
BACKGROUND = (40, 44, 52, 255)


@dataclass
class PreviewOptions:
    size: int = 512            # image height and width in pixels
    yaw: float = 0.0           # turn the camera around the character (degrees, + = to its left)
    margin: float = 0.06       # empty border, as a fraction of the image
    textured: bool = True


def _texture(path: Optional[Path], cache: Dict[Path, np.ndarray]) -> Optional[np.ndarray]:
    if path is None:
        return None
    img = cache.get(path)
    if img is None:
        from PIL import Image
        with Image.open(path) as im:
            img = np.asarray(im.convert("RGBA"), dtype=np.uint8)
        cache[path] = img
    return img


def _camera(yaw: float) -> Tuple[np.ndarray, np.ndarray]:
    """Right and forward axes of a camera in front of the character (it faces -Y), turned by yaw."""
    a = np.radians(yaw)
    return np.array([np.cos(a), np.sin(a), 0.0]), np.array([-np.sin(a), np.cos(a), 0.0])


def _skinned(ch: Character, **pose) -> Tuple[np.ndarray, np.ndarray]:
    if ch.mesh is None:
        raise MissingDataError(f"character {ch.number}: no mesh to render")
    rot, trans = local_pose(ch, **pose)
    pos, nrm = skin_pose(ch, rot[None], trans[None], with_normals=True)
    assert nrm is not None    # with_normals=True
    return pos[0].astype(np.float64), nrm[0].astype(np.float64)


def _bounds(p: np.ndarray, yaw: float) -> Tuple[np.ndarray, np.ndarray]:
    right, _ = _camera(yaw)
    sx, sy = p @ right, p[:, 2]
    return np.array([sx.min(), sy.min()]), np.array([sx.max(), sy.max()])


def render(ch: Character, *, options: Optional[PreviewOptions] = None,
           bounds: Optional[Tuple[np.ndarray, np.ndarray]] = None, **pose) -> np.ndarray:
    """(H,W,4) uint8 RGBA image of ``ch`` at ``pose`` (``rest=True``, ``pose=P, time=T``,
    or ``frame=F, source=S`` as :func:`meteor_anim.play.character.local_pose`).
    ``bounds`` (screen-space lo, hi) fixes the framing, e.g. across a contact sheet."""
    opt = options or PreviewOptions()
    p, n = _skinned(ch, **pose)
    return _draw(ch, p, n, opt, bounds or _bounds(p, opt.yaw))


def _draw(ch: Character, p: np.ndarray, n: np.ndarray, opt: PreviewOptions,
          bounds: Tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    right, fwd = _camera(opt.yaw)
    sx, sy, depth = p @ right, p[:, 2], p @ fwd
    size = int(opt.size)
    lo, hi = bounds
    span = max(hi - lo) * (1 + 2 * opt.margin) or 1.0
    centre = (lo + hi) / 2
    px = (sx - centre[0]) / span * size + size / 2
    py = size / 2 - (sy - centre[1]) / span * size
    light = np.array([0.35, -0.8, 0.5])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(n @ light, 0.0, 1.0)

    img = np.empty((size, size, 4), np.uint8)
    img[:] = BACKGROUND
    zbuf = np.full((size, size), np.inf)
    cache: Dict[Path, np.ndarray] = {}
    mesh = ch.mesh
    assert mesh is not None  # checked by _skinned
    uv = mesh.uvs.astype(np.float64)
    for tri, mat_index in zip(mesh.triangles, mesh.triangle_materials):
        mm = mesh.materials[mat_index] if 0 <= mat_index < len(mesh.materials) else None
        tex = _texture(mm.texture_path, cache) if (opt.textured and mm is not None) else None
        _raster(tri, px, py, depth, shade, uv, tex, bool(mm is not None and mm.alpha_blend), img, zbuf)
    return img


def _raster(tri: np.ndarray, px: np.ndarray, py: np.ndarray, depth: np.ndarray, shade: np.ndarray,
            uv: np.ndarray, tex: Optional[np.ndarray], alpha_test: bool, img: np.ndarray, zbuf: np.ndarray) -> None:
    """Fill one triangle: barycentric coordinates over its pixel box, depth test, texture, shade."""
    i, j, k = (int(v) for v in tri)
    x0, y0, x1, y1, x2, y2 = px[i], py[i], px[j], py[j], px[k], py[k]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    if abs(area) < 1e-12:
        return
    h, w = zbuf.shape
    xa, xb = max(int(np.floor(min(x0, x1, x2))), 0), min(int(np.ceil(max(x0, x1, x2))), w - 1)
    ya, yb = max(int(np.floor(min(y0, y1, y2))), 0), min(int(np.ceil(max(y0, y1, y2))), h - 1)
    if xa > xb or ya > yb:
        return
    gx, gy = np.meshgrid(np.arange(xa, xb + 1) + 0.5, np.arange(ya, yb + 1) + 0.5)
    b1 = ((gx - x0) * (y2 - y0) - (x2 - x0) * (gy - y0)) / area
    b2 = ((x1 - x0) * (gy - y0) - (gx - x0) * (y1 - y0)) / area
    b0 = 1 - b1 - b2
    inside = (b0 >= 0) & (b1 >= 0) & (b2 >= 0)
    if not inside.any():
        return
    z = b0 * depth[i] + b1 * depth[j] + b2 * depth[k]
    region = zbuf[ya:yb + 1, xa:xb + 1]
    front = inside & (z < region)
    if not front.any():
        return
    s = b0 * shade[i] + b1 * shade[j] + b2 * shade[k]
    if tex is not None:
        u = b0 * uv[i, 0] + b1 * uv[j, 0] + b2 * uv[k, 0]
        v = b0 * uv[i, 1] + b1 * uv[j, 1] + b2 * uv[k, 1]
        th, tw = tex.shape[:2]
        tu = np.mod(np.floor(u * tw), tw).astype(np.int64)
        tv = np.mod(np.floor((1.0 - v) * th), th).astype(np.int64)   # files store v from the bottom
        texel = tex[tv, tu].astype(np.float64)
        if alpha_test:
            front &= texel[..., 3] >= 128
        rgb = texel[..., :3]
    else:
        rgb = np.full(gx.shape + (3,), 200.0)
    region[front] = z[front]
    out = img[ya:yb + 1, xa:xb + 1]
    out[front, :3] = np.clip(rgb[front] * s[front, None], 0, 255).astype(np.uint8)
    out[front, 3] = 255


def png_bytes(image: np.ndarray) -> bytes:
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(image, "RGBA").save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def render_to_file(ch: Character, path: Path, *, overwrite: bool = False,
                   options: Optional[PreviewOptions] = None, **pose) -> Tuple[Path, np.ndarray]:
    """Render and write a PNG atomically (temporary file, then rename)."""
    image = render(ch, options=options, **pose)
    return atomic_write_bytes(path, png_bytes(image), overwrite=overwrite), image


def contact_sheet(ch: Character, pose_id: int, count: int, *, columns: int = 4,
                  options: Optional[PreviewOptions] = None) -> np.ndarray:
    """``count`` renders evenly spaced over one pass of a pose, tiled ``columns`` wide."""
    if count < 1:
        raise ValueError("a contact sheet needs at least one frame")
    duration = ch.clip(pose_id).duration
    times = np.linspace(0.0, duration, count, endpoint=count == 1) if count > 1 else np.array([0.0])
    opt = options or PreviewOptions()
    skinned = [_skinned(ch, pose=pose_id, time=float(t)) for t in times]
    los, his = zip(*(_bounds(p, opt.yaw) for p, _ in skinned))
    frame = (np.min(los, axis=0), np.max(his, axis=0))      # one framing: root motion shows
    tiles = [_draw(ch, p, n, opt, frame) for p, n in skinned]
    cols = max(1, min(columns, count))
    rows = -(-count // cols)
    th, tw = tiles[0].shape[:2]
    sheet = np.empty((rows * th, cols * tw, 4), np.uint8)
    sheet[:] = BACKGROUND
    for idx, tile in enumerate(tiles):
        r, c = divmod(idx, cols)
        sheet[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = tile
    return sheet


def render_sequence(ch: Character, local_rot: np.ndarray, local_trans: np.ndarray, *,
                    positions: Optional[np.ndarray] = None, facing_deg: Optional[np.ndarray] = None,
                    options: Optional[PreviewOptions] = None) -> List[np.ndarray]:
    """Frames of ``ch`` at ``F`` local poses ``(F,N,4)``/``(F,N,3)`` (e.g. an action player's
    ticks), each turned by ``facing_deg[f]`` about +Z and moved to ``positions[f]`` (world,
    native), all drawn with one framing so the travel shows.  (H,W,4) uint8 RGBA each."""
    rot = np.asarray(local_rot, np.float32)
    trans = np.asarray(local_trans, np.float32)
    if rot.ndim != 3 or trans.shape != rot.shape[:2] + (3,):
        raise ValueError(f"local poses must be (F,N,4) and (F,N,3), got {rot.shape} and {trans.shape}")
    if ch.mesh is None:
        raise MissingDataError(f"character {ch.number}: no mesh to render")
    f = len(rot)
    pos, nrm = skin_pose(ch, rot, trans, with_normals=True)
    assert nrm is not None    # with_normals=True
    p = pos.astype(np.float64)
    n = nrm.astype(np.float64)
    if facing_deg is not None:
        a = np.radians(np.asarray(facing_deg, np.float64).reshape(f))
        c, s_ = np.cos(a)[:, None], np.sin(a)[:, None]
        for arr in (p, n):
            x, y = arr[..., 0].copy(), arr[..., 1].copy()
            arr[..., 0], arr[..., 1] = c * x - s_ * y, s_ * x + c * y
    if positions is not None:
        p += np.asarray(positions, np.float64).reshape(f, 1, 3)
    if not np.isfinite(p).all():
        raise ValueError("render_sequence: poses or positions are not finite")
    opt = options or PreviewOptions()
    los, his = zip(*(_bounds(pi, opt.yaw) for pi in p))
    frame = (np.min(los, axis=0), np.max(his, axis=0))
    return [_draw(ch, pi, ni, opt, frame) for pi, ni in zip(p, n)]


def gif_bytes(frames: Sequence[np.ndarray], fps: float) -> bytes:
    """An endlessly looping animated GIF of RGBA ``frames`` at ``fps`` (Pillow; one shared
    palette so colours do not flicker between frames)."""
    from PIL import Image
    if not frames:
        raise ValueError("a GIF needs at least one frame")
    if not (np.isfinite(fps) and 0 < fps <= 100):
        raise ValueError(f"fps must be in (0, 100], not {fps}")
    rgb = [Image.fromarray(np.ascontiguousarray(f[..., :3])) for f in frames]
    picks = np.unique(np.linspace(0, len(frames) - 1, min(8, len(frames))).astype(int))
    montage = np.concatenate([np.asarray(frames[i])[..., :3] for i in picks], axis=0)
    pal = Image.fromarray(np.ascontiguousarray(montage)).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    images = [im.quantize(palette=pal, dither=Image.Dither.NONE) for im in rgb]
    # GIF delays are whole centiseconds: spread the rounding so the total time is right
    ends = np.round(np.arange(1, len(images) + 1) * (100.0 / fps)).astype(int)
    delays = np.maximum(np.diff(np.concatenate([[0], ends])), 2) * 10
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], loop=0,
                   duration=[int(d) for d in delays], disposal=1, optimize=False)
    return buf.getvalue()
