"""Atomic, non-clobbering file writes: nothing is ever half-written under its final name."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Union

from .errors import OutputError


def atomic_write_bytes(path: Union[str, os.PathLike], data: bytes, *, overwrite: bool = True) -> Path:
    """Write ``data`` to a temporary file beside ``path``, fsync it, then rename it into place.

    With ``overwrite=False`` an existing file is left alone and :class:`OutputError` raised.
    A failure (disk full, read-only folder, Ctrl-C) removes the temporary file.
    """
    path = Path(path)
    if not overwrite and path.exists():
        raise OutputError(f"{path}: exists (use --force to overwrite)")
    folder = path.parent if str(path.parent) else Path(".")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        if not overwrite and path.exists():
            raise OutputError(f"{path}: exists (use --force to overwrite)")
        os.replace(tmp, path)
        tmp = None
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(f"{path}: cannot write: {e.strerror or e}") from e
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path
