"""``meteor-anim simulate``: play a script of moves on a character, tick by tick."""
from __future__ import annotations

import argparse
import contextlib
import os
from pathlib import Path
from typing import Any

from .._atomic import atomic_write_files, check_output_dir, output_dir
from ..errors import OutputError
from ._table import emit as _emit
from .args import CHARACTER, add_weapon


def register(sub: Any) -> None:
    p = sub.add_parser("simulate", help="play a script of moves on a character and print every tick",
                       description="Run the action player on character N with a JSON script of timed commands "
                                   "(play, queue, press: the game's keys such as SJ, face_deg, jump, wall_kick, target, move: the stick for walking and running) through a world (an endless floor by default) and print, for every tick, where the character is, "
                                   "what it plays, ground and wall contacts and the events (native space; see docs/player.md, docs/motion.md).")
    p.add_argument("folder", type=Path, help="game folder")
    p.add_argument("-c", "--character", type=CHARACTER, required=True, metavar="N",
                   help="character number (0-9999)")
    p.add_argument("--script", type=Path, required=True, metavar="S.json", help="the script (docs/player.md)")
    p.add_argument("--world", type=Path, metavar="FILE",
                   help="collision geometry: .obj .gltf .glb .stl, a JSON scene (docs/motion.md) or a game "
                        "object .gmb/.gmc with its .des (docs/weapons.md); "
                        "default: an endless floor at z = 0")
    add_weapon(p, help="the weapon held (its hit boxes strike when an Attack block names 'weapon'; each "
                       "tick's attack_volumes): default = the character's own, none, or a model name")
    p.add_argument("--up", choices=("z", "y"), default=None,
                   help="the world file's up axis (default: y for glTF/GLB, z otherwise)")
    p.add_argument("--csv", type=Path, metavar="OUT.csv", help="also write the trajectory as CSV (one row a tick)")
    p.add_argument("--plot", type=Path, metavar="OUT.png",
                   help="also draw the path over the world seen from above and z over time (PNG)")
    p.add_argument("--force", action="store_true", help="overwrite existing --csv / --plot files")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(func=run_simulate)


def run_simulate(args: argparse.Namespace) -> int:
    from ..model.character import load_character
    from ..play.script import read_script
    from ._table import render
    from ..motion.simulate import simulate as simulate_motion, to_csv
    from ..motion.world import World
    if args.csv is not None and args.plot is not None and \
            os.path.realpath(args.csv) == os.path.realpath(args.plot):
        raise OutputError(f"--csv and --plot name the same file ({args.csv}); give each its own")
    script = read_script(args.script)          # a bad script fails before the game is loaded
    world = World.load(args.world, up=args.up) if args.world is not None else None
    for out_path in (args.csv, args.plot):
        if out_path is not None and out_path.is_dir():
            raise OutputError(f"{out_path}: is a folder, not a file")
        if out_path is not None and not args.force and os.path.lexists(out_path):
            raise OutputError(f"{out_path}: exists; use --force to overwrite")
        if out_path is not None:
            check_output_dir(out_path.parent)      # export's rule: checked first, made after the work
    # the mesh sizes the bones' attack boxes (ticks' attack_volumes, issue 23)
    ch = load_character(args.folder, args.character)
    from ..model.weapon import choose_weapon
    out = simulate_motion(ch, script, world, weapon=choose_weapon(ch.folder, args.character, args.weapon))
    files = []
    if args.csv is not None:
        files.append((args.csv, to_csv(out).encode("utf-8")))
    if args.plot is not None:
        from ..outputs.trajectory_plot import plot_png
        files.append((args.plot, plot_png(out, world if world is not None else World.endless_floor(),
                                          title=f"{args.script.name}: character {args.character}")))
    if files:      # both new or both as before (a full disk once left a new CSV beside the old plot)
        with contextlib.ExitStack() as folders:      # a failed write leaves no empty folder
            for folder in dict.fromkeys(p.parent for p, _ in files):
                folders.enter_context(output_dir(folder))
            atomic_write_files(files, overwrite=args.force)
    rows = [{"t": f"{r['t']:.3f}", "x": f"{r['position'][0]:.2f}", "y": f"{r['position'][1]:.2f}",
             "z": f"{r['position'][2]:.2f}", "facing": f"{r['facing_deg']:.1f}", "pose": r["pose"],
             "frame": r["frame"], "blending": r["blending"],
             "ground": "yes" if r["on_ground"] else "-", "wall": "yes" if r["touching_wall"] else "-",
             "events": " ".join(e["type"] for e in r["events"]) or "-"} for r in out["ticks"]]
    human = render(rows, ["t", "x", "y", "z", "facing", "pose", "frame", "blending", "ground", "wall", "events"],
                   clip=())
    _emit(out, args.json, human)
    return 0
