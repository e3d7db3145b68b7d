"""Every ``meteor-anim`` command, in the order ``--help`` lists them.

A command is a module of this package with ``register(subparsers)``, which adds its
sub-parser and sets ``func`` (``args -> exit code``).  To add one: write ``cli/NAME.py``
(shared options come from :mod:`.args`, output from :mod:`._table`), import it here and
put it in :data:`COMMANDS`.  See docs/architecture.md.
"""
from __future__ import annotations

import argparse

from .. import __version__
from . import blender_addon, demo, edit_pose, export, import_anim, import_mesh, info, poses, render, sample, simulate, view
from .args import Parser, memory_size

__all__ = ["COMMANDS", "build_parser"]

COMMANDS = (info, poses, edit_pose, sample, export, view, render, import_anim, import_mesh, simulate, demo,
            blender_addon)


def build_parser() -> argparse.ArgumentParser:
    """The ``meteor-anim`` parser with every command of :data:`COMMANDS`."""
    p = Parser(
        prog="meteor-anim",
        description="Read, inspect, play and export Meteor Blade (流星蝴蝶剑) characters.",
        epilog="Run 'meteor-anim COMMAND --help' for the options of one command.")
    p.add_argument("--version", action="version", version=f"meteor-anim {__version__}")
    p.add_argument("--memory", type=memory_size, default=None, metavar="SIZE",
                   help="memory budget of heavy requests (render buffers, worlds, scripts, viewer builds), "
                        "e.g. 512M or 8G; default 4G (less on a small machine or under ulimit -v), or METEOR_ANIM_MEMORY "
                        "(docs/robustness.md)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        command.register(sub)
    return p
