"""``meteor-anim view``: every character of a game folder in the browser, served from
memory by a hardened local HTTP server (see docs/viewer.md)."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from .args import PORT, weapon_spec, add_alpha, add_character, add_folder, add_lod, add_poses, add_root_motion


def register(sub: Any) -> None:
    p = sub.add_parser("view", help="play every character and pose in the browser (local web server)",
                       description="Serve a three.js page for the whole game folder on a local HTTP server that "
                                   "answers only its own routes: a character picker, every pose with a timeline, "
                                   "blends, overlays. Each character's GLB is built in memory on first use. "
                                   "Works offline (three.js ships with meteor-anim). Ctrl-C stops it.")
    add_folder(p, help="game folder, or a .gmb/.gmc scene object (its .des beside it) to show on its own")
    p.add_argument("--object", type=weapon_spec, default=None, metavar="NAME",
                   help="show scene object (or weapon) NAME of the folder on its own (BBox01; any case): "
                        "like giving its .gmb/.gmc, with the folder's textures")
    add_character(p, required=False,
                  help="character shown first (default: the lowest number); its model is built at start-up")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; anything else is reachable from outside "
                        "and prints a warning)")
    p.add_argument("--port", type=PORT, default=8000, help="TCP port (default 8000; 0 = any free port)")
    add_lod(p)
    add_poses(p, help="pose ids to include, e.g. 0,3,10-20 (default: every playable pose)")
    add_root_motion(p)
    add_alpha(p)
    p.add_argument("--cdn", action="store_true",
                   help="load three.js from its pinned CDN instead of the copy shipped with meteor-anim")
    p.add_argument("--edit", action="store_true",
                   help="let the page change the poses' timing, windows and links and save them to the "
                        ".pos files of FOLDER (a backup is kept beside each; read-only without it)")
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
    obj = args.object
    if args.folder.suffix.lower() in (".gmb", ".gmc") and args.folder.is_file():
        # a scene object (or weapon) on its own, with the .des beside it (issue 23)
        obj, args.folder = args.folder.stem, args.folder.parent
    elif not args.folder.is_dir():
        from ..model.folder import folder_error
        raise folder_error(args.folder)
    site = build_site(args.folder, args.character, lod=args.lod, poses=args.poses, root_motion=args.root_motion,
                      alpha=args.alpha, cdn=args.cdn, edit=args.edit, obj=obj)
    for w in site.warnings:
        print(f"meteor-anim: warning: {w}", file=sys.stderr)
    if site.cdn:
        print("meteor-anim: three.js comes from its pinned CDN (--cdn)", file=sys.stderr)
    log = (lambda m: print(f"meteor-anim: {m}", file=sys.stderr)) if args.verbose else None
    try:
        server = make_server(site, args.host, args.port, log=log)
    except OSError as e:
        raise MeteorError(f"cannot listen on {args.host}:{args.port}: {e.strerror or e}") from None
    assert site.catalogue is not None
    n = len(site.catalogue.numbers)
    what = f"object {obj}" if obj is not None else f"{n} character(s)"
    mode = "; editing: saves go to its .pos files" if args.edit else ""
    print(f"serving {what} of {args.folder} at {server.url}{mode}  (Ctrl-C to stop)", flush=True)
    if not args.no_browser:
        _open_browser(server.url)
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        print("meteor-anim: viewer stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0
