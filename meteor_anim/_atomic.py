"""Atomic, non-clobbering file writes: nothing is ever half-written under its final name.

The bytes go to a temporary file in the destination folder (same file system, so the
final step is a rename), are flushed to disk, and only then take the final name.  A
crash, a kill -9 or a full disk at any point leaves either the old file or the new one,
never a mixture; at worst a ``.NAME.*.tmp`` file stays behind after a hard kill (safe
to delete).  ``overwrite=False`` is race-free: the final name is created with a hard
link, which the kernel refuses if the name exists, so two writers cannot both win.
"""
from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path
from typing import List, Optional, Sequence, Tuple, Union

from .errors import OutputError

#: Temporary names are ``.<name>.<random>.tmp``; a long name is cut so the temporary
#: name stays within the usual 255-byte limit.
_TMP_NAME_CHARS = 100


def _umask() -> int:
    """The process umask, read without changing it where Linux allows (the os.umask
    round trip briefly changes it for every thread)."""
    try:
        with open("/proc/self/status", "rb") as f:
            for line in f:
                if line.startswith(b"Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def _new_mode(path: Path) -> int:
    """Mode for the written file: an existing file's mode, else 0666 minus the umask (what
    a plain open() would give; mkstemp's 0600 would hide exports from other users)."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return 0o666 & ~_umask()


def _exists_error(path: Path) -> OutputError:
    e = OutputError(f"{path}: exists (use --force to overwrite)")
    e.errno = errno.EEXIST
    return e


def _fsync_dir(folder: Path) -> None:
    """Make the rename itself durable (best effort: not every platform can open a folder)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _link_no_clobber(tmp: str, path: Path) -> bool:
    """Give ``tmp`` the name ``path`` unless ``path`` exists (atomic).  False when the file
    system has no hard links, so the caller must fall back to a checked rename."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise _exists_error(path) from None
    except OSError as e:
        if e.errno in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EXDEV, errno.EMLINK,
                       errno.ENOSYS):
            return False
        raise
    return True


def atomic_write_bytes(path: Union[str, os.PathLike], data: bytes, *, overwrite: bool = True) -> Path:
    """Write ``data`` to a temporary file beside ``path``, fsync it, then rename it into place.

    With ``overwrite=False`` an existing file is left alone and :class:`OutputError` raised
    (also when another writer creates the name meanwhile).  A failure (disk full,
    read-only folder, Ctrl-C) removes the temporary file; an OSError becomes
    :class:`OutputError` naming the path and the reason, with the original ``errno``.
    """
    path = Path(path)
    if not overwrite and os.path.lexists(path):
        raise _exists_error(path)
    folder = path.parent if str(path.parent) else Path(".")
    tmp: Optional[str] = None
    try:
        mode = _new_mode(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:_TMP_NAME_CHARS]}.", suffix=".tmp", dir=folder)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fchmod(f.fileno(), mode)
            os.fsync(f.fileno())
        if overwrite:
            os.replace(tmp, path)
        elif _link_no_clobber(tmp, path):
            done, tmp = tmp, None
            try:
                os.unlink(done)     # the data now lives under the final name
            except OSError:
                pass
        else:  # no hard links here: a checked rename (a narrow race remains)
            if os.path.lexists(path):
                raise _exists_error(path)
            os.replace(tmp, path)
        tmp = None
        _fsync_dir(folder)
    except OutputError:
        raise
    except OSError as e:
        err = OutputError(f"{path}: cannot write: {e.strerror or e}")
        err.errno = e.errno
        raise err from e
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


# ---------------------------------------------------------------------------------------
# output folders: one rule for every command that writes (issue 15)
# ---------------------------------------------------------------------------------------
def check_output_dir(folder: Union[str, os.PathLike]) -> Path:
    """Before any work: ``folder`` can take new files, or (when it does not exist yet) its
    nearest existing parent can take the folder.  Probed by creating and removing a
    temporary file, because permission bits say nothing to root and nothing about a
    read-only mount.  Creates nothing that stays; raises :class:`OutputError`."""
    out = Path(folder)
    probe_in = out
    while not probe_in.exists():
        if probe_in.parent == probe_in:
            break
        probe_in = probe_in.parent
    if probe_in.exists() and not probe_in.is_dir():
        raise OutputError(f"{probe_in}: exists and is not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".meteor-anim-probe.", suffix=".tmp", dir=probe_in)
    except OSError as e:
        err = OutputError(f"{probe_in}: cannot write here: {e.strerror or e}")
        err.errno = e.errno
        raise err from None
    os.close(fd)
    try:
        os.unlink(tmp)
    except OSError:
        pass
    return out


def make_output_dir(folder: Union[str, os.PathLike]) -> Path:
    """Create ``folder`` (and its parents) right before the first file is written into it,
    i.e. after the inputs were read and found valid, so a failed run leaves no empty
    folder behind.  Raises :class:`OutputError`."""
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        err = OutputError(f"{out}: cannot create folder: {e.strerror or e}")
        err.errno = e.errno
        raise err from None
    return out


class output_dir:
    """``with output_dir(folder): write...`` -- :func:`make_output_dir`, and when the block
    fails, the folders it created are removed again if they are still empty (a failed
    ``demo --out DIR`` or a BVH export on a full disk left an empty folder).  Only folders
    this call made, deepest first, and only with ``rmdir`` (which refuses a non-empty one:
    a concurrent writer's file is never touched)."""

    def __init__(self, folder: Union[str, os.PathLike]) -> None:
        self.folder = Path(folder)
        self.created: List[Path] = []

    def __enter__(self) -> Path:
        missing = []
        p = self.folder
        while not p.exists() and p.parent != p:
            missing.append(p)
            p = p.parent
        make_output_dir(self.folder)
        self.created = [m for m in missing if m.is_dir()]     # deepest first
        return self.folder

    def __exit__(self, kind: object, *rest: object) -> None:
        if kind is None:
            return
        for d in self.created:
            try:
                d.rmdir()
            except OSError:
                break


def atomic_write_files(files: Sequence[Tuple[Union[str, os.PathLike], bytes]], *,
                       overwrite: bool = True) -> List[Path]:
    """Write several files (e.g. a ``.bvh`` and its ``.bvh.json``) so that either all are
    new or all are as before.

    Every file's bytes are first written to a temporary file and fsynced: a full disk, a
    read-only folder or Ctrl-C fails there, before any final name changed.  Then each
    temporary takes its final name; if one of those renames fails, the ones already
    made are undone (a replaced file comes back from the hard-link backup taken just
    before, a new one is removed).  With ``overwrite=False`` an existing name is refused
    up front and again, race-free, at link time.
    """
    items = [(Path(p), bytes(d)) for p, d in files]
    if not overwrite:
        for p, _ in items:
            if os.path.lexists(p):
                raise _exists_error(p)
    temps: List[Optional[str]] = []
    backups: List[Optional[str]] = []
    done: List[Path] = []
    try:
        for p, data in items:
            folder = p.parent if str(p.parent) else Path(".")
            mode = _new_mode(p)
            fd, made = tempfile.mkstemp(prefix=f".{p.name[:_TMP_NAME_CHARS]}.", suffix=".tmp", dir=folder)
            temps.append(made)
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fchmod(f.fileno(), mode)
                os.fsync(f.fileno())
        for i, (p, _) in enumerate(items):
            tmp = temps[i] or ""
            backup = None
            if overwrite and os.path.lexists(p):
                backup = f"{tmp}.old"
                os.link(p, backup)          # the old file survives a failed rename below
            backups.append(backup)
            if overwrite:
                os.replace(tmp, p)
            elif _link_no_clobber(tmp, p):
                os.unlink(tmp)
            else:
                if os.path.lexists(p):
                    raise _exists_error(p)
                os.replace(tmp, p)
            temps[i] = None
            done.append(p)
    except BaseException as e:
        for p, backup in zip(reversed(done), reversed(backups[:len(done)])):
            try:
                if backup is not None:
                    os.replace(backup, p)
                else:
                    os.unlink(p)
            except OSError:
                pass
        if isinstance(e, OSError) and not isinstance(e, OutputError):
            bad = items[len(done)][0] if len(done) < len(items) else items[-1][0]
            err = OutputError(f"{bad}: cannot write: {e.strerror or e}")
            err.errno = e.errno
            raise err from e
        raise
    finally:
        for t in temps + backups:
            if t is not None and os.path.lexists(t):
                try:
                    os.unlink(t)
                except OSError:
                    pass
    for folder in {p.parent if str(p.parent) else Path(".") for p, _ in items}:
        _fsync_dir(folder)
    return [p for p, _ in items]


# ---------------------------------------------------------------------------------------
# locks beside a user's files: read-modify-write serialised (issue 27)
# ---------------------------------------------------------------------------------------
#: how long a writer waits for another one's lock before giving up, seconds
LOCK_TIMEOUT = 600.0


def lock_path(path: Union[str, os.PathLike]) -> Path:
    """The lock file of ``path``: ``.NAME.lock`` in the same folder."""
    p = Path(path)
    return p.with_name(f".{p.name[:_TMP_NAME_CHARS]}.lock")


def _lock_one(path: Path, deadline: float) -> int:
    import time
    try:
        import fcntl
    except ImportError:          # pragma: no cover  (Windows: no flock; nothing is serialised)
        return -1
    lock = lock_path(path)
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
        except OSError as e:
            if e.errno in (errno.ENOENT, errno.ENOTDIR, errno.EACCES, errno.EPERM, errno.EROFS):
                return -1     # no folder, or one nobody can write here: the write itself says so
            err = OutputError(f"{path}: cannot lock for writing ({lock.name}): {e.strerror or e}")
            err.errno = e.errno
            raise err from None
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    os.close(fd)
                    raise OutputError(f"{path}: another writer holds {lock.name}; gave up after "
                                      f"{LOCK_TIMEOUT:g} s") from None
                time.sleep(0.02)
        try:   # the holder before us removes the file as it lets go: ours must still be the one named
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except OSError:
            same = False
        if same:
            return fd
        os.close(fd)


def _unlock_one(path: Path, fd: int) -> None:
    if fd < 0:
        return
    try:
        os.unlink(lock_path(path))      # removed while still held: a waiter sees it gone and retries
    except OSError:
        pass
    os.close(fd)


class locked:
    """``with locked([a, b]): ...`` holds an exclusive lock (``flock`` on ``.NAME.lock``
    beside each file) for a read-modify-write of a user's files: two ``import-anim
    --append-to`` on the same files run one after the other, the second reading what the
    first wrote.  Locks are taken in one order (sorted paths), so two writers cannot
    deadlock; the lock files are removed when released.  Advisory: only writers that lock
    are serialised."""

    def __init__(self, paths: Sequence[Union[str, os.PathLike, None]], timeout: float = LOCK_TIMEOUT) -> None:
        self.paths = sorted({Path(os.path.abspath(p)) for p in paths if p is not None})
        self.timeout = timeout
        self._held: List[Tuple[Path, int]] = []

    def __enter__(self) -> "locked":
        import time
        deadline = time.monotonic() + self.timeout
        try:
            for p in self.paths:
                self._held.append((p, _lock_one(p, deadline)))
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        while self._held:
            p, fd = self._held.pop()
            _unlock_one(p, fd)
