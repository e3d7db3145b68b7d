"""One memory budget for the heavy commands (issue 27).

A request whose size the user picks (``render --size --supersample``, a world file, a
simulate script, a viewer build) is estimated *before* anything is allocated and refused
with one line when the estimate is over the budget: the line names what to change (an
option or a file) and how to raise the budget.  The budget is 4 GiB, or less when the
machine has less than twice that or the process runs under an address-space limit
(``ulimit -v``: 80% of what the limit leaves); ``METEOR_ANIM_MEMORY`` (``512M``, ``4G``, bytes) or
``meteor-anim --memory SIZE`` sets another.  docs/robustness.md lists the estimates.
"""
from __future__ import annotations

import os
import re
from typing import Optional

from .errors import MeteorError

__all__ = ["BudgetError", "ENV", "DEFAULT_BUDGET", "memory_budget", "set_budget", "parse_size", "check",
           "human"]

#: environment variable that sets the budget
ENV = "METEOR_ANIM_MEMORY"
#: the budget when nothing sets one (capped at half of the physical memory and by an
#: address-space limit); ``render --size 2048`` at the default supersample 3 fits (~2.2 GiB)
DEFAULT_BUDGET = 4 << 30
#: the smallest and largest budgets accepted (64 MiB .. 1 TiB)
MIN_BUDGET, MAX_BUDGET = 64 << 20, 1 << 40

_override: Optional[int] = None
_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


class BudgetError(MeteorError):
    """A request would need more memory than the budget allows (said before allocating)."""


def parse_size(text: str) -> int:
    """``"512M"``, ``"2G"``, ``"1.5g"``, ``"300000000"`` -> bytes (within MIN..MAX_BUDGET)."""
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]+)?)\s*([kmgt]?)i?b?\s*", str(text), re.IGNORECASE)
    if m is None:
        raise ValueError(f"a memory size is a number with an optional K, M, G or T, not {str(text)[:40]!r}")
    n = int(float(m.group(1)) * _UNITS[m.group(2).lower()])
    if not MIN_BUDGET <= n <= MAX_BUDGET:
        raise ValueError(f"a memory budget must be in {human(MIN_BUDGET)}..{human(MAX_BUDGET)}, not {text}")
    return n


def _physical() -> Optional[int]:
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def _address_space_left() -> Optional[int]:
    """What an address-space limit (RLIMIT_AS) leaves this process, or None when unlimited."""
    try:
        import resource
        soft, _hard = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, ValueError, OSError, AttributeError):
        return None
    if soft == resource.RLIM_INFINITY or soft <= 0:
        return None
    try:
        with open("/proc/self/statm", "rb") as f:
            used = int(f.read().split()[0]) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, IndexError):
        used = 0
    return max(0, soft - used)


def memory_budget() -> int:
    """Bytes a heavy request may plan to use: :func:`set_budget`, else ``METEOR_ANIM_MEMORY``,
    else :data:`DEFAULT_BUDGET` (at most half of the physical memory, and 80% of what an
    address-space limit leaves)."""
    if _override is not None:
        return _override
    env = os.environ.get(ENV)
    if env:
        try:
            return parse_size(env)
        except ValueError as e:
            raise BudgetError(f"{ENV}: {e}") from None
    out = DEFAULT_BUDGET
    phys = _physical()
    if phys is not None:
        out = min(out, phys // 2)
    left = _address_space_left()
    if left is not None:
        out = min(out, int(left * 0.8))
    return max(MIN_BUDGET, out)


def set_budget(nbytes: Optional[int]) -> None:
    """Set the budget for this process (the CLI's ``--memory``); None: back to the default."""
    global _override
    _override = None if nbytes is None else int(nbytes)


def human(n: float) -> str:
    """Bytes for a message: ``1.5 GiB``."""
    for unit, size in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{int(n)} bytes"


def check(nbytes: float, what: str, change: str) -> None:
    """Raise :class:`BudgetError` when ``nbytes`` (an estimate) is over the budget.

    ``what``: the request (``render 4096x4096 at --supersample 8``); ``change``: what the
    user can lower (``--size or --supersample``, a file name)."""
    budget = memory_budget()
    if nbytes > budget:
        raise BudgetError(f"{what} needs about {human(nbytes)}, over the memory budget of {human(budget)}: "
                          f"lower {change}, or raise the budget (meteor-anim --memory SIZE, or {ENV}; docs/robustness.md)")
