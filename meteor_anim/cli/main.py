"""The ``meteor-anim`` command: thin argument parsing over the library.

Every command prints a readable table by default and JSON with ``--json``.  Errors the
project raises on purpose (bad file, missing data) are printed in one line, exit code 2.
"""
from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence

from ..errors import MeteorError
from . import commands
from ._table import emit  # noqa: F401  (its old home)
from . import export  # noqa: F401  (registers the export command)
from . import view  # noqa: F401  (registers the view command)
from . import render  # noqa: F401  (registers the render command)
from . import import_anim  # noqa: F401  (registers the import-anim command)
from . import simulate  # noqa: F401  (registers the simulate command)
from . import demo  # noqa: F401  (registers the demo command)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="meteor-anim",
        description="Read, inspect, play and export Meteor Blade (流星蝴蝶剑) characters.",
        epilog="Run 'meteor-anim COMMAND --help' for the options of one command.")
    from .. import __version__
    p.add_argument("--version", action="version", version=f"meteor-anim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for reg in commands.REGISTRY:
        reg(sub)
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = _parser().parse_args(argv)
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
