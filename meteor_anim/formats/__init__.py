"""Readers and writers for the four Meteor Blade character formats.

One module per format; each turns bytes into a plain typed object holding numpy
arrays (in the files' own space: right-handed, Z up) and back.  No math beyond
parsing lives here, and nothing here knows about the runtime.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Union

from .errors import FormatError, MeteorError, MissingDataError, OutputError, read_error
from ._atomic import atomic_write_bytes

__all__ = ["read", "write", "FormatError", "MeteorError", "MissingDataError", "OutputError",
           "EXTENSIONS"]

#: extension -> module name
EXTENSIONS = {".bnc": "bnc", ".skc": "skc", ".amb": "amb", ".pos": "pos"}


def _module(ext: str):
    import importlib
    name = EXTENSIONS.get(ext.lower())
    if name is None:
        raise FormatError(f"unknown extension {ext!r}; expected one of {', '.join(EXTENSIONS)}")
    return importlib.import_module(f"{__name__}.{name}")


def read(path: Union[str, os.PathLike]) -> Any:
    """Read a .bnc, .skc, .amb or .pos file, choosing the reader by extension."""
    p = Path(path)
    mod = _module(p.suffix)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise read_error(p, e) from None
    return mod.parse(data, p)


def write(obj: Any, path: Union[str, os.PathLike], *, overwrite: bool = True) -> Path:
    """Write a format object to ``path`` atomically (temporary file, then rename)."""
    p = Path(path)
    mod = _module(p.suffix)
    if not isinstance(obj, mod.FILE_TYPE):
        raise TypeError(f"{p.suffix} files hold {mod.FILE_TYPE.__name__}, not {type(obj).__name__}")
    return atomic_write_bytes(p, mod.serialize(obj), overwrite=overwrite)
