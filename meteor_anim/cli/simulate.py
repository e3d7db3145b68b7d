"""``meteor-anim simulate``: play a script of moves on a character, tick by tick."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._table import emit as _emit
from .commands import command


def _character_number(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if not 0 <= n <= 9999:
        raise argparse.ArgumentTypeError(f"character number {n} is outside 0-9999")
    return n


@command
def add_simulate(sub: Any) -> None:
    p = sub.add_parser("simulate", help="play a script of moves on a character and print every tick",
                       description="Run the action player on character N with a JSON script of timed commands "
                                   "(play, queue, face_deg) and print, for every tick, where the character is, "
                                   "what it plays and the events (native space; see docs/player.md).")
    p.add_argument("folder", type=Path, help="game folder")
    p.add_argument("-c", "--character", type=_character_number, required=True, metavar="N",
                   help="character number (0-9999)")
    p.add_argument("--script", type=Path, required=True, metavar="S.json", help="the script (docs/player.md)")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(func=run_simulate)


def run_simulate(args: argparse.Namespace) -> int:
    from ..model.character import load_character
    from ..play.script import read_script
    from ..play.simulate import simulate
    from ._table import render
    script = read_script(args.script)          # a bad script fails before the game is loaded
    ch = load_character(args.folder, args.character, with_mesh=False)
    out = simulate(ch, script)
    rows = [{"t": f"{r['t']:.3f}", "x": f"{r['position'][0]:.2f}", "y": f"{r['position'][1]:.2f}",
             "z": f"{r['position'][2]:.2f}", "facing": f"{r['facing_deg']:.1f}", "pose": r["pose"],
             "frame": r["frame"], "blending": r["blending"],
             "events": " ".join(e["type"] for e in r["events"]) or "-"} for r in out["ticks"]]
    human = render(rows, ["t", "x", "y", "z", "facing", "pose", "frame", "blending", "events"], clip=())
    _emit(out, args.json, human)
    return 0
