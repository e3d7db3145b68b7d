"""The project's exceptions, re-exported where the format readers have always found them
(they live in :mod:`meteor_anim.errors`, below every layer)."""
from __future__ import annotations

from ..errors import FormatError, MeteorError, MissingDataError, OutputError, PathArg, read_error

__all__ = ["FormatError", "MeteorError", "MissingDataError", "OutputError", "PathArg", "read_error"]
