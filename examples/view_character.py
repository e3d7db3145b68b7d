"""Every character of a game folder in the browser, served from memory on 127.0.0.1.

    python examples/view_character.py [GAME_FOLDER] [N] [PORT] [SECONDS]

Defaults: the game data folder ($METEOR_DATA, else the generated sample character), character 0
shown first, port 0 (any free port), serving until Ctrl-C (or for SECONDS, as the example
test does).  The same as ``meteor-anim view GAME_FOLDER -c N --port PORT --no-browser``.
three.js ships with meteor-anim: no network is needed.
"""
from __future__ import annotations

import sys
from pathlib import Path

from meteor_anim import MeteorError
from meteor_anim.outputs.viewer import build_site, make_server

from _data import DATA  # noqa: E402


def main(argv: list) -> int:
    folder = Path(argv[1]) if len(argv) > 1 and argv[1] else DATA
    number = int(argv[2]) if len(argv) > 2 else 0
    port = int(argv[3]) if len(argv) > 3 else 0
    seconds = float(argv[4]) if len(argv) > 4 else None
    try:
        site = build_site(folder, number)
    except MeteorError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    for w in site.warnings:
        print(f"warning: {w}", file=sys.stderr)
    server = make_server(site, "127.0.0.1", port)
    assert site.catalogue is not None
    print(f"{len(site.catalogue.numbers)} character(s), p{number} first; open {server.url}  (Ctrl-C to stop)",
          flush=True)
    if seconds is not None:
        import threading
        threading.Timer(seconds, server.shutdown).start()
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
