"""``meteor-anim render``: a character drawn on the CPU -- a still, a contact sheet, or a
whole move as GIF / WebP / MP4, the format chosen by the output's extension."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from ._table import emit as _emit
from .args import CHARACTER, FRAME, POSE_ID, Rule, add_weapon, excludes, needs
from .args import number as _number
from .progress import step_bar


def _animated(args: argparse.Namespace) -> bool:
    from ..outputs.movie import ANIMATED, render_format
    return render_format(args.out) in ANIMATED and args.pose is not None and args.sheet is None


def _animated_only(option: str) -> Rule:
    """``option`` applies to a whole move (--pose into .gif/.webp/.mp4) only."""
    dest = option.lstrip("-")

    def rule(args: argparse.Namespace) -> Optional[str]:
        if getattr(args, dest) is not None and not _animated(args):
            return f"{option} needs --pose and a .gif, .webp or .mp4 output (and no --sheet)"
        return None
    return rule


def _even_mp4(args: argparse.Namespace) -> Optional[str]:
    from ..outputs.movie import render_format
    if render_format(args.out) == "mp4" and (args.size[0] % 2 or args.size[1] % 2) and not args.sheet:
        return f"--size for an .mp4 must be even, not {args.size[0]}x{args.size[1]}"
    return None


def _still_only(option: str) -> Rule:
    """``option`` applies to a still only (an animated output plays the whole move)."""
    dest = option.lstrip("-")

    def rule(args: argparse.Namespace) -> Optional[str]:
        if getattr(args, dest) is not None and _animated(args):
            return f"{option} is for a still; a .gif, .webp or .mp4 plays the whole move (use --frames)"
        return None
    return rule


def _size(text: str) -> Tuple[int, int]:
    """``WxH`` or ``N`` (square), each side 16..4096 pixels."""
    parts = text.lower().split("x")
    try:
        dims = [int(p) for p in parts]
    except ValueError:
        dims = []
    if len(dims) == 1:
        dims = dims * 2
    if len(dims) != 2:
        raise argparse.ArgumentTypeError(f"size must be WxH or N (pixels, 16..4096), not {text!r}")
    if not all(16 <= d <= 4096 for d in dims):
        raise argparse.ArgumentTypeError(f"each side of the size must be in 16..4096 pixels, not {text}")
    return dims[0], dims[1]


def _output(text: str) -> Path:
    from ..errors import MeteorError
    from ..outputs.movie import render_format
    try:
        render_format(text)
    except MeteorError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return Path(text)


def register(sub: Any) -> None:
    from ..model.folder import LODS
    p = sub.add_parser("render", help="draw a character on the CPU: PNG still, contact sheet, or GIF/WebP/MP4 of a move",
                       description="Skin character N at its rest pose, at time T of pose P, or at raw frame F, and "
                                   "draw it textured and lit, over a ground grid with a soft shadow. The output's "
                                   "extension picks the format: .png (a still), .gif/.webp/.mp4 (with --pose: the "
                                   "whole move at --fps, in one framing). With --sheet K, K moments of the pose "
                                   "tiled into one image, each labelled with its time.")
    p.add_argument("folder", type=Path, help="game folder")
    p.add_argument("-c", "--character", type=CHARACTER, required=True, metavar="N")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--rest", action="store_true", help="the T-pose (default)")
    g.add_argument("--pose", type=POSE_ID, metavar="P", help="pose id")
    g.add_argument("--frame", type=FRAME, metavar="F",
                   help="raw frame number of --source")
    p.add_argument("--time", type=_number(float, 0.0, 3600.0, "--time"), default=None, metavar="T",
                   help="seconds into --pose for a still (default 0)")
    p.add_argument("--source", type=int, choices=(0, 1), default=None, help="frame source for --frame (default 1)")
    p.add_argument("--sheet", type=_number(int, 1, 256, "--sheet"), default=None, metavar="K",
                   help="with --pose: K moments of the pose, tiled")
    p.add_argument("--columns", type=_number(int, 1, 64, "--columns"), default=None,
                   help="tiles per row of a --sheet (default 4)")
    p.add_argument("--size", type=_size, default=(512, 512), metavar="WxH",
                   help="picture (or tile) size in pixels, WxH or N (default 512x512)")
    p.add_argument("--fps", type=_number(float, 1.0, 120.0, "--fps"), default=None,
                   help="frames per second of a GIF/WebP/MP4 (default 30)")
    p.add_argument("--frames", type=_number(int, 1, 5000, "--frames"), default=None, metavar="K",
                   help="frames of a GIF/WebP/MP4 (default: one pass of the pose at --fps; loops wrap at the "
                        "game's loop)")
    p.add_argument("--yaw", type=_number(float, -360.0, 360.0, "--yaw"), default=0.0,
                   help="turn the camera around the character, degrees")
    p.add_argument("--pitch", type=_number(float, -89.0, 89.0, "--pitch"), default=10.0,
                   help="the camera looks down by this many degrees (default 10)")
    p.add_argument("--supersample", type=_number(int, 1, 8, "--supersample"), default=3,
                   help="anti-aliasing: draw this many times larger, then average down (default 3)")
    p.add_argument("--lod", choices=LODS, default=None, help="mesh detail")
    from ..outputs import ALPHA_MODES
    p.add_argument("--alpha", choices=ALPHA_MODES, default="mask",
                   help="\"ALPHA\" materials: mask = alpha test at 0.5 (default), blend = blended")
    p.add_argument("--no-texture", action="store_true", help="flat grey instead of the textures")
    p.add_argument("--no-ground", action="store_true", help="no ground grid and shadow")
    add_weapon(p, help="the weapon in the hands, with its trail while a pose's trail window is open: default = "
                       "the character's own (none when the remake's tables give none), none, or a model name "
                       "(w7_15) or weapon-item id")
    p.add_argument("-o", "--out", type=_output, required=True, metavar="OUT",
                   help="output file: .png, .gif, .webp or .mp4")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--threads", type=_number(int, 1, 64, "--threads"), default=None, metavar="T",
                   help="frames of a GIF/WebP/MP4 drawn at once (default: the cores, at most 4; the same "
                        "pictures either way)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no warnings on stderr")
    p.set_defaults(func=run_render, rules=[
        needs("--sheet", "--pose"), needs("--columns", "--sheet"), needs("--source", "--frame"),
        needs("--time", "--pose"), excludes("--time", "--sheet"), _still_only("--time"),
        _animated_only("--fps"), _animated_only("--frames"), _animated_only("--threads"), excludes("--frames", "--sheet"),
        needs("--frames", "--pose"), _even_mp4])


def run_render(args: argparse.Namespace) -> int:
    import numpy as np

    from .._atomic import check_output_dir, output_dir
    from ..errors import MeteorError
    from ..model.character import load_character
    from ..outputs.movie import ANIMATED, render_format, write_render
    from ..outputs.preview import PreviewOptions, contact_sheet, move_times, render, render_frames
    fmt = render_format(args.out)
    fps = 30.0 if args.fps is None else args.fps
    if not args.force and args.out.exists():
        raise MeteorError(f"{args.out}: exists; use --force to overwrite")
    check_output_dir(args.out.parent)      # the export rule: checked first, created after the work
    ch = load_character(args.folder, args.character, args.lod)
    from ..model.weapon import choose_weapon
    weapon = choose_weapon(ch.folder, args.character, args.weapon)
    notes_before = len(ch.notes)
    w, h = args.size
    opts = PreviewOptions(width=w, height=h, yaw=args.yaw, pitch=args.pitch, textured=not args.no_texture,
                          alpha=args.alpha, supersample=args.supersample, ground=not args.no_ground)
    mode: Dict[str, Any]
    frames: List[Any]
    if args.sheet:
        frames = [contact_sheet(ch, args.pose, args.sheet, columns=args.columns or 4, options=opts,
                                 weapon=weapon)]
        mode = {"pose": args.pose, "sheet": args.sheet}
    elif args.pose is not None and fmt in ANIMATED:
        times = move_times(ch.clip(args.pose).duration, fps, args.frames)
        step, close = step_bar("frame", args.quiet, f"pose {args.pose}")
        try:
            frames = render_frames(ch, args.pose, times, options=opts, threads=args.threads, progress=step,
                                   weapon=weapon)
        finally:
            close()
        mode = {"pose": args.pose, "duration": round(float(len(times) / fps), 6)}
    else:
        if args.pose is not None:
            from ._time import note_time
            t = 0.0 if args.time is None else args.time
            mode = {"pose": args.pose, "time": t}
            used = note_time(ch, args.pose, t, args.quiet)
        elif args.frame is not None:
            mode = {"frame": args.frame, "source": 1 if args.source is None else args.source}
        else:
            mode = {"rest": True}
        frames = [render(ch, options=opts, weapon=weapon, **mode)]
        if args.pose is not None:
            mode["time_used"] = round(used, 9)
    if fmt == "mp4" and (frames[0].shape[0] % 2 or frames[0].shape[1] % 2):
        frames = [np.pad(f, ((0, f.shape[0] % 2), (0, f.shape[1] % 2), (0, 0)), mode="edge") for f in frames]
    for note in ch.notes[notes_before:] if not args.quiet else ():
        print(f"meteor-anim: warning: {note}", file=sys.stderr)
    with output_dir(args.out.parent):      # a failed encode or write leaves no empty folder
        write_render(args.out, frames, fps=fps, overwrite=args.force)
    height, width = frames[0].shape[:2]
    info = {"path": str(args.out), "format": fmt, "width": int(width), "height": int(height),
            "frames": len(frames), "fps": fps, "character": args.character, **mode,
            "weapon": None if weapon is None else weapon.describe()}
    what = f"{len(frames)} frames at {fps:g} fps" if len(frames) > 1 else "still"
    _emit(info, args.json, f"{args.out}: {width}x{height} {fmt} ({what}) of character {args.character}")
    return 0
