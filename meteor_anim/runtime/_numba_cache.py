"""Where numba keeps the compiled kernels of this package: a per-user cache folder, never
inside the installed package.

numba's default puts ``cache=True`` files beside the source, in ``__pycache__``, whenever
that folder is writable.  For a plain ``pip install .`` that is ``site-packages/meteor_anim``:
pip does not own those files, so an uninstall (or the switch to ``pip install -e .``)
leaves a ``site-packages/meteor_anim/`` folder behind, which Python then imports as an
empty namespace package ahead of the editable install (issue 26: ``meteor-anim --help``
failed with ``No module named 'meteor_anim.outputs.options'``).

So the kernels of this package are cached in (first that applies):

1. ``$METEOR_ANIM_CACHE_DIR/numba`` when that variable is set;
2. ``$NUMBA_CACHE_DIR`` when set (numba's own variable, honoured as numba does);
3. the platform's per-user cache folder: ``$XDG_CACHE_HOME/meteor-anim`` (default
   ``~/.cache/meteor-anim``) on Linux and other Unixes, ``~/Library/Caches/meteor-anim`` on
   macOS, ``%LOCALAPPDATA%\\meteor-anim\\Cache`` on Windows, then ``/numba``;
4. when that cannot be written, ``<temp>/meteor-anim-<user>/numba``.

Each source folder gets its own subfolder (its name + a hash of its absolute path, as
numba does for ``NUMBA_CACHE_DIR``), so two installs never overwrite each other's files.
Only this package's files are affected: :func:`install` puts one locator in front of
numba's list, and it declines every file outside ``meteor_anim``.  (numba's locator classes
are internal; when they change, :func:`install` falls back to setting numba's cache
folder, which moves the caches of every numba user of the process, but still out of
site-packages.)
"""
from __future__ import annotations

import getpass
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Optional

__all__ = ["CACHE_ENV", "cache_root", "kernel_cache_dir", "install"]

#: the environment variable that moves the project's cache folder
CACHE_ENV = "METEOR_ANIM_CACHE_DIR"
_PACKAGE = Path(__file__).resolve().parents[1]      # .../meteor_anim
_installed = False


def cache_root() -> Path:
    """The project's per-user cache folder (see the module docstring), not created here."""
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return Path(env).expanduser()
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA", "").strip()
        return (Path(base) if base else Path.home() / "AppData" / "Local") / "meteor-anim" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "meteor-anim"
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    return (Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache") / "meteor-anim"


def _fallback_root() -> Path:
    try:
        user = getpass.getuser()
    except Exception:   # no user name (a container without /etc/passwd entry): the uid
        user = str(getattr(os, "getuid", lambda: "user")())
    return Path(tempfile.gettempdir()) / f"meteor-anim-{user}"


def kernel_cache_dir() -> Optional[Path]:
    """The folder numba's files for this package go to; None when ``NUMBA_CACHE_DIR``
    decides (numba then uses ``$NUMBA_CACHE_DIR/<folder>_<hash>``)."""
    if not os.environ.get(CACHE_ENV, "").strip() and os.environ.get("NUMBA_CACHE_DIR", "").strip():
        return None
    return cache_root() / "numba"


def _ours(py_file: str) -> bool:
    try:
        Path(py_file).resolve().relative_to(_PACKAGE)
    except (ValueError, OSError):
        return False
    return True


def install() -> None:
    """Route the on-disk cache of this package's numba kernels to :func:`kernel_cache_dir`.
    Called by every module that compiles with ``cache=True``, before its decorators run;
    idempotent."""
    global _installed
    if _installed:
        return
    _installed = True
    try:
        from numba.core import caching
        base: Any = caching._CacheLocator
        mixin: Any = caching._SourceFileBackedLocatorMixin
        impl: Any = caching.CacheImpl
        impl._locator_classes   # noqa: B018  (present: the attribute this relies on)
    except (ImportError, AttributeError):
        _fallback_config()
        return

    class MeteorAnimCacheLocator(mixin, base):
        """numba's source-file locator with the cache folder of :func:`kernel_cache_dir`."""

        def __init__(self, py_func: Any, py_file: str, root: Path) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = str(root / self.get_suitable_cache_subpath(py_file))

        def get_cache_path(self) -> str:
            return self._cache_path

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if not _ours(py_file) or not os.path.exists(py_file):
                return None
            root = kernel_cache_dir()
            if root is None:            # NUMBA_CACHE_DIR: numba's own locator takes it
                return None
            for where in (root, _fallback_root() / "numba"):
                self = cls(py_func, py_file, where)
                try:
                    self.ensure_cache_path()
                except OSError:
                    continue
                return self
            return None

    impl._locator_classes = [MeteorAnimCacheLocator] + [
        c for c in impl._locator_classes if c.__name__ != MeteorAnimCacheLocator.__name__]


def _fallback_config() -> None:
    """numba without the internals :func:`install` uses: set its cache folder instead."""
    root = kernel_cache_dir()
    if root is None:
        return
    import numba
    if not getattr(numba.config, "CACHE_DIR", ""):
        numba.config.CACHE_DIR = str(root)   # type: ignore[attr-defined]
