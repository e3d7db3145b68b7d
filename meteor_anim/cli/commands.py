"""The first three commands' helpers, kept where other code finds them (each command now
has a module of its own: :mod:`.info`, :mod:`.poses`, :mod:`.sample`; see :mod:`.registry`)."""
from __future__ import annotations

from .info import file_info, folder_info
from .poses import pose_rows

__all__ = ["file_info", "folder_info", "pose_rows"]
