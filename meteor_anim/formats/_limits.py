"""The text formats' value limits, in a module of their own: the .pos reader needs them
and nothing else of :mod:`._text`, whose line index imports numpy (``meteor-anim info
FILE.pos`` then starts without numpy)."""
from __future__ import annotations

__all__ = ["MAX_LINE_BYTES", "MAX_ABS_FLOAT", "MAX_INT"]

#: A line longer than this is not a game file (guards against a 1 GB single line).
MAX_LINE_BYTES = 1 << 16
#: Absolute values beyond this are not coordinates or weights of any real file.
MAX_ABS_FLOAT = 1e12
MAX_INT = 1 << 31
