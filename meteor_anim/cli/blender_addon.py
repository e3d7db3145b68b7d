"""``meteor-anim blender-addon``: build the Blender extension zip (offline)."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._table import emit


def register(sub: Any) -> None:
    p = sub.add_parser(
        "blender-addon", help="build the Blender add-on (a 4.2+ extension zip) from this installation",
        description="Write meteor_blade.zip: a Blender 4.2+ extension (File > Import > Meteor Blade character, "
                    "File > Export > Meteor Blade move / mesh) carrying this installation's library. Install it "
                    "with Edit > Preferences > Get Extensions > Install from Disk.",
        epilog="Built offline, nothing downloaded. See docs/blender.md.")
    p.add_argument("-o", "--out", type=Path, default=Path("meteor_blade.zip"), metavar="meteor_blade.zip",
                   help="the zip to write (default meteor_blade.zip)")
    p.add_argument("--force", action="store_true", help="replace the zip if it exists")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run_blender_addon)


def run_blender_addon(args: argparse.Namespace) -> int:
    from ..blender.build import build_addon
    r = build_addon(args.out, force=args.force)
    emit(r, args.json, f"{r['zip']}: Blender extension {r['id']} (Blender {r['blender_version_min']}+), "
                       f"{r['files']} files, {int(r['bytes']) / 1e6:.1f} MB; install it with Edit > Preferences > "  # type: ignore[call-overload]
                       "Get Extensions > Install from Disk")
    return 0
