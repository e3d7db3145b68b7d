"""Rendered frames to a file, the format chosen by the extension: PNG (a still), GIF and
WebP (Pillow; animated when there is more than one frame) and MP4 (H.264 through the
ffmpeg that the imageio-ffmpeg wheel ships).  Written atomically, never clobbering unless
asked.  An unknown extension is an error, not PNG bytes under another name."""
from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import List, Optional, Sequence, Union

import numpy as np

from .._atomic import atomic_write_bytes
from ..errors import MeteorError, OutputError

__all__ = ["EXTENSIONS", "ANIMATED", "render_format", "encode", "write_render", "mp4_index_problem"]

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


#: The frame rates a picture sequence may have (slower than one frame in 10 s is not a movie).
MIN_FPS, MAX_FPS = 0.1, 240.0


def encode(frames: Sequence[np.ndarray], fmt: str, fps: float = 30.0) -> bytes:
    """The bytes of ``frames`` (RGBA or RGB uint8) as ``fmt`` at ``fps`` frames a second."""
    from PIL import Image
    rgb = _rgb(frames)
    if not (np.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):     # a tiny fps overflows frame times
        raise MeteorError(f"fps must be in {MIN_FPS:g}..{MAX_FPS:g}, not {fps}")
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


#: seconds ffmpeg may take per frame (plus a minute), then it is killed
MP4_SECONDS_PER_FRAME = 2.0
#: the last bytes of ffmpeg's messages kept for an error
_LOG_TAIL = 600


def _ffmpeg() -> str:
    """The ffmpeg to run: ``IMAGEIO_FFMPEG_EXE`` when set (it must name a program that
    exists), else the one the imageio-ffmpeg wheel ships."""
    import shutil
    exe = os.environ.get("IMAGEIO_FFMPEG_EXE")
    if exe:
        found = shutil.which(exe) if os.sep not in exe else (exe if os.access(exe, os.X_OK) and
                                                            os.path.isfile(exe) else None)
        if found is None:
            raise OutputError(f"IMAGEIO_FFMPEG_EXE={exe[:200]}: no such program; writing .mp4 needs ffmpeg "
                              f"(unset the variable to use the one imageio-ffmpeg ships)")
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        raise MeteorError("writing .mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg)") from None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except (RuntimeError, OSError) as e:
        raise OutputError(f"writing .mp4 needs ffmpeg: {e}") from None


def mp4_index_problem(data: bytes) -> Optional[str]:
    """None when ``data`` is an MP4 whose top-level boxes tile the file and include ``ftyp``,
    ``moov`` (the index a player needs) and ``mdat``; else what is wrong.  A full disk once
    left an 8 KB file with no ``moov`` that replaced a good movie."""
    seen = []
    at, n = 0, len(data)
    while at < n:
        if n - at < 8:
            return f"a {n - at}-byte tail at byte {at} is not a box"
        size, kind = int.from_bytes(data[at:at + 4], "big"), data[at + 4:at + 8]
        head = 8
        if size == 1:
            if n - at < 16:
                return f"box at byte {at} is cut short"
            size, head = int.from_bytes(data[at + 8:at + 16], "big"), 16
        elif size == 0:
            size = n - at
        if size < head or at + size > n:
            return f"box {kind!r} at byte {at} claims {size} bytes; {n - at} are left"
        seen.append(kind)
        at += size
    for need in (b"ftyp", b"moov", b"mdat"):
        if need not in seen:
            return f"no {need.decode()} box" + (" (the index: the encode did not finish)" if need == b"moov" else "")
    return None


def _mp4(rgb: List[np.ndarray], fps: float) -> bytes:
    """H.264 through ffmpeg (the command imageio-ffmpeg's writer builds, run here so its exit
    status, its messages and a missing program are seen), the result's index checked."""
    import subprocess
    from fractions import Fraction
    h, w = rgb[0].shape[:2]
    if w % 2 or h % 2:
        raise MeteorError(f"an MP4 needs an even width and height, not {w}x{h}")
    exe = _ffmpeg()
    rate = Fraction(float(fps)).limit_denominator()
    with tempfile.TemporaryDirectory(prefix="meteor-anim-mp4-") as tmp:
        path = os.path.join(tmp, "out.mp4")
        cmd = [exe, "-y", "-f", "rawvideo", "-vcodec", "rawvideo", "-s", f"{w}x{h}", "-pix_fmt", "rgb24",
               "-r", str(rate), "-i", "-", "-an", "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-crf", "10",
               "-v", "error", "-movflags", "+faststart", path]
        log_path = os.path.join(tmp, "ffmpeg.log")
        with open(log_path, "wb") as log:
            try:
                proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=log)
            except OSError as e:
                raise OutputError(f"cannot run ffmpeg ({exe[:200]}): {e.strerror or e}") from None
            broken = False
            try:
                assert proc.stdin is not None
                for f in rgb:
                    try:
                        proc.stdin.write(np.ascontiguousarray(f).tobytes())
                    except (BrokenPipeError, ConnectionResetError):
                        broken = True       # ffmpeg stopped reading: its status and log say why
                        break
                try:
                    proc.stdin.close()
                except (BrokenPipeError, OSError):
                    broken = True
                code = proc.wait(timeout=60 + MP4_SECONDS_PER_FRAME * len(rgb))
            except subprocess.TimeoutExpired:
                raise OutputError(f"ffmpeg did not finish {len(rgb)} frames in time") from None
            finally:
                if proc.poll() is None:     # an error or a signal above: never leave ffmpeg running
                    proc.kill()
                    proc.wait()
        said = _tail(log_path)
        if code != 0 or broken:
            raise OutputError(f"ffmpeg failed (exit status {code}): {said or 'no message'}")
        try:
            data = Path(path).read_bytes()
        except OSError as e:
            raise OutputError(f"ffmpeg wrote no movie: {e.strerror or e}") from None
        problem = mp4_index_problem(data)
        if problem is not None:
            raise OutputError(f"ffmpeg's movie is not usable ({problem})" + (f": {said}" if said else ""))
        return data


def _tail(path: str) -> str:
    """The end of ffmpeg's messages, one line."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - _LOG_TAIL))
            text = f.read().decode("utf-8", "replace")
    except OSError:
        return ""
    return " ".join(text.split())


def write_render(path: Union[str, "os.PathLike[str]"], frames: Sequence[np.ndarray], *, fps: float = 30.0,
                 overwrite: bool = False) -> Path:
    """Encode ``frames`` by the extension of ``path`` and write it atomically (the encoder's
    result checked first: a failed encode never replaces a good file)."""
    fmt = render_format(path)
    if not overwrite and Path(path).exists():
        raise OutputError(f"{path}: exists; use --force to overwrite")
    return atomic_write_bytes(path, encode(frames, fmt, fps), overwrite=overwrite)
