"""Text on preview images (contact-sheet tiles): Latin in Pillow's default font, the Chinese
pose names in the Noto Sans SC pieces the viewer ships (``viewer/static/vendor/fonts``,
OFL 1.1), so a name like 異常狀態 reads on machines without CJK fonts instead of boxes.

``meteor-cjk.css`` (made by ``tools/viewer/fonts.py``) says which WOFF2 piece covers which
code points; Pillow's FreeType reads WOFF2.  A character no piece covers is drawn in the
default font (a box at worst), never an error.
"""
from __future__ import annotations

import re
import threading
from functools import lru_cache
from pathlib import Path
from typing import Any, List, Optional, Tuple

__all__ = ["draw_label", "text_runs"]

FONTS = Path(__file__).resolve().parent / "viewer" / "static" / "vendor" / "fonts"
_FACE = re.compile(r"src:\s*url\(([^)]+\.woff2)\)[^;]*;\s*unicode-range:\s*([^;]+);", re.S)
_lock = threading.Lock()


@lru_cache(maxsize=1)
def _ranges() -> Tuple[Tuple[int, int, str], ...]:
    """(first, last, woff2 file name) for every range of the shipped CSS; () without it."""
    try:
        css = (FONTS / "meteor-cjk.css").read_text(encoding="utf-8")
    except OSError:
        return ()
    out = []
    for src, ranges in _FACE.findall(css):
        for r in ranges.split(","):
            r = r.strip().upper().removeprefix("U+")
            a, _, b = r.partition("-")
            try:
                out.append((int(a, 16), int(b or a, 16), src.strip("'\"")))
            except ValueError:
                continue
    return tuple(out)


def _piece(ch: str) -> Optional[str]:
    cp = ord(ch)
    if cp < 0x2E80:          # below the CJK blocks: the default font has it
        return None
    for a, b, src in _ranges():
        if a <= cp <= b:
            return src
    return None


@lru_cache(maxsize=64)
def _font(src: Optional[str], size: int) -> Any:
    from PIL import ImageFont
    if src is not None:
        try:
            return ImageFont.truetype(str(FONTS / src), size)
        except OSError:
            pass
    try:
        return ImageFont.load_default(size=size)
    except TypeError:          # Pillow < 10.1: one bitmap size
        return ImageFont.load_default()


def text_runs(text: str, size: int) -> List[Tuple[str, Any]]:
    """``text`` cut into runs that one font draws: [(run, font)]."""
    runs: List[Tuple[str, Optional[str]]] = []
    for ch in text:
        src = _piece(ch)
        if runs and runs[-1][1] == src:
            runs[-1] = (runs[-1][0] + ch, src)
        else:
            runs.append((ch, src))
    with _lock:                 # lru_cache fills are not atomic; tiles are labelled in threads
        return [(run, _font(src, size)) for run, src in runs]


def draw_label(image: Any, lines: List[str], size: int, width: int) -> None:
    """Draw ``lines`` on a dark box in the top-left corner of the Pillow ``image``, each
    cut to ``width`` pixels."""
    from PIL import ImageDraw
    d = ImageDraw.Draw(image)
    pad = max(2, size // 3)
    y = pad
    boxes: List[Tuple[int, List[Tuple[str, Any, float]]]] = []
    right = pad
    for line in lines:
        placed: List[Tuple[str, Any, float]] = []
        x = float(pad)
        for run, font in text_runs(line, size):
            for ch in run:           # one by one only to stop at the width
                w = float(font.getlength(ch))
                if x + w > width - pad:
                    break
                placed.append((ch, font, x))
                x += w
            else:
                continue
            break
        boxes.append((y, placed))
        right = max(right, int(x))
        y += int(size * 1.25)
    d.rectangle((pad - 2, pad - 2, right + 2, y - int(size * 0.25) + 2), fill=(16, 18, 22, 255))
    for top, placed in boxes:
        for ch, font, x in placed:
            d.text((x, top), ch, fill=(235, 235, 235, 255), font=font)
