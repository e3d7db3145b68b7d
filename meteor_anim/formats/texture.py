"""Texture files (the game's TGA and JPEG, or any PNG/BMP/DDS a modder drops in), decoded
once, bounded, with errors that name the file.

Every consumer (the glTF writer embedding them, the preview renderer sampling them) goes
through :func:`read_texture`, so the rules are the same everywhere:

* the file is opened as a regular file (:func:`~meteor_anim.formats.files.open_regular`)
  of at most :data:`MAX_TEXTURE_BYTES`;
* its header's width x height is checked against :data:`MAX_TEXTURE_PIXELS` *before*
  the pixels are decoded (a 12000 x 12000 PNG would take 576 MB as RGBA);
* it is decoded completely, so a truncated or corrupt file is found here, not by a glTF
  validator later (a JPEG or PNG is embedded as its own bytes only after it decoded);
* anything Pillow raises becomes a :class:`FormatError` naming the file.

What the caller does with a bad texture is the caller's rule; both outputs draw the
material without it and warn once, as they do for a texture that is not found.
"""
from __future__ import annotations

import io
import os
import warnings
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Tuple, Union

import numpy as np

from ..errors import FormatError, excerpt
from .files import read_bytes

__all__ = ["Texture", "read_texture", "MAX_TEXTURE_BYTES", "MAX_TEXTURE_PIXELS"]

#: Largest texture file read (the game's are at most 256 KB).
MAX_TEXTURE_BYTES = 64 << 20
#: Most pixels decoded (4096 x 4096, 64 MB as RGBA; the game's are 256 x 256).
MAX_TEXTURE_PIXELS = 4096 * 4096
#: Decoded textures kept per process (by path, mtime and size), in bytes of RGBA.
CACHE_BYTES = 256 << 20

_MIME = {"PNG": "image/png", "JPEG": "image/jpeg"}


@dataclass(frozen=True)
class Texture:
    """A decoded texture: the file's bytes, its mime type when glTF can embed the bytes as
    they are (PNG, JPEG; else None), the pixels as (H, W, 4) uint8 RGBA, and whether any
    alpha information was present."""

    path: str
    data: bytes
    mime: Optional[str]
    rgba: np.ndarray
    has_alpha: bool

    @property
    def size(self) -> Tuple[int, int]:
        return int(self.rgba.shape[1]), int(self.rgba.shape[0])


_CACHE: "OrderedDict[Tuple[str, int, int], Texture]" = OrderedDict()


def _decode(p: Path, data: bytes) -> Texture:
    from PIL import Image, UnidentifiedImageError
    try:
        with warnings.catch_warnings():   # our own bound comes first and is smaller
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(io.BytesIO(data))
        with im:
            w, h = im.size
            if w <= 0 or h <= 0 or w * h > MAX_TEXTURE_PIXELS:
                raise FormatError(f"texture is {w}x{h} pixels; at most {MAX_TEXTURE_PIXELS} pixels "
                                  f"(4096x4096) are decoded", p)
            im.load()
            fmt = im.format
            alpha = "A" in im.getbands() or "transparency" in im.info
            rgba = np.asarray(im.convert("RGBA"), dtype=np.uint8)
    except FormatError:
        raise
    except UnidentifiedImageError:
        raise FormatError(f"not an image Pillow can read (starts {excerpt(data[:16])})", p) from None
    except Exception as e:  # Pillow raises OSError, ValueError, SyntaxError, struct.error, ...
        raise FormatError(f"cannot decode texture: {excerpt(str(e) or type(e).__name__)}", p) from None
    rgba.flags.writeable = False
    return Texture(str(p), data, _MIME.get(fmt or ""), rgba, bool(alpha))


def read_texture(path: Union[str, "os.PathLike[str]"]) -> Texture:
    """The decoded texture at ``path`` (cached per process by path, mtime and size)."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        st = None
    key = (str(p), st.st_mtime_ns, st.st_size) if st is not None else None
    if key is not None and key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    tex = _decode(p, read_bytes(p, MAX_TEXTURE_BYTES))
    if key is not None:
        _CACHE[key] = tex
        while sum(t.rgba.nbytes for t in _CACHE.values()) > CACHE_BYTES and len(_CACHE) > 1:
            _CACHE.popitem(last=False)
    return tex
