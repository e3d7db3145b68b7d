"""Which backend the jobs run on: compiled numba kernels or plain numpy, and when numba is loaded.

``"numba"`` (the kernels in :mod:`._kernels`) is the default when numba is installed;
``"numpy"`` is used otherwise, or when forced with ``METEOR_ANIM_BACKEND=numpy`` or
:func:`use_backend`.  Every job reads :data:`active` on each call, so a switch takes
effect at once, process-wide.

Importing numba and loading its cached kernels costs 0.3-0.6 s per process, more than a
command that poses one character does in total.  So the kernels are imported lazily, by
:func:`kernels`, and while they are not loaded yet a job with *small* work (fewer than
:data:`BIG_WORK` elements) runs on numpy instead; once the numpy time spent that way
reaches :data:`LOAD_BUDGET_S` (about what loading costs: a rent-or-buy rule, never worse
than twice the better choice) numba is loaded for good.  That time is *counted*, not
clocked: each small call adds the measured numpy cost of its work
(:data:`NUMPY_S_PER_CALL` + elements x :data:`NUMPY_S_PER_ELEMENT`, + levels x
:data:`NUMPY_S_PER_LEVEL` for the forward kinematics, whose numpy path takes one step per
skeleton level whatever the batch), so the switch happens at the same call in every run and the
same inputs give bit-identical outputs (numba and numpy differ by float32 rounding).  Asking for numba explicitly
(``METEOR_ANIM_BACKEND=numba``, :func:`set_backend`, :func:`use_backend`) loads it at once
and never falls back.
"""
from __future__ import annotations

import importlib.util
import os
from contextlib import contextmanager
from types import ModuleType
from typing import Iterator, Optional, Tuple

__all__ = ["active", "available_backends", "get_backend", "set_backend", "use_backend", "kernels",
           "load_kernels", "kernels_loaded", "BIG_WORK", "LOAD_BUDGET_S", "NUMPY_S_PER_ELEMENT",
           "NUMPY_S_PER_CALL", "NUMPY_S_PER_LEVEL"]

#: a call with at least this many elements (characters x nodes, poses x vertices) loads
#: numba at once: numpy needs ~0.3 us per element, so ~30 ms, a tenth of the load cost
BIG_WORK = 100_000
#: numpy seconds spent on small calls after which numba is loaded (measured load: 0.3-0.6 s)
LOAD_BUDGET_S = 0.3
#: measured numpy cost of small work (P0, 36 nodes, 12 levels; 1 to 2,000 characters):
#: per element 0.25 us (sample, blend) to 0.37 us (sample_to_model); per call ~50 us
#: (sample, blend: array set-up); per skeleton level ~55 us (local_to_model and
#: sample_to_model: 650 us for one character, all of it the level steps)
NUMPY_S_PER_ELEMENT = 0.3e-6
NUMPY_S_PER_CALL = 50e-6
NUMPY_S_PER_LEVEL = 55e-6

_K: Optional[ModuleType] = None
_SK: Optional[ModuleType] = None   # the skinning kernels (their own module)
_numba_missing = False
_spent = 0.0            # numpy seconds (counted by work) spent on small work while the kernels were not loaded
_forced = False          # numba asked for explicitly: no numpy fallback for small work


def _numba_installed() -> bool:
    if _numba_missing or os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0"):
        return False
    try:    # a blocked import (sys.modules["numba"] = None, an import hook) counts as absent
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):
        return False


def available_backends() -> Tuple[str, ...]:
    return ("numba", "numpy") if _numba_installed() else ("numpy",)


_env_backend = os.environ.get("METEOR_ANIM_BACKEND", "").strip().lower()
#: the backend every job runs on now
active = _env_backend if _env_backend in available_backends() else available_backends()[0]


def load_kernels() -> Optional[ModuleType]:
    """Import the numba kernels now (e.g. before forking workers, which then inherit
    them); None, and the numpy backend from then on, when numba cannot be imported."""
    global _K, _SK, _numba_missing, active
    if _K is None and not _numba_missing:
        try:
            from . import _kernels, _skin_kernels
        except ImportError:  # numba broken or disabled: numpy path for good
            _numba_missing = True
            active = "numpy"
            return None
        _K, _SK = _kernels, _skin_kernels
    return _K


def kernels_loaded() -> bool:
    """Whether numba and the kernels are imported in this process."""
    return _K is not None


def kernels(work: int, levels: int = 0) -> Optional[ModuleType]:
    """The kernel module for a job of ``work`` elements, or None to run it on numpy.

    None when the backend is numpy, or while the kernels are not loaded and the work is
    too small to pay for loading them (see the module docstring).  ``levels``: the
    skeleton levels the job's numpy path steps through (forward kinematics), counted at
    :data:`NUMPY_S_PER_LEVEL` each."""
    global _spent
    if active != "numba":
        return None
    if _K is not None:
        return _K
    if _forced or work >= BIG_WORK or _spent >= LOAD_BUDGET_S:
        return load_kernels()
    _spent += NUMPY_S_PER_CALL + max(int(work), 0) * NUMPY_S_PER_ELEMENT + max(int(levels), 0) * NUMPY_S_PER_LEVEL
    return None


def skin_kernels(work: int) -> Optional[ModuleType]:
    """:func:`kernels` for the skinning kernels' module."""
    return _SK if kernels(work) is not None else None




def get_backend() -> str:
    """The backend jobs run on: ``"numba"`` or ``"numpy"``."""
    return active


def set_backend(name: str) -> None:
    """Choose the backend for every job (process-wide); ``"numba"`` loads the kernels now."""
    global active, _forced
    if name not in ("numba", "numpy"):
        raise ValueError(f"unknown backend {name!r}; valid: 'numba', 'numpy'")
    if name not in available_backends() or (name == "numba" and load_kernels() is None):
        raise ValueError("backend 'numba' is unavailable (numba is not installed or NUMBA_DISABLE_JIT is set)")
    active = name
    _forced = name == "numba" or _forced


@contextmanager
def use_backend(name: str) -> Iterator[None]:
    """Run a block on one backend (tests use it to compare numba with numpy)."""
    global active, _forced
    old, old_forced = active, _forced
    set_backend(name)
    try:
        yield
    finally:
        active, _forced = old, old_forced


if active == "numba" and _env_backend == "numba":
    set_backend("numba")
