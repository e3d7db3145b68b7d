"""``meteor-anim render``: a PNG preview of a character at a pose, or a contact sheet."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Dict

from .commands import _emit, command


@command
def add_render(sub: Any) -> None:
    p = sub.add_parser("render", help="render a PNG preview of a character (CPU, no GPU)",
                       description="Skin character N at its rest pose, at time T of pose P, or at raw frame F, "
                                   "and draw it textured and lit from the front into a PNG. With --sheet K, "
                                   "K renders spread over the pose, tiled into one image.")
    p.add_argument("folder", type=Path, help="game folder")
    p.add_argument("-c", "--character", type=int, required=True, metavar="N")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--rest", action="store_true", help="the T-pose (default)")
    g.add_argument("--pose", type=int, metavar="P", help="pose id")
    g.add_argument("--frame", type=int, metavar="F", help="raw frame number of --source")
    p.add_argument("--time", type=float, default=0.0, metavar="T", help="seconds into --pose (default 0)")
    p.add_argument("--source", type=int, choices=(0, 1), default=1, help="frame source for --frame (default 1)")
    p.add_argument("--sheet", type=int, default=0, metavar="K", help="with --pose: K renders over the pose, tiled")
    p.add_argument("--columns", type=int, default=4, help="tiles per row of a --sheet (default 4)")
    p.add_argument("--size", type=int, default=512, help="pixels per image side (default 512)")
    p.add_argument("--yaw", type=float, default=0.0, help="turn the camera around the character, degrees")
    p.add_argument("--lod", choices=("full", "800", "300"), default=None, help="mesh detail")
    p.add_argument("--no-texture", action="store_true", help="flat grey instead of the textures")
    p.add_argument("-o", "--out", type=Path, required=True, help="output .png")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run_render)


def run_render(args: argparse.Namespace) -> int:
    from .._atomic import atomic_write_bytes
    from ..errors import MeteorError
    from ..model.character import load_character
    from ..outputs.preview import PreviewOptions, contact_sheet, png_bytes, render
    if not 16 <= args.size <= 8192:
        raise MeteorError(f"--size must be between 16 and 8192, not {args.size}")
    if args.sheet and args.pose is None:
        raise MeteorError("--sheet needs --pose")
    if args.sheet < 0 or args.sheet > 256:
        raise MeteorError("--sheet takes 1..256 renders")
    if not args.force and args.out.exists():
        raise MeteorError(f"{args.out}: exists; use --force to overwrite")
    ch = load_character(args.folder, args.character, args.lod)
    opts = PreviewOptions(size=args.size, yaw=args.yaw, textured=not args.no_texture)
    mode: Dict[str, Any]
    if args.sheet:
        image = contact_sheet(ch, args.pose, args.sheet, columns=args.columns, options=opts)
        mode = {"pose": args.pose, "sheet": args.sheet}
    else:
        if args.pose is not None:
            mode = {"pose": args.pose, "time": args.time}
        elif args.frame is not None:
            mode = {"frame": args.frame, "source": args.source}
        else:
            mode = {"rest": True}
        image = render(ch, options=opts, **mode)
    atomic_write_bytes(args.out, png_bytes(image), overwrite=args.force)
    info = {"path": str(args.out), "width": int(image.shape[1]), "height": int(image.shape[0]),
            "character": args.character, **mode}
    _emit(info, args.json, f"{args.out}: {image.shape[1]}x{image.shape[0]} preview of character {args.character}")
    return 0
