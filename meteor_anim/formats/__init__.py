"""Readers and writers for the four Meteor Blade character formats (and the weapon and
scene-object files ``.gmb``, ``.gmc``, ``.des``).

One module per format; each turns bytes into a plain typed object holding numpy
arrays (in the files' own space: right-handed, Z up) and back.  No math beyond
parsing lives here, and nothing here knows about the runtime.  :func:`read` and
:func:`write` (in :mod:`.files`) pick the module by extension.
"""
from __future__ import annotations

from .._atomic import atomic_write_bytes
from ..errors import FormatError, MeteorError, MissingDataError, OutputError, read_error
from .files import EXTENSIONS, MAX_FILE_BYTES, open_regular, read, read_bytes, write

__all__ = ["read", "write", "FormatError", "MeteorError", "MissingDataError", "OutputError",
           "EXTENSIONS", "MAX_FILE_BYTES", "read_bytes", "open_regular", "atomic_write_bytes", "read_error"]
