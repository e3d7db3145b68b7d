"""``meteor-anim view``: one character in the browser, served from memory by a hardened
local HTTP server (see docs/viewer.md)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .commands import command
from .export import _pose_list


def _port(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= n <= 65535:
        raise argparse.ArgumentTypeError(f"port {n} is outside 0-65535")
    return n


@command
def add_view(sub: Any) -> None:
    p = sub.add_parser("view", help="play a character in the browser (local web server)",
                       description="Build character N's GLB in memory and serve it with a three.js page on a "
                                   "local HTTP server that answers only its fixed routes. Ctrl-C stops it.")
    p.add_argument("folder", type=Path, help="game folder")
    p.add_argument("-c", "--character", type=int, required=True, metavar="N", help="character number")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; anything else is reachable from outside "
                        "and prints a warning)")
    p.add_argument("--port", type=_port, default=8000, help="TCP port (default 8000; 0 = any free port)")
    from ..model.folder import LODS
    p.add_argument("--lod", choices=LODS, default=None, help="mesh detail (default: the most detailed found)")
    p.add_argument("--poses", type=_pose_list, default=None, metavar="LIST",
                   help="pose ids to include, e.g. 0,3,10-20 (default: every playable pose)")
    p.add_argument("--root-motion", choices=("keep", "bake", "drop"), default="keep",
                   help="d_base motion, as for export (default keep)")
    p.add_argument("--cdn", action="store_true", help="load three.js from the pinned CDN even if a local copy exists")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.add_argument("-v", "--verbose", action="store_true", help="log every request on stderr")
    p.set_defaults(func=run_view)


def _open_browser(url: str) -> None:
    """Open ``url`` in a graphical browser.  Without a display, Python's webbrowser would
    start a console browser (lynx, w3m) in this terminal, so there we only print the URL."""
    import os
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        print("meteor-anim: no display found; open the URL above in a browser", file=sys.stderr)
        return
    import webbrowser
    try:
        webbrowser.open(url)
    except Exception as e:  # noqa: BLE001  (no browser is not an error: the URL is printed)
        print(f"meteor-anim: could not open a browser ({e}); open the URL above", file=sys.stderr)


def run_view(args: argparse.Namespace) -> int:
    from ..errors import MeteorError
    from ..outputs.viewer import build_site, make_server
    site = build_site(args.folder, args.character, lod=args.lod, poses=args.poses, root_motion=args.root_motion,
                      use_local_three=not args.cdn)
    for w in site.warnings:
        print(f"meteor-anim: warning: {w}", file=sys.stderr)
    if site.cdn:
        print("meteor-anim: three.js comes from the pinned CDN (no local copy; 'npm ci' in tools/viewer "
              "or METEOR_THREE_DIR serves it locally)", file=sys.stderr)
    log = (lambda m: print(f"meteor-anim: {m}", file=sys.stderr)) if args.verbose else None
    try:
        server = make_server(site, args.host, args.port, log=log)
    except OSError as e:
        raise MeteorError(f"cannot listen on {args.host}:{args.port}: {e.strerror or e}") from None
    n = len([r for r in site.routes if r.endswith(".glb")])
    print(f"serving p{args.character} ({n} model, {len(site.routes)} routes) at {server.url}  (Ctrl-C to stop)",
          flush=True)
    if not args.no_browser:
        _open_browser(server.url)
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        print("meteor-anim: viewer stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0
