"""Which backend the jobs run on: compiled numba kernels or plain numpy.

``"numba"`` (the kernels in :mod:`._kernels`) is the default when numba is importable;
``"numpy"`` is used automatically otherwise, or when forced with
``METEOR_ANIM_BACKEND=numpy`` or :func:`use_backend`.  Every job reads :data:`active`
on each call, so a switch takes effect at once, process-wide.
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Iterator, Tuple

try:
    from . import _kernels as K
except ImportError:  # numba missing or disabled: numpy path
    K = None  # type: ignore[assignment]  # only used when active == "numba", which needs K

__all__ = ["K", "active", "available_backends", "get_backend", "set_backend", "use_backend"]


def available_backends() -> Tuple[str, ...]:
    return ("numba", "numpy") if K is not None else ("numpy",)


_env_backend = os.environ.get("METEOR_ANIM_BACKEND", "").strip().lower()
#: the backend every job runs on now
active = _env_backend if _env_backend in available_backends() else available_backends()[0]


def get_backend() -> str:
    """The backend jobs run on: ``"numba"`` or ``"numpy"``."""
    return active


def set_backend(name: str) -> None:
    """Choose the backend for every job (process-wide)."""
    global active
    if name not in ("numba", "numpy"):
        raise ValueError(f"unknown backend {name!r}; valid: 'numba', 'numpy'")
    if name not in available_backends():
        raise ValueError("backend 'numba' is unavailable (numba is not installed or NUMBA_DISABLE_JIT is set)")
    active = name


@contextmanager
def use_backend(name: str) -> Iterator[None]:
    """Run a block on one backend (tests use it to compare numba with numpy)."""
    old = active
    set_backend(name)
    try:
        yield
    finally:
        set_backend(old)
