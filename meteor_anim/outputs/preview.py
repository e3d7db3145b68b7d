"""Rendered previews: a skinned character drawn on the CPU, no GPU, no window -- a still,
a contact sheet, or the frames of a whole move (written by :mod:`.movie`).

The mesh is skinned by the runtime at each requested time, projected orthographically by a
camera in front of the character (it faces -Y in its native Z-up space) turned by ``yaw``
and looking down by ``pitch``, and drawn by the compiled rasteriser of :mod:`.raster`:
depth-tested, textures filtered bilinearly, "ALPHA" materials alpha-tested at 0.5 (or
blended back to front with ``alpha="blend"``), lit by one directional light.  Under it a
ground grid with a soft (blurred) shadow; everything is drawn ``supersample`` times larger
and averaged down (anti-aliasing).  All frames of a move share one framing, so root
motion shows.
"""
from __future__ import annotations

import io
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .._atomic import atomic_write_bytes
from ..errors import MeteorError, MissingDataError
from ..model.character import Character

if TYPE_CHECKING:
    from ..play.weapons import HeldWeapon
    from .weapon_draw import WeaponMesh

__all__ = ["BACKGROUND", "PreviewOptions", "render", "render_frames", "render_sequence", "contact_sheet",
           "png_bytes", "gif_bytes", "render_to_file", "move_times", "default_threads"]

#: background colour (RGBA)
BACKGROUND = (40, 44, 52, 255)
_GROUND = np.array([58.0, 63.0, 72.0])
_LINE = np.array([92.0, 98.0, 108.0])
Bounds = Tuple[np.ndarray, np.ndarray]


@dataclass
class PreviewOptions:
    """How a preview is drawn (the ``render`` command's options map onto these)."""

    size: int = 512            # width and height in pixels, unless width/height are given
    yaw: float = 0.0           # turn the camera around the character (degrees, + = to its left)
    margin: float = 0.06       # empty border, as a fraction of the image
    textured: bool = True
    width: Optional[int] = None
    height: Optional[int] = None
    pitch: float = 10.0        # the camera looks down by this many degrees (0: straight from the front)
    alpha: str = "mask"        # "ALPHA" materials: "mask" (alpha test at 0.5) or "blend"
    supersample: int = 3       # drawn this many times larger, then averaged down
    ground: bool = True        # ground grid and soft shadow

    def __post_init__(self) -> None:
        for name in ("size", "width", "height"):
            v = getattr(self, name)
            if v is not None and not 1 <= int(v) <= 8192:
                raise MeteorError(f"preview {name} must be 1-8192 pixels, not {v}")
        if not 1 <= int(self.supersample) <= 8:
            raise MeteorError(f"supersample must be 1-8, not {self.supersample}")
        if self.alpha not in ("mask", "blend"):
            raise MeteorError(f"unknown alpha mode {self.alpha!r}; expected mask or blend")
        for name, lo, hi in (("yaw", -3600.0, 3600.0), ("pitch", -89.0, 89.0), ("margin", 0.0, 0.45)):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and lo <= v <= hi):
                raise MeteorError(f"preview {name} must be a number in {lo:g}..{hi:g}, not {v}")

    @property
    def dims(self) -> Tuple[int, int]:
        """(width, height) of the image."""
        return int(self.width or self.size), int(self.height or self.size)


# ---------------------------------------------------------------------------------------
# camera, skinning, framing
# ---------------------------------------------------------------------------------------
def _camera(yaw: float, pitch: float = 0.0) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, forward) unit axes of a camera in front of the character (which faces -Y),
    turned by ``yaw`` and looking down by ``pitch`` (degrees)."""
    a, b = np.radians(yaw), np.radians(pitch)
    right = np.array([np.cos(a), np.sin(a), 0.0])
    flat = np.array([-np.sin(a), np.cos(a), 0.0])           # horizontal, into the picture
    z = np.array([0.0, 0.0, 1.0])
    fwd = np.cos(b) * flat - np.sin(b) * z
    up = np.sin(b) * flat + np.cos(b) * z
    return right, up, fwd


def _skinned_many(ch: Character, local: Sequence[Tuple[np.ndarray, np.ndarray]]) -> Tuple[np.ndarray, np.ndarray]:
    """(F,V,3) positions and normals (float64) for F local poses, skinned in one batch."""
    from ..play.character import skin_pose
    if ch.mesh is None:
        raise MissingDataError(f"character {ch.number}: no mesh to render")
    rot = np.stack([r for r, _ in local])
    trans = np.stack([t for _, t in local])
    pos, nrm = skin_pose(ch, rot, trans, with_normals=True)
    assert nrm is not None    # with_normals=True
    return np.asarray(pos, np.float64), np.asarray(nrm, np.float64)


def _pose_locals(ch: Character, pose_id: int, times: Union[Sequence[float], np.ndarray]) -> List[Tuple[np.ndarray, np.ndarray]]:
    from ..runtime.sample import sample
    clip = ch.clip(pose_id)
    ka, kb, alpha = clip.locate(np.asarray(times, np.float64))
    rot, trans = sample(clip.rotations, clip.translations, ka, kb, alpha)
    return [(rot[i], trans[i]) for i in range(len(times))]


def _bounds(positions: np.ndarray, opt: PreviewOptions) -> Bounds:
    """Screen-space (lo, hi) of every vertex of every frame: one framing for all."""
    right, up, _ = _camera(opt.yaw, opt.pitch)
    p = positions.reshape(-1, 3)
    sx, sy = p @ right, p @ up
    return np.array([sx.min(), sy.min()]), np.array([sx.max(), sy.max()])


def _ground_level(ch: Character) -> float:
    """Height of the floor: the lowest point of the mesh in its rest (bind) pose."""
    assert ch.mesh is not None
    return float(np.min(ch.mesh.positions[:, 2])) if ch.mesh.num_vertices else 0.0


# ---------------------------------------------------------------------------------------
# drawing one frame
# ---------------------------------------------------------------------------------------
class _Scene:
    """What every frame of one render shares: textures, material modes, framing, floor."""

    def __init__(self, ch: Character, opt: PreviewOptions, bounds: Bounds, centre_xy: np.ndarray,
                 weapon: Optional["WeaponMesh"] = None, trail_rgba: Optional[np.ndarray] = None) -> None:
        from ..formats.texture import read_texture
        from .raster import MODE_BLEND, MODE_MASK, MODE_OPAQUE, pack_textures
        assert ch.mesh is not None
        mesh = ch.mesh
        self.ch, self.opt = ch, opt
        images: List[Optional[np.ndarray]] = []
        cache: Dict[Path, int] = {}
        mat_tex = np.zeros(max(len(mesh.materials), 1), np.int64)
        mat_mode = np.zeros(max(len(mesh.materials), 1), np.int64)
        for i, mm in enumerate(mesh.materials):
            path = mm.texture_path if opt.textured else None
            if opt.textured and path is None and mm.material.has_texture:
                # not in the folder (e.g. the characters/ subfolder given without textures/)
                note = f"character {ch.number}: texture {mm.material.texture} not found; drawn without it"
                if note not in ch.notes:
                    ch.notes.append(note)
            if path is not None and path not in cache:
                try:
                    images.append(read_texture(path).rgba)
                    cache[path] = len(images) - 1
                except MeteorError as e:
                    # the exporter's rule: drawn without it, said once (in the character's notes)
                    note = f"character {ch.number}: texture {mm.material.texture}: {e}; drawn without it"
                    if note not in ch.notes:
                        ch.notes.append(note)
                    cache[path] = -1
            if path is not None and cache[path] < 0:
                path = None
            if path is None:
                images.append(None)
                mat_tex[i] = len(images) - 1
            else:
                mat_tex[i] = cache[path]
            alpha = mm.alpha_blend and path is not None
            mat_mode[i] = (MODE_BLEND if opt.alpha == "blend" else MODE_MASK) if alpha else MODE_OPAQUE
        if not images:
            images.append(None)
        # a weapon's parts (issue 23): more triangles after the character's, their own textures
        w_first = len(images)
        if weapon is not None:
            images.extend(weapon.images)
        self.trail_tex = -1
        if trail_rgba is not None:
            images.append(trail_rgba)
            self.trail_tex = len(images) - 1
        self.flat, self.meta = pack_textures(images)
        tm = np.asarray(mesh.triangle_materials, np.int64)
        ok = (tm >= 0) & (tm < len(mesh.materials))
        tm = np.where(ok, tm, 0)
        self.tris = np.ascontiguousarray(mesh.triangles, np.int64)
        self.tri_tex = np.ascontiguousarray(mat_tex[tm] if len(mesh.materials) else np.zeros(len(tm), np.int64))
        self.tri_mode = np.ascontiguousarray(mat_mode[tm] if len(mesh.materials) else np.zeros(len(tm), np.int64))
        uv = np.asarray(mesh.uvs, np.float64)
        if weapon is not None and len(weapon.triangles):
            self.tris = np.ascontiguousarray(np.concatenate([self.tris, weapon.triangles + mesh.num_vertices]))
            self.tri_tex = np.ascontiguousarray(np.concatenate([self.tri_tex, weapon.tri_image + w_first]))
            self.tri_mode = np.ascontiguousarray(np.concatenate([self.tri_mode,
                                                                 np.full(len(weapon.triangles), MODE_OPAQUE)]))
            uv = np.concatenate([uv, weapon.uvs])
        self.blend = np.nonzero(self.tri_mode == MODE_BLEND)[0]
        self.solid = np.nonzero(self.tri_mode != MODE_BLEND)[0]
        self.uv = np.ascontiguousarray(uv, np.float64)
        w, h = opt.dims
        ss = int(opt.supersample)
        self.w, self.h, self.ss = w * ss, h * ss, ss
        lo, hi = bounds
        span = np.maximum(hi - lo, 1e-9) * (1 + 2 * opt.margin)
        self.scale = float(min(self.w / span[0], self.h / span[1]))
        self.centre = (lo + hi) / 2
        self.right, self.up, self.fwd = _camera(opt.yaw, opt.pitch)
        flat = np.array([-np.sin(np.radians(opt.yaw)), np.cos(np.radians(opt.yaw)), 0.0])
        light = 0.35 * self.right - 0.8 * flat + 0.5 * np.array([0.0, 0.0, 1.0])
        self.light = light / np.linalg.norm(light)
        self.floor = _ground_level(ch)
        self.height = float(max(hi[1] - lo[1], 1e-6))
        self.centre_xy = centre_xy
        self._ground: Optional[Tuple[np.ndarray, np.ndarray]] = None
        self._ground_ready: Optional[Tuple[np.ndarray, np.ndarray, bool]] = None

    def project(self, p: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        sx, sy = p @ self.right, p @ self.up
        px = (sx - self.centre[0]) * self.scale + self.w / 2
        py = self.h / 2 - (sy - self.centre[1]) * self.scale
        return np.ascontiguousarray(px), np.ascontiguousarray(py), np.ascontiguousarray(p @ self.fwd)

    def ground(self) -> Tuple[np.ndarray, np.ndarray]:
        """(rgb, depth) of the floor with its grid, fading out away from the character (the
        same for every frame: computed once)."""
        if self._ground is not None:
            return self._ground
        rgb = np.empty((self.h, self.w, 3), np.float32)
        rgb[:] = np.array(BACKGROUND[:3], np.float32)
        depth = np.full((self.h, self.w), np.inf)
        if self.opt.ground and abs(self.fwd[2]) > 1e-3:
            from .raster import draw_ground
            cam = np.zeros((4, 4))
            cam[:3, :3] = [self.right, self.up, self.fwd]
            cam[3, :3] = [self.centre[0], self.centre[1], self.scale]
            draw_ground(rgb, depth, cam, self.floor, _grid_step(self.height), 0.75 * self.ss / self.scale,
                        float(self.centre_xy[0]), float(self.centre_xy[1]), 2.2 * self.height,
                        _GROUND, _LINE, np.array(BACKGROUND[:3], np.float64))
        self._ground = (rgb, depth)
        return self._ground

    def shadow(self, p: np.ndarray) -> np.ndarray:
        """(H,W) 0..1 darkening: the mesh flattened onto the floor along a steep light, blurred."""
        from PIL import Image, ImageFilter

        from .raster import cover_triangles
        px, py, _ = self.project(_on_floor(p, self.floor))
        mask = np.zeros((self.h, self.w), np.float32)
        cover_triangles(self.tris, px, py, mask)
        radius = max(1.0, 0.025 * self.height * self.scale)
        img = Image.fromarray((mask * 255).astype(np.uint8), "L").filter(ImageFilter.GaussianBlur(radius))
        return np.asarray(img, np.float32) / 255.0

    def draw(self, p: np.ndarray, n: np.ndarray, trail: Optional[Tuple[np.ndarray, np.ndarray]] = None
             ) -> np.ndarray:
        """The (h,w,4) uint8 picture of one skinned pose (and weapon; ``trail``: a ribbon's
        world vertices and triangles, drawn translucent last).  Thread-safe once :meth:`ground`
        has run (the kernels release the GIL: :func:`render_frames` draws frames in threads)."""
        from .raster import draw_triangles, finish, shade_ground
        g_rgb, g_depth, g_any = self.ground_cached()
        zbuf = g_depth.copy()
        if self.opt.ground and g_any:
            rgb = np.empty_like(g_rgb)
            shade_ground(g_rgb, self.shadow(p), rgb)
        else:
            rgb = g_rgb.copy()
        px, py, depth = self.project(p)
        shade = np.ascontiguousarray(0.35 + 0.65 * np.clip(n @ self.light, 0.0, 1.0))
        draw_triangles(self.tris, self.solid, px, py, depth, shade, self.uv, self.tri_tex, self.tri_mode,
                       self.flat, self.meta, rgb, zbuf)
        if len(self.blend):   # blended cut-outs after everything solid, far to near, no depth writes
            far = np.argsort(-depth[self.tris[self.blend]].mean(axis=1), kind="stable")
            draw_triangles(self.tris, np.ascontiguousarray(self.blend[far]), px, py, depth, shade, self.uv,
                           self.tri_tex, self.tri_mode, self.flat, self.meta, rgb, zbuf)
        if trail is not None and len(trail[1]) and self.trail_tex >= 0:
            from .raster import MODE_BLEND
            tv, tt = trail
            tx, ty, tz = self.project(np.asarray(tv, np.float64))
            m = len(tv)
            k = len(tt)
            draw_triangles(np.ascontiguousarray(tt, np.int64), np.arange(k, dtype=np.int64), tx, ty, tz,
                           np.ones(m), np.full((m, 2), 0.5), np.full(k, self.trail_tex, np.int64),
                           np.full(k, MODE_BLEND, np.int64), self.flat, self.meta, rgb, zbuf)
        out = np.empty((self.h // self.ss, self.w // self.ss, 4), np.uint8)
        finish(rgb, self.ss, out)
        return out

    def ground_cached(self) -> Tuple[np.ndarray, np.ndarray, bool]:
        """:meth:`ground` with its depth's non-finite values made +inf and whether any
        floor was drawn: worked out once, not per frame."""
        if self._ground_ready is None:
            rgb, depth = self.ground()
            fin = np.isfinite(depth)
            depth = np.where(fin, depth, np.inf)
            self._ground_ready = (rgb, depth, bool(fin.any()))
        return self._ground_ready


def _grid_step(height: float) -> float:
    """A round grid spacing of about a quarter of the character's height."""
    raw = height / 4
    mag = 10.0 ** np.floor(np.log10(raw))
    return float(min((1, 2, 5, 10), key=lambda m: abs(m * mag - raw)) * mag)


def _scene(ch: Character, positions: np.ndarray, opt: PreviewOptions, weapon: Optional["WeaponMesh"] = None,
           trail_rgba: Optional[np.ndarray] = None) -> _Scene:
    """The scene of a render: framed on every vertex of every frame, and with a ground, on
    the shadow they cast too."""
    p = positions.reshape(-1, 3)
    centre = p.mean(axis=0)[:2]
    if opt.ground and abs(opt.pitch) > 0.1:
        p = np.concatenate([p, _on_floor(p, _ground_level(ch))])
    return _Scene(ch, opt, _bounds(p, opt), centre, weapon, trail_rgba)


def _armed(ch: Character, held: Optional["HeldWeapon"], local: Sequence[Tuple[np.ndarray, np.ndarray]],
           p: np.ndarray, n: np.ndarray, opt: PreviewOptions,
           place: Optional[Callable[[np.ndarray, np.ndarray], Tuple[np.ndarray, np.ndarray]]] = None):
    """(positions, normals, weapon mesh) with the weapon's vertices after the character's
    (``place`` moves the skeleton's world poses into the world first, as the frames are)."""
    if held is None:
        return p, n, None
    from ..runtime.local_to_model import local_to_model
    from .weapon_draw import place_weapon, weapon_mesh
    wm = weapon_mesh(held, opt.textured)
    for note in wm.notes:
        if note not in ch.notes:
            ch.notes.append(note)
    if not wm.num_vertices:
        return p, n, wm
    rot = np.stack([r for r, _ in local])
    trans = np.stack([t for _, t in local])
    w = local_to_model(ch.skeleton.parents, rot, trans)
    wr, wp = (w.rot, w.pos) if place is None else place(w.rot, w.pos)
    wpos, wnrm = place_weapon(wm, held, wr, wp)
    return np.concatenate([p, wpos], axis=1), np.concatenate([n, wnrm], axis=1), wm


def _held(ch: Character, weapon: Any) -> Optional["HeldWeapon"]:
    if weapon is None:
        return None
    from ..play.weapons import HeldWeapon, hold
    return weapon if isinstance(weapon, HeldWeapon) else hold(ch.skeleton, weapon)


#: direction of the light that casts the ground shadow (steep, from the front right)
_SHADOW_DIR = np.array([0.15, 0.25, -1.0])


def _on_floor(p: np.ndarray, floor: float) -> np.ndarray:
    """Points flattened onto the floor along the shadow light."""
    return p - _SHADOW_DIR[None, :] * ((p[:, 2] - floor) / _SHADOW_DIR[2])[:, None]


# ---------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------
#: bytes per supersampled pixel (measured: a 1024x1024 still at supersample 4, 16.8M
#: pixels, peaked 867 MB over the baseline, 52 bytes a pixel): shared by every frame (the
#: ground's colour and depth, its cleaned depth) and held by each frame being drawn (depth,
#: colour, the shadow mask and its blur)
SHARED_BYTES_PER_PIXEL = 29
FRAME_BYTES_PER_PIXEL = 34
#: bytes kept per output pixel of each finished frame (the RGBA frame, the encoder's copy)
KEPT_BYTES_PER_PIXEL = 8


def render_memory(opt: PreviewOptions, frames: int = 1, threads: int = 1) -> int:
    """Estimated peak bytes of drawing ``frames`` pictures ``threads`` at a time."""
    w, h = opt.dims
    ss = int(opt.supersample)
    big = (w * ss) * (h * ss)
    return big * (SHARED_BYTES_PER_PIXEL + FRAME_BYTES_PER_PIXEL * max(1, min(threads, frames))) \
        + frames * w * h * KEPT_BYTES_PER_PIXEL


def check_memory(opt: PreviewOptions, frames: int = 1, threads: int = 1) -> None:
    """:class:`meteor_anim._budget.BudgetError` before anything is drawn when the buffers
    would be over the memory budget (``--size 4096 --supersample 8`` asked for 32768x32768
    buffers, ~50 GB)."""
    from .._budget import check
    w, h = opt.dims
    ss = int(opt.supersample)
    what = f"render {w}x{h} at --supersample {ss} ({w * ss}x{h * ss} buffers" + \
        (f", {frames} frames)" if frames > 1 else ")")
    check(render_memory(opt, frames, 1), what, "--size or --supersample" + (" or --frames" if frames > 1 else ""))


def _threads_within_budget(opt: PreviewOptions, frames: int, threads: int) -> int:
    """``threads`` lowered until the frames drawn at once fit the memory budget (the same
    pictures either way; :func:`check_memory` made sure one fits)."""
    from .._budget import memory_budget
    budget = memory_budget()
    while threads > 1 and render_memory(opt, frames, threads) > budget:
        threads -= 1
    return threads


def render(ch: Character, *, options: Optional[PreviewOptions] = None,
           bounds: Optional[Bounds] = None, weapon: Any = None, **pose) -> np.ndarray:
    """(H,W,4) uint8 RGBA image of ``ch`` at ``pose`` (``rest=True``, ``pose=P, time=T``,
    or ``frame=F, source=S`` as :func:`meteor_anim.play.character.local_pose`).
    ``bounds`` (screen-space lo, hi) fixes the framing.  ``weapon`` (a Weapon or
    HeldWeapon) is drawn in the hands, with its trail when ``pose``'s window is open."""
    from ..play.character import local_pose
    opt = options or PreviewOptions()
    check_memory(opt)
    local = [local_pose(ch, **pose)]
    p, n = _skinned_many(ch, local)
    held = _held(ch, weapon)
    p, n, wm = _armed(ch, held, local, p, n, opt)
    trail = None
    if held is not None and pose.get("pose") is not None:
        from .weapon_draw import pose_trail
        trail = pose_trail(ch, held, int(pose["pose"]), [float(pose.get("time", 0.0))])
    rgba = None if trail is None else trail.rgba
    sc = (_scene(ch, p, opt, wm, rgba) if bounds is None
          else _Scene(ch, opt, bounds, p[0].mean(axis=0)[:2], wm, rgba))
    return sc.draw(p[0], n[0], None if trail is None else trail.at(float(pose.get("time", 0.0))))


def move_times(duration: float, fps: float, frames: Optional[int] = None) -> np.ndarray:
    """Play times of an animated render: ``frames`` (default one pass: duration x fps,
    at least 1) at ``1/fps`` apart from 0."""
    if not (np.isfinite(fps) and fps > 0):
        raise MeteorError(f"fps must be a positive number, not {fps}")
    n = int(frames) if frames is not None else max(1, int(round(duration * fps)))
    if n < 1:
        raise MeteorError(f"an animation needs at least one frame, not {n}")
    return np.arange(n, dtype=np.float64) / float(fps)


#: frames drawn at once by default: each holds ~100 MB of supersampled buffers at 512x512
MAX_DEFAULT_THREADS = 4

Progress = Callable[[int, int], None]


def default_threads() -> int:
    """Threads for drawing frames: the machine's cores, at most :data:`MAX_DEFAULT_THREADS`."""
    return max(1, min(os.cpu_count() or 1, MAX_DEFAULT_THREADS))


def _draw_all(sc: _Scene, p: np.ndarray, n: np.ndarray, threads: Optional[int],
              progress: Optional[Progress], trails: Optional[Sequence[Any]] = None) -> List[np.ndarray]:
    """Every frame of a scene, in order.  The drawing kernels and Pillow's blur release the
    GIL, so frames are drawn in ``threads`` threads (default :func:`default_threads`) with
    the same result as one by one; ``progress(done, total)`` after each frame, in order."""
    count = len(p)
    t = default_threads() if threads is None else int(threads)
    if t < 1:
        raise MeteorError(f"threads must be at least 1, not {threads}")
    t = _threads_within_budget(sc.opt, count, t)
    sc.ground_cached()                     # shared by every frame: made before the threads start
    out: List[np.ndarray] = []
    if t == 1 or count < 2:
        frames = (sc.draw(p[i], n[i], None if trails is None else trails[i]) for i in range(count))
        for img in frames:
            out.append(img)
            if progress is not None:
                progress(len(out), count)
        return out
    with ThreadPoolExecutor(max_workers=min(t, count), thread_name_prefix="meteor-render") as ex:
        for img in ex.map(lambda i: sc.draw(p[i], n[i], None if trails is None else trails[i]), range(count)):
            out.append(img)
            if progress is not None:
                progress(len(out), count)
    return out


def render_frames(ch: Character, pose_id: int, times: Union[Sequence[float], np.ndarray], *,
                  options: Optional[PreviewOptions] = None, threads: Optional[int] = None,
                  progress: Optional[Progress] = None, weapon: Any = None) -> List[np.ndarray]:
    """RGBA images of pose ``pose_id`` at each play time (loops wrap at the game's loop,
    one-shot poses hold their end), all in one framing.  ``threads``: frames drawn at
    once (default: the cores, at most 4; the same images either way); ``progress(done,
    total)`` is called as frames are done; ``weapon`` is drawn in the hands, with the
    pose's trail while its window is open (play/trails.py)."""
    opt = options or PreviewOptions()
    check_memory(opt, len(times))
    local = _pose_locals(ch, pose_id, times)
    p, n = _skinned_many(ch, local)
    held = _held(ch, weapon)
    p, n, wm = _armed(ch, held, local, p, n, opt)
    trail = None
    if held is not None:
        from .weapon_draw import pose_trail
        trail = pose_trail(ch, held, pose_id, list(np.asarray(times, np.float64)))
    sc = _scene(ch, p, opt, wm, None if trail is None else trail.rgba)
    trails = None if trail is None else [trail.at(float(t)) for t in np.asarray(times, np.float64)]
    return _draw_all(sc, p, n, threads, progress, trails)


def png_bytes(image: np.ndarray) -> bytes:
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(image, "RGBA").save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def render_to_file(ch: Character, path: Path, *, overwrite: bool = False,
                   options: Optional[PreviewOptions] = None, weapon: Any = None, **pose) -> Tuple[Path, np.ndarray]:
    """Render and write a PNG atomically (temporary file, then rename)."""
    image = render(ch, options=options, weapon=weapon, **pose)
    return atomic_write_bytes(path, png_bytes(image), overwrite=overwrite), image


def contact_sheet(ch: Character, pose_id: int, count: int, *, columns: int = 4,
                  options: Optional[PreviewOptions] = None, labels: bool = True, weapon: Any = None) -> np.ndarray:
    """``count`` renders evenly spaced over one pass of a pose, tiled ``columns`` wide, in
    one framing; each tile carries the pose's id and name and its time (``labels``)."""
    if count < 1:
        raise MeteorError("a contact sheet needs at least one frame")
    duration = ch.clip(pose_id).duration
    times = np.linspace(0.0, duration, count, endpoint=False) if count > 1 else np.array([0.0])
    tiles = render_frames(ch, pose_id, times, options=options, weapon=weapon)
    if labels:
        pose = ch.pose(pose_id)
        head = f"pose {pose_id}" + (f" {pose.name}" if pose.name else "")
        tiles = [_label(t, [head, f"{s:.3f} s"]) for t, s in zip(tiles, times)]
    cols = max(1, min(columns, count))
    rows = -(-count // cols)
    th, tw = tiles[0].shape[:2]
    sheet = np.empty((rows * th, cols * tw, 4), np.uint8)
    sheet[:] = BACKGROUND
    for idx, tile in enumerate(tiles):
        r, c = divmod(idx, cols)
        sheet[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = tile
    return sheet


def _label(tile: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """The tile with ``lines`` in its top-left corner (CJK names in the shipped font)."""
    from PIL import Image

    from .labels import draw_label
    im = Image.fromarray(tile, "RGBA")
    size = max(9, min(tile.shape[0], tile.shape[1]) // 20)   # two lines: small enough to leave the head clear
    draw_label(im, list(lines), size, tile.shape[1])
    return np.asarray(im)


def render_sequence(ch: Character, local_rot: np.ndarray, local_trans: np.ndarray, *,
                    positions: Optional[np.ndarray] = None, facing_deg: Optional[np.ndarray] = None,
                    options: Optional[PreviewOptions] = None, threads: Optional[int] = None,
                    progress: Optional[Progress] = None, weapon: Any = None,
                    trail: Optional[Tuple[np.ndarray, np.ndarray, Any]] = None) -> List[np.ndarray]:
    """Frames of ``ch`` at ``F`` local poses ``(F,N,4)``/``(F,N,3)`` (e.g. an action player's
    ticks), each turned by ``facing_deg[f]`` about +Z and moved to ``positions[f]`` (world,
    native), all drawn with one framing so the travel shows.  (H,W,4) uint8 RGBA each;
    ``threads`` and ``progress`` as for :func:`render_frames`.  ``weapon`` is drawn in the
    hands; ``trail`` = (tick times (F,), window open per tick (F,), a ``TrailSpec`` for the
    life time and colour) draws its ribbon from the ticks whose window is open."""
    rot = np.asarray(local_rot, np.float32)
    trans = np.asarray(local_trans, np.float32)
    if rot.ndim != 3 or trans.shape != rot.shape[:2] + (3,):
        raise ValueError(f"local poses must be (F,N,4) and (F,N,3), got {rot.shape} and {trans.shape}")
    f = len(rot)
    check_memory(options or PreviewOptions(), f)
    local = [(rot[i], trans[i]) for i in range(f)]
    p, n = _skinned_many(ch, local)
    a = None if facing_deg is None else np.radians(np.asarray(facing_deg, np.float64).reshape(f))
    off = None if positions is None else np.asarray(positions, np.float64).reshape(f, 1, 3)

    def place(pts: np.ndarray, normals: Optional[np.ndarray] = None) -> None:
        for arr in (pts,) if normals is None else (pts, normals):
            if a is not None:
                c, s_ = np.cos(a)[:, None], np.sin(a)[:, None]
                x, y = arr[..., 0].copy(), arr[..., 1].copy()
                arr[..., 0], arr[..., 1] = c * x - s_ * y, s_ * x + c * y
        if off is not None:
            pts += off

    def place_world(wr: np.ndarray, wp: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        from ..runtime import quat
        wp = np.asarray(wp, np.float64).copy()
        wr = np.asarray(wr, np.float64)
        place(wp)
        if a is not None:
            qz = np.stack([np.cos(a / 2), np.zeros(f), np.zeros(f), np.sin(a / 2)], axis=1)[:, None]
            wr = quat.mul(qz, wr)
        return wr, wp

    place(p, n)
    held = _held(ch, weapon)
    p, n, wm = _armed(ch, held, local, p, n, options or PreviewOptions(), place_world)
    if not np.isfinite(p).all():
        raise ValueError("render_sequence: poses or positions are not finite")
    trails = None
    rgba = None
    if held is not None and trail is not None:
        from ..runtime.local_to_model import local_to_model
        from .weapon_draw import sequence_trail
        times, open_, spec = trail
        w = local_to_model(ch.skeleton.parents, rot, trans)
        wr, wp = place_world(w.rot, w.pos)
        tr = sequence_trail(held, wr, wp, np.asarray(times, np.float64), np.asarray(open_, bool), spec)
        rgba = tr.rgba
        trails = [tr.at(float(t)) for t in np.asarray(times, np.float64)]
    sc = _scene(ch, p, options or PreviewOptions(), wm, rgba)
    return _draw_all(sc, p, n, threads, progress, trails)


def gif_bytes(frames: Sequence[np.ndarray], fps: float) -> bytes:
    """An endlessly looping animated GIF of RGBA ``frames`` at ``fps`` (see
    :func:`meteor_anim.outputs.movie.encode`)."""
    from .movie import encode
    if not frames:
        raise ValueError("a GIF needs at least one frame")
    if not (np.isfinite(fps) and 0 < fps <= 100):
        raise ValueError(f"fps must be in (0, 100], not {fps}")
    return encode(frames, "gif", fps)
