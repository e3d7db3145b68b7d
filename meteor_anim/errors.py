"""The project's own exception types.

Every problem with an input file surfaces as a :class:`FormatError` that names the
file and where in it (a 1-based line for text, a 0-based byte offset for binary), so a
modder can open the file and look, instead of reading a traceback from deep inside.
"""
from __future__ import annotations

from os import PathLike
from typing import Optional, Union

PathArg = Union[str, "PathLike[str]", None]


#: Longest reason a FormatError keeps (its message stays one readable line).
MAX_REASON_CHARS = 400


class MeteorError(Exception):
    """Base class of every error meteor-anim raises on purpose."""


class FormatError(MeteorError, ValueError):
    """A file does not follow its format.

    Attributes:
        path: the file (or ``None`` when parsing bytes from memory).
        line: 1-based line number for text formats, else ``None``.
        offset: 0-based byte offset for binary formats, else ``None``.
        reason: what was expected and what was found.
    """

    def __init__(self, reason: str, path: PathArg = None, *, line: Optional[int] = None,
                 offset: Optional[int] = None) -> None:
        if len(reason) > MAX_REASON_CHARS:   # a safety net: quotes use excerpt() already
            reason = reason[:MAX_REASON_CHARS - 3] + "..."
        self.reason = reason
        self.path = None if path is None else str(path)
        self.line = line
        self.offset = offset
        super().__init__(self._render())

    def _render(self) -> str:
        where = self.path or "<bytes>"
        if self.line is not None:
            where += f":{self.line}"
        elif self.offset is not None:
            where += f" @ byte {self.offset}"
        return f"{where}: {self.reason}"

    def __reduce__(self):  # picklable across process pools
        return (_rebuild, (self.reason, self.path, self.line, self.offset))


def _rebuild(reason: str, path: Optional[str], line: Optional[int], offset: Optional[int]) -> "FormatError":
    return FormatError(reason, path, line=line, offset=offset)


class MissingDataError(MeteorError, FileNotFoundError):
    """Data a request needs is not in the game folder (e.g. the shared ``character.amb``)."""


class EditError(MeteorError, ValueError):
    """An edit of a pose table was refused; ``field`` names the field it is about (the
    viewer shows the message next to that field), ``""`` when it is about the whole edit."""

    def __init__(self, message: str, field: str = "") -> None:
        super().__init__(message)
        self.field = field


class OutputError(MeteorError, OSError):
    """An output could not be written (read-only folder, disk full, file exists)."""


#: Longest piece of an input quoted in a message (issue 15: an 18 KB line of binary junk
#: once became an 18 KB "one-line" error).
EXCERPT_CHARS = 60


def excerpt(value: Union[str, bytes], limit: int = EXCERPT_CHARS) -> str:
    """``value`` quoted for a one-line message: escaped (control and non-ASCII bytes,
    unprintable characters as ``\\x..``/``\\u....``, never a raw newline) and cut to ``limit``
    characters with the total length said, so junk can neither flood a terminal nor
    split the line."""
    total = len(value)
    cut = value[:limit]
    # repr escapes control characters, quotes and (for str) anything not printable
    text = repr(cut)[1:] if isinstance(cut, bytes) else repr(cut)
    if total > limit:
        text += f"... ({total} {'bytes' if isinstance(value, bytes) else 'characters'})"
    return text


def read_error(path: PathArg, e: OSError) -> FormatError:
    """The FormatError for a file that cannot be opened or read (one wording everywhere)."""
    if isinstance(e, FileNotFoundError):
        return FormatError("file not found", path)
    if isinstance(e, IsADirectoryError):
        return FormatError("is a folder, not a file", path)
    return FormatError(f"cannot read: {e.strerror or e}", path)
