"""The ``meteor-anim`` command: thin argument parsing over the library.

Every command prints a readable table by default and JSON with ``--json``.  Errors the
project raises on purpose (bad file, missing data) are printed in one line, exit code 2.
The commands are listed in :mod:`.registry`, one module each.
"""
from __future__ import annotations

import signal
import sys
from typing import Any, Iterator, Optional, Sequence
from contextlib import contextmanager

from ..errors import MeteorError
from ._table import emit
from .args import check_rules
from .registry import build_parser

__all__ = ["main", "emit"]


#: Longest error line printed (a safety net: messages quote at most errors.EXCERPT_CHARS of an input).
MAX_MESSAGE = 1000


def one_line(message: str) -> str:
    """A message as one line of at most :data:`MAX_MESSAGE` characters (line breaks escaped)."""
    text = message.replace("\r", "\\r").replace("\n", "\\n")
    return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 3] + "..."


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised in the main thread so every ``finally`` and ``with`` runs
    (a killed MP4 encode removes its temporary folder and its ffmpeg)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum: int, _frame: Any) -> None:
    raise Terminated(signum)


@contextmanager
def _signals_unwind() -> Iterator[None]:
    """SIGTERM / SIGHUP unwind the command like Ctrl-C (main thread only; restored after)."""
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None and signal.getsignal(sig) in (signal.SIG_DFL, None):
            old[sig] = signal.signal(sig, _raise_terminated)
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _safe_streams() -> None:
    """An stdout/stderr that cannot encode every character (a Windows redirect in cp1252, an
    ASCII locale) escapes the rest instead of raising UnicodeEncodeError mid-table; JSON
    output then uses ``\\u`` escapes (:func:`._table.emit`), so it stays valid."""
    for stream in (sys.stdout, sys.stderr):
        enc = (getattr(stream, "encoding", None) or "").lower().replace("-", "").replace("_", "")
        if enc not in ("utf8", "utf8sig") and hasattr(stream, "reconfigure"):
            try:
                stream.reconfigure(errors="backslashreplace")
            except (ValueError, OSError):     # a stream that cannot be reconfigured is left alone
                pass


def main(argv: Optional[Sequence[str]] = None) -> int:
    _safe_streams()
    args = build_parser().parse_args(argv)
    broken = check_rules(args)          # options that conflict: the same one-line usage error
    if broken:
        prog = f"meteor-anim {args.command}"
        print(f"{prog}: error: {broken} (see {prog} --help)", file=sys.stderr)
        return 2
    from .. import _budget
    _budget.set_budget(getattr(args, "memory", None))
    try:
        with _signals_unwind():
            return int(args.func(args) or 0)
    except MeteorError as e:
        print(f"meteor-anim: error: {one_line(str(e))}", file=sys.stderr)
        return 2
    except MemoryError:
        # an estimate missed, or the machine has less than the budget: one line, never a traceback
        print(f"meteor-anim: error: {args.command}: out of memory (the memory budget is "
              f"{_budget.human(_budget.memory_budget())}; lower the request, or set a smaller budget with "
              f"meteor-anim --memory SIZE so it is refused up front; docs/robustness.md)", file=sys.stderr)
        return 2
    except RecursionError:
        print(f"meteor-anim: error: {args.command}: an input is nested too deeply to read", file=sys.stderr)
        return 2
    except Terminated as e:
        print(f"meteor-anim: terminated by signal {e.signum}", file=sys.stderr)
        return 128 + e.signum
    except KeyboardInterrupt:
        print("meteor-anim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `meteor-anim poses ... | head`
        return 0
    finally:
        _budget.set_budget(None)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
