"""The ``meteor-anim`` command: thin argument parsing over the library.

Every command prints a readable table by default and JSON with ``--json``.  Errors the
project raises on purpose (bad file, missing data) are printed in one line, exit code 2.
The commands are listed in :mod:`.registry`, one module each.
"""
from __future__ import annotations

import sys
from typing import Optional, Sequence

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


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    broken = check_rules(args)          # options that conflict: the same one-line usage error
    if broken:
        prog = f"meteor-anim {args.command}"
        print(f"{prog}: error: {broken} (see {prog} --help)", file=sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except MeteorError as e:
        print(f"meteor-anim: error: {one_line(str(e))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("meteor-anim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `meteor-anim poses ... | head`
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
