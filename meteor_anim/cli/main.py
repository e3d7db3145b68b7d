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
from .registry import build_parser

__all__ = ["main", "emit"]


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except MeteorError as e:
        print(f"meteor-anim: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("meteor-anim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `meteor-anim poses ... | head`
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
