"""Atomic writes, re-exported from :mod:`meteor_anim._atomic` (their home below every layer)."""
from __future__ import annotations

from .._atomic import atomic_write_bytes

__all__ = ["atomic_write_bytes"]
