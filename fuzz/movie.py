"""The fuzz target of the moving-picture writers (``meteor_anim.outputs.movie.encode``: PNG,
GIF, WebP and the MP4 path through ffmpeg), run by ``python -m fuzz.cover movie``.

An input is a small header (:data:`HEADER`: format, frame count 1-6, width and height 1-48,
odd sizes too, RGB or RGBA, frames per second as any double: NaN, 0, negative, huge) and
the pixels.  Property (:func:`check_movie`): ``encode`` returns the format's bytes
(the magic checked) or raises MeteorError, nothing else, within the CPU limit.
"""
from __future__ import annotations

import struct
from typing import List

from fuzz import harness
from meteor_anim.errors import MeteorError

FORMATS = ("png", "gif", "webp", "mp4")
MAGIC = {"png": (b"\x89PNG",), "gif": (b"GIF8",), "webp": (b"RIFF",), "mp4": (b"ftyp",)}
#: CPU seconds one input may take in this process (ffmpeg's own time is its process's)
TIME_LIMIT = 4.0


class Broken(AssertionError):
    """The writer returned bytes that are not the format asked for."""


HEADER = struct.Struct("<BBBBBd")     # format, frames - 1, width - 1, height - 1, RGBA?, fps


def _frames(data: bytes):
    import numpy as np
    head = data[:HEADER.size].ljust(HEADER.size, b"\0")
    k, n, w, h, alpha, fps = HEADER.unpack(head)
    fmt = FORMATS[k % len(FORMATS)]
    n, w, h, channels = n % 6 + 1, w % 48 + 1, h % 48 + 1, 4 if alpha & 1 else 3
    size = n * w * h * channels
    pixels = data[HEADER.size:HEADER.size + size].ljust(size, b"\0")
    frames = list(np.frombuffer(pixels, np.uint8).reshape(n, h, w, channels))
    return fmt, frames, fps


def _encode(data: bytes) -> object:
    from meteor_anim.outputs.movie import encode
    fmt, frames, fps = _frames(data)
    out = encode(frames, fmt, fps)
    at = 4 if fmt == "mp4" else 0
    if not any(out[at:at + len(m)] == m for m in MAGIC[fmt]):
        raise Broken(f"{fmt} output starts {out[:12]!r}")
    return out


def check_movie(data: bytes) -> harness.Outcome:
    return harness.judge("movie", _encode, data, rejected=(MeteorError,), time_limit=TIME_LIMIT)[0]


def seeds() -> List[harness.Seed]:
    """One small valid input per format: two 16x16 RGB frames at 30 fps."""
    pixels = bytes(range(256)) * 6
    return [harness.Seed(f"{fmt}.bin", HEADER.pack(i, 0 if fmt == "png" else 1, 15, 15, 0, 30.0) + pixels) for i, fmt in enumerate(FORMATS)]
