"""What ``--time`` becomes on a pose's clock: ``render`` and ``sample`` say when a time was
wrapped into the pose's loop or clamped to its end (a note on stderr, ``"time_used"`` in JSON),
so ``--time 99`` on a 2 s pose no longer draws something without a word."""
from __future__ import annotations

import sys
from typing import Any, Optional, Tuple

__all__ = ["time_used", "note_time"]


def time_used(character: Any, pose: int, t: float) -> Tuple[float, Optional[str]]:
    """(the clock time sampled for play time ``t`` of ``pose``, a note when it differs)."""
    tm = character.clip(pose).timing
    used = float(tm.wrap(t))
    if abs(used - t) <= 1e-9:
        return used, None
    ls = tm.loop_seconds
    if ls is not None and t > ls[1]:
        return used, (f"pose {pose} is {tm.duration:.3f} s long and loops over {ls[0]:.3f}-{ls[1]:.3f} s: "
                      f"--time {t:g} wrapped into the loop, {used:.3f} s used")
    return used, f"pose {pose} is {tm.duration:.3f} s long: --time {t:g} clamped to its end, {used:.3f} s used"


def note_time(character: Any, pose: int, t: float, quiet: bool = False) -> float:
    """:func:`time_used`, printing its note on stderr (unless ``quiet``)."""
    used, note = time_used(character, pose, t)
    if note and not quiet:
        print(f"meteor-anim: note: {note}", file=sys.stderr)
    return used
