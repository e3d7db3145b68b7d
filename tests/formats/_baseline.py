"""The readers before issue 16, asked in a child process that runs the pinned revision
(``benchmarks/baseline.py``), so the equivalence tests need no kept copy of the old code."""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import baseline  # noqa: E402

#: the last revision before issue 16 changed the .pos/.skc readers and TextCursor's index
BEFORE_ISSUE_16 = "55a78e5"


@functools.lru_cache(maxsize=None)
def oracle(code: str) -> Any:
    """One child per code (kept for the session); skips where the revision is not in this
    clone (a shallow CI checkout: fetch it with ``git fetch --unshallow``)."""
    why = baseline.available(BEFORE_ISSUE_16)
    if why:
        pytest.skip(f"the baseline revision is not here: {why}")
    return baseline.Oracle(BEFORE_ISSUE_16, code)


def previous_outcome(code: str, *args: Any) -> tuple:
    """("ok", result) or ("error", message, line) from the old code, as the tests' outcome()
    says them; any other exception there is a failure of the test."""
    r = oracle(code)(*args)
    if r[0] == "ok":
        return r
    if r[1] == "FormatError":
        return ("error", r[2], r[3])
    raise AssertionError(f"the previous reader raised {r[1]}: {r[2]}")
