"""The commands' progress bars: tqdm on stderr, only when it is a terminal."""
from __future__ import annotations

import sys
from typing import Any, Callable, List, Optional, Tuple

__all__ = ["bar", "step_bar"]


def bar(total: int, unit: str, quiet: bool, desc: str) -> Any:
    """A tqdm bar on stderr, or None when quiet or stderr is not a terminal.  Its monitor
    thread is off: export --all forks workers, and forking a threaded process is unsafe."""
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    tqdm.monitor_interval = 0
    return tqdm(total=total, unit=unit, desc=desc, file=sys.stderr, leave=False, dynamic_ncols=True)


def step_bar(unit: str, quiet: bool, desc: str) -> Tuple[Callable[[int, int], None], Callable[[], None]]:
    """A ``progress(done, total)`` callback that makes its bar on the first call, and the
    function that closes it (call it in a ``finally``)."""
    made: List[Optional[Any]] = []

    def step(done: int, total: int) -> None:
        if not made:
            made.append(bar(total, unit, quiet, desc))
        b = made[0]
        if b is not None:
            b.n = done
            b.refresh()

    def close() -> None:
        if made and made[0] is not None:
            made[0].close()
    return step, close
