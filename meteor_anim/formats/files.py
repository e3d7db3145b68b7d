"""Read or write any of the game's formats (the four character files, the weapon and
object meshes ``.gmb``/``.gmc`` and their ``.des``, the combo table ``characteract``),
choosing the module by the file's extension (by its name for the extension-less ``characteract``).

Every read first checks that the path is a regular file no larger than its format's
limit, so a link to a device or a huge file is refused before a byte is read.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any, BinaryIO, Union

from .._atomic import atomic_write_bytes
from ..errors import FormatError, read_error

__all__ = ["read", "write", "read_bytes", "open_regular", "EXTENSIONS", "NAMES", "MAX_FILE_BYTES", "format_of"]

#: extension -> module name
EXTENSIONS = {".bnc": "bnc", ".skc": "skc", ".amb": "amb", ".pos": "pos",
              ".gmb": "gmb", ".gmc": "gmc", ".des": "des"}
#: whole file name (lower case) -> module name, for files without an extension of their own
NAMES = {"characteract": "characteract", "character.act": "characteract"}


def format_of(path: Union[str, os.PathLike]) -> str:
    """The format (module) name of ``path``: by its name first (``characteract``), then by
    its extension; a :class:`FormatError` for anything else."""
    p = Path(path)
    name = NAMES.get(p.name.lower()) or EXTENSIONS.get(p.suffix.lower())
    if name is None:
        raise FormatError(f"unknown extension {p.suffix!r}; expected one of {', '.join(EXTENSIONS)} "
                          f"or a file named {' / '.join(NAMES)}", path)
    return name


def _module(path: Union[str, os.PathLike]):
    import importlib
    return importlib.import_module(f"{__package__}.{format_of(path)}")


#: Largest file each reader accepts (the shared character.amb is ~12 MB, text files < 1 MB).
MAX_FILE_BYTES = {"amb": 1 << 30, "bnc": 64 << 20, "skc": 256 << 20, "pos": 64 << 20,
                  "gmb": 256 << 20, "gmc": 256 << 20, "des": 64 << 20, "characteract": 4 << 20}


_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder"))


def _not_regular(p: Path, mode: int) -> FormatError:
    kind = next((name for test, name in _KINDS if test(mode)), "something else")
    return FormatError(f"is {kind}, not a regular file", p)


def open_regular(path: Union[str, os.PathLike]) -> BinaryIO:
    """Open a file for reading only if it is a regular file, checked *before* the open
    (``open()`` of a FIFO blocks until a writer comes, forever in a game folder) and again
    on the descriptor (the path may be swapped in between; the open itself is
    non-blocking, so even then it cannot hang).  The one way every reader, the
    memory-mapped ``.amb`` path, textures and scripts open their inputs."""
    p = Path(path)
    try:
        st = os.stat(p)
        if not stat.S_ISREG(st.st_mode):
            raise _not_regular(p, st.st_mode)
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) \
            | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_BINARY", 0)
        fd = os.open(p, flags)
    except OSError as e:
        raise read_error(p, e) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise _not_regular(p, st.st_mode)
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bytes(path: Union[str, os.PathLike], limit: int) -> bytes:
    """A regular file's bytes, refusing devices, FIFOs and files over ``limit`` before
    opening or reading them (a link to /dev/zero must not read until memory runs out, a
    FIFO must not block)."""
    p = Path(path)
    try:
        with open_regular(p) as f:
            st = os.fstat(f.fileno())
            if st.st_size > limit:
                raise FormatError(f"file is {st.st_size} bytes; the limit for this format is {limit}", p)
            data = f.read(min(st.st_size, limit) + 1)   # sized by the file, not the limit
    except OSError as e:
        raise read_error(p, e) from None
    if len(data) > limit:
        raise FormatError(f"file grew past the limit of {limit} bytes while being read", p)
    return data


def read(path: Union[str, os.PathLike]) -> Any:
    """Read a .bnc, .skc, .amb, .pos, .gmb, .gmc, .des or characteract file, choosing the
    reader by extension (by name for characteract)."""
    p = Path(path)
    mod = _module(p)
    return mod.parse(read_bytes(p, MAX_FILE_BYTES[format_of(p)]), p)


def write(obj: Any, path: Union[str, os.PathLike], *, overwrite: bool = True) -> Path:
    """Write a format object to ``path`` atomically (temporary file, then rename).

    **Overwrites an existing file by default** (``overwrite=True``), like ``open(path,
    "wb")``: a library call says what it means.  The command line is the other way round
    (it refuses to replace a file unless given ``--force``); pass ``overwrite=False`` to
    get that behaviour here (race-free: an existing name raises :class:`OutputError`).
    The folder must exist (commands create theirs with ``_atomic.make_output_dir``).
    """
    p = Path(path)
    mod = _module(p)
    if not isinstance(obj, mod.FILE_TYPE):
        raise TypeError(f"{p.suffix} files hold {mod.FILE_TYPE.__name__}, not {type(obj).__name__}")
    return atomic_write_bytes(p, mod.serialize(obj), overwrite=overwrite)
