"""Rendered frames to a file, the format chosen by the extension: PNG (a still), GIF and
WebP (Pillow; animated when there is more than one frame) and MP4 (H.264 through the
ffmpeg that the imageio-ffmpeg wheel ships).  Written atomically, never clobbering unless
asked.  An unknown extension is an error, not PNG bytes under another name."""
from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import List, Sequence, Union

import numpy as np

from .._atomic import atomic_write_bytes
from ..errors import MeteorError, OutputError

__all__ = ["EXTENSIONS", "ANIMATED", "render_format", "encode", "write_render"]

#: output extensions and their format
EXTENSIONS = {".png": "png", ".gif": "gif", ".webp": "webp", ".mp4": "mp4"}
#: formats that hold a moving picture
ANIMATED = ("gif", "webp", "mp4")


def render_format(path: Union[str, "os.PathLike[str]"]) -> str:
    """The format of an output path from its extension (case-insensitive)."""
    ext = Path(path).suffix.lower()
    fmt = EXTENSIONS.get(ext)
    if fmt is None:
        raise MeteorError(f"{path}: unknown output extension {ext or '(none)'!r}; "
                          f"expected one of {', '.join(EXTENSIONS)}")
    return fmt


def _rgb(frames: Sequence[np.ndarray]) -> List[np.ndarray]:
    out = []
    for f in frames:
        a = np.asarray(f)
        if a.ndim != 3 or a.shape[2] not in (3, 4) or a.dtype != np.uint8:
            raise MeteorError(f"a frame must be (H,W,3|4) uint8, not {a.shape} {a.dtype}")
        out.append(np.ascontiguousarray(a[..., :3]))
    if not out:
        raise MeteorError("nothing to write: no frames")
    if any(f.shape != out[0].shape for f in out):
        raise MeteorError("every frame of an animation must have the same size")
    return out


def encode(frames: Sequence[np.ndarray], fmt: str, fps: float = 30.0) -> bytes:
    """The bytes of ``frames`` (RGBA or RGB uint8) as ``fmt`` at ``fps`` frames a second."""
    from PIL import Image
    rgb = _rgb(frames)
    if not (np.isfinite(fps) and 0 < fps <= 240):
        raise MeteorError(f"fps must be in 0..240, not {fps}")
    ms = max(10, int(round(1000.0 / fps)))
    buf = io.BytesIO()
    if fmt == "png":
        if len(rgb) != 1:
            raise MeteorError(f"a PNG holds one picture, not {len(rgb)} frames; write .gif, .webp or .mp4")
        Image.fromarray(rgb[0], "RGB").save(buf, format="PNG")
    elif fmt == "gif":
        # one palette from a montage of up to 8 frames, so colours do not flicker; delays are
        # whole centiseconds, the rounding spread so the total time is right.  Identical
        # consecutive frames are merged by Pillow (their durations add up).
        picks = np.unique(np.linspace(0, len(rgb) - 1, min(8, len(rgb))).astype(int))
        montage = np.ascontiguousarray(np.concatenate([rgb[i] for i in picks], axis=0))
        pal = Image.fromarray(montage, "RGB").quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        ims = [Image.fromarray(f, "RGB").quantize(palette=pal, dither=Image.Dither.NONE) for f in rgb]
        ends = np.round(np.arange(1, len(ims) + 1) * (100.0 / fps)).astype(int)
        delays = [int(d) * 10 for d in np.maximum(np.diff(np.concatenate([[0], ends])), 2)]
        ims[0].save(buf, format="GIF", save_all=True, append_images=ims[1:], duration=delays, loop=0,
                    disposal=1, optimize=False)
    elif fmt == "webp":
        ims = [Image.fromarray(f, "RGB") for f in rgb]
        ims[0].save(buf, format="WEBP", save_all=True, append_images=ims[1:], duration=ms, loop=0, quality=90,
                    method=4)
    elif fmt == "mp4":
        return _mp4(rgb, fps)
    else:
        raise MeteorError(f"unknown render format {fmt!r}; expected one of {', '.join(EXTENSIONS.values())}")
    return buf.getvalue()


def _mp4(rgb: List[np.ndarray], fps: float) -> bytes:
    h, w = rgb[0].shape[:2]
    if w % 2 or h % 2:
        raise MeteorError(f"an MP4 needs an even width and height, not {w}x{h}")
    try:
        import imageio_ffmpeg
    except ImportError:
        raise MeteorError("writing .mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg)") from None
    with tempfile.TemporaryDirectory(prefix="meteor-anim-mp4-") as tmp:
        path = os.path.join(tmp, "out.mp4")
        writer = imageio_ffmpeg.write_frames(path, (w, h), fps=float(fps), codec="libx264", pix_fmt_in="rgb24",
                                             pix_fmt_out="yuv420p", macro_block_size=2, quality=8,
                                             ffmpeg_log_level="error",
                                             output_params=["-movflags", "+faststart"])
        try:
            writer.send(None)
            for f in rgb:
                writer.send(np.ascontiguousarray(f))
        finally:
            writer.close()
        return Path(path).read_bytes()


def write_render(path: Union[str, "os.PathLike[str]"], frames: Sequence[np.ndarray], *, fps: float = 30.0,
                 overwrite: bool = False) -> Path:
    """Encode ``frames`` by the extension of ``path`` and write it atomically."""
    fmt = render_format(path)
    if not overwrite and Path(path).exists():
        raise OutputError(f"{path}: exists; use --force to overwrite")
    return atomic_write_bytes(path, encode(frames, fmt, fps), overwrite=overwrite)
