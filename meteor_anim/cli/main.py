"""The ``meteor-anim`` command: thin argument parsing over the library.

Every command prints a readable table by default and JSON with ``--json``.  Errors the
project raises on purpose (bad file, missing data) are printed in one line, exit code 2.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any, Optional, Sequence

from ..formats.errors import MeteorError
from . import commands
from . import export  # noqa: F401  (registers the export command)
from . import view  # noqa: F401  (registers the view command)
from . import render  # noqa: F401  (registers the render command)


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


def emit(obj: Any, as_json: bool, human: str) -> None:
    """Print JSON (one document) or the human-readable text."""
    if as_json:
        json.dump(obj, sys.stdout, ensure_ascii=False)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(human.rstrip("\n") + "\n")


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
