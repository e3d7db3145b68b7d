"""Textures (issue 15, item 5): decoded completely and bounded before decoding; every
failure a FormatError naming the file (the outputs' side: tests/outputs/test_bad_textures.py)."""
from __future__ import annotations

import io
import os
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from meteor_anim.errors import FormatError
from meteor_anim.formats import texture as tx


def _png(w: int, h: int, mode: str = "RGB") -> bytes:
    buf = io.BytesIO()
    Image.new(mode, (w, h)).save(buf, format="PNG")
    return buf.getvalue()


def test_good_textures_decode(tmp_path: Path) -> None:
    p = tmp_path / "a.png"
    p.write_bytes(_png(8, 4, "RGBA"))
    t = tx.read_texture(p)
    assert t.size == (8, 4) and t.rgba.shape == (4, 8, 4) and t.mime == "image/png" and t.has_alpha
    q = tmp_path / "b.tga"
    Image.new("RGB", (4, 4), (10, 20, 30)).save(q)
    t = tx.read_texture(q)
    assert t.mime is None and not t.has_alpha and tuple(t.rgba[0, 0]) == (10, 20, 30, 255)


@pytest.mark.parametrize("name,data,match", [
    ("junk.png", b"\x89PNG\r\n\x1a\n" + b"\x00" * 40, "cannot decode|not an image"),
    ("junk.tga", bytes(range(256)) * 4, "not an image|cannot decode"),
    ("text.jpg", b"hello, world\n" * 1000, "not an image"),
    ("empty.bmp", b"", "not an image"),
])
def test_corrupt_textures_name_the_file(tmp_path: Path, name: str, data: bytes, match: str) -> None:
    p = tmp_path / name
    p.write_bytes(data)
    with pytest.raises(FormatError, match=match) as ei:
        tx.read_texture(p)
    msg = str(ei.value)
    assert msg.startswith(str(p)) and "BytesIO" not in msg and "\n" not in msg and len(msg) < 200 + len(str(p))


def test_truncated_textures_are_caught_here(tmp_path: Path) -> None:
    for name in ("t.png", "t.jpg", "t.tga"):
        full = tmp_path / ("full" + name)
        Image.fromarray(np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8)).save(full)
        p = tmp_path / name
        p.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
        with pytest.raises(FormatError, match="cannot decode|truncated") as ei:
            tx.read_texture(p)
        assert ei.value.path == str(p)


def test_huge_texture_is_refused_before_decoding(tmp_path: Path) -> None:
    """12000 x 12000 (576 MB as RGBA): refused from its header, before any pixel."""
    import struct
    import zlib

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    p = tmp_path / "big.png"
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 12000, 12000, 8, 2, 0, 0, 0))
                  + chunk(b"IDAT", zlib.compress(b"\x00" * 1000)) + chunk(b"IEND", b""))
    tracemalloc.start()
    try:
        with pytest.raises(FormatError, match="12000x12000 pixels"):
            tx.read_texture(p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 << 20


def test_texture_fifo_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "t.tga"
    os.mkfifo(p)
    with pytest.raises(FormatError, match="FIFO"):
        tx.read_texture(p)
