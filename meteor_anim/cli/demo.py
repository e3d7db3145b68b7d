"""``meteor-anim demo``: the project doing its job in one command, on the generated sample
character (or on character 0 of a game folder).

Steps, each printing one progress line: write the sample folder; export a GLB with every
playable pose; play a walk into an attack on the action player (the game's freeze blend
included) and render it to an animated GIF; simulate a walk into a wall and a jump (player
and character controller) with its plot; print the command that opens the browser viewer.  Everything lands in one output folder, with a ``demo.json`` summary.  This is the
one layer that may use both ``synthetic`` and ``outputs``, so the orchestration lives here.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union


#: The sample's character number (its files are P0.* / p0.*).
SAMPLE_CHARACTER = 0


@dataclass
class DemoResult:
    """Where each output went, and how long each step took (seconds)."""

    folder: Path
    character: int
    outputs: Dict[str, Path] = field(default_factory=dict)
    seconds: Dict[str, float] = field(default_factory=dict)
    notes: List[str] = field(default_factory=list)
    viewer_command: str = ""


def _step(result: DemoResult, name: str, index: int, total: int,
          progress: Callable[[str], None]) -> Callable[..., None]:
    t0 = time.perf_counter()

    def done(what: str, path: Optional[Path] = None) -> None:
        dt = time.perf_counter() - t0
        result.seconds[name] = round(dt, 3)
        if path is not None:
            result.outputs[name] = path
        where = f" -> {path}" if path is not None else ""
        progress(f"[{index}/{total}] {what}{where} ({dt:.1f} s)")
    return done


def run_demo(out_dir: Union[str, os.PathLike], folder: Optional[Union[str, os.PathLike]] = None,
             character: int = SAMPLE_CHARACTER, *, progress: Callable[[str], None] = print,
             steps: Sequence[str] = ("sample", "glb", "gif", "simulate", "viewer"),
             backend: str = "numpy") -> DemoResult:
    """Run the demo into ``out_dir``; without ``folder`` on the generated sample.

    The jobs run on their numpy ``backend``: for one small character the compiled kernels'
    first-use compilation (tens of seconds on a fresh install) would cost far more than it
    saves (benchmarks/bench_demo.py measures both)."""
    from .._atomic import output_dir
    from ..runtime import use_backend
    with use_backend(backend), output_dir(out_dir):     # a failed demo leaves no empty folder
        return _run_demo(out_dir, folder, character, progress, steps)


def _run_demo(out_dir: Union[str, os.PathLike], folder: Optional[Union[str, os.PathLike]],
              character: int, progress: Callable[[str], None], steps: Sequence[str]) -> DemoResult:
    from .._atomic import atomic_write_bytes
    from ..model.character import load_character
    from ..synthetic.demo import GIF_FPS, GIF_SIZE, pick_moves, walk_into_attack
    from ..synthetic.sample import make_sample_folder
    from ..outputs import ExportOptions
    from ..outputs.batch import export_character
    from ..outputs.preview import PreviewOptions, gif_bytes, render_sequence

    out = Path(out_dir)
    total = len(steps)
    n = 0
    result = DemoResult(Path(folder) if folder is not None else out / "sample", int(character))

    n += 1
    done = _step(result, "sample", n, total, progress)
    if folder is None:
        make_sample_folder(result.folder)
        done("sample character written (P0 in the four formats, character.amb, texture)", result.folder)
    else:
        done(f"using the game folder {result.folder}, character {character}")
    ch = load_character(result.folder, character)
    result.notes.extend(ch.notes)
    # the weapon in the hands (issue 23): the sample's sword, or the character's own
    from ..model.weapon import choose_weapon
    from ..synthetic import SAMPLE_WEAPON
    weapon_spec = SAMPLE_WEAPON if folder is None else "default"
    weapon = choose_weapon(ch.folder, character, weapon_spec)

    if "glb" in steps:
        n += 1
        done = _step(result, "glb", n, total, progress)
        r = export_character(result.folder, character, out, ExportOptions(format="glb", root_motion="keep",
                                                                          force=True, weapon=weapon_spec))
        for w in r.warnings:
            if w not in result.notes:
                result.notes.append(w)
        done(f"GLB with {r.animations} animations (one per playable pose)", Path(r.paths[0]))

    if "gif" in steps:
        n += 1
        done = _step(result, "gif", n, total, progress)
        walk, attack = pick_moves(ch)
        pose_times: List[float] = []
        rot, trans, pos, face, poses = walk_into_attack(ch, walk, attack, pose_times=pose_times)
        pos[:, :2] = 0.0                        # a camera that follows the character
        trail = _trail_ticks(ch, attack, poses, pose_times, GIF_FPS) if weapon is not None else None
        frames = render_sequence(ch, rot, trans, positions=pos, facing_deg=face,
                                 options=PreviewOptions(size=GIF_SIZE, yaw=90.0), weapon=weapon, trail=trail)
        # named for what it shows: without a playable attack (a game folder lacking character.amb) a walk
        path = out / (f"p{character}_walk_attack.gif" if attack is not None else f"p{character}_walk.gif")
        data = gif_bytes(frames, GIF_FPS)
        atomic_write_bytes(path, data, overwrite=True)
        what = f"pose {walk} into {attack}" if attack is not None else f"pose {walk} (no playable attack)"
        done(f"GIF of {what}, {len(frames)} ticks at {GIF_FPS} fps ({_gif_frames(data)} frames in the file: "
             "equal consecutive ticks are merged)", path)

    if "simulate" in steps:
        n += 1
        done = _step(result, "simulate", n, total, progress)
        path, line = _simulate_step(ch, out, character)
        done(line, path)

    if "viewer" in steps:
        n += 1
        done = _step(result, "viewer", n, total, progress)
        result.viewer_command = f"meteor-anim view {_quote(result.folder)} -c {character}"
        done(f"open it in the browser: {result.viewer_command}  (then http://127.0.0.1:8000/)")

    summary = {"folder": str(result.folder), "character": result.character,
               "outputs": {k: str(v) for k, v in result.outputs.items()}, "seconds": result.seconds,
               "viewer_command": result.viewer_command, "notes": result.notes}
    atomic_write_bytes(out / "demo.json", (json.dumps(summary, indent=2, ensure_ascii=False) + "\n").encode(),
                       overwrite=True)
    return result


#: The simulate step's world: a floor and a wall whose face is WALL_Y (native -Y is forward).
WALL_Y = -100.0
WALL_SCENE = {"up": "z",
              "planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]}],
              "boxes": [{"min": [-200, WALL_Y - 40, 0], "max": [200, WALL_Y, 120]}]}


def wall_script(walk: int, jump_pose: Optional[int], stick: bool = False) -> Dict[str, Any]:
    """Walk forward into the wall (it stops there), turn round at 2.0 s, walk away, jump at
    2.4 s (the game's full take-off speed, 368.8 units/s: apex 68), land, walk on.  With
    ``stick`` the stick is held forward all along (the game's own walks move that way: their
    frames do not move d_base)."""
    cmds: List[Dict[str, Any]] = [{"t": 0, "play": walk}, {"t": 2.0, "face_deg": 180}]
    if stick:
        cmds.insert(1, {"t": 0, "move": "forward"})
    if jump_pose is not None:
        cmds.append({"t": 2.4, "play": jump_pose})
    cmds.append({"t": 2.4, "jump": 368.8})
    return {"dt": 1 / 30, "duration": 4.0, "start": {"position": [0, 0, 0], "facing_deg": 0}, "commands": cmds}


def _simulate_step(ch: Any, out: Path, character: int) -> Tuple[Path, str]:
    from .._atomic import atomic_write_bytes
    from ..motion.constants import RADIUS
    from ..motion.simulate import simulate
    from ..motion.world import World
    from ..outputs.trajectory_plot import write_plot
    from ..play.script import check_script
    from ..synthetic.demo import pick_moves
    walk, _ = pick_moves(ch)
    jump = 151 if ch.poses is not None and any(p.id == 151 for p in ch.playable_poses()) else None
    world = World.from_scene(WALL_SCENE, "wall_scene.json")
    doc = wall_script(walk, jump)
    # the synthetic walk travels by d_base: its loop wraps the loop-safe way (the game's
    # own walks do not move d_base, and the game's wrap would step the synthetic one back)
    res = simulate(ch, check_script(doc, "wall_script.json"), world, root="smooth")
    stick = max(abs(tk["position"][1]) for tk in res["ticks"]) < 1.0
    if stick:        # the walk's frames do not move d_base (the game's do not): walk by the stick
        doc = wall_script(walk, jump, stick=True)
        res = simulate(ch, check_script(doc, "wall_script.json"), world, root="smooth")
    for name, obj in (("wall_scene.json", WALL_SCENE), ("wall_script.json", doc)):
        atomic_write_bytes(out / name, (json.dumps(obj, indent=1) + "\n").encode(), overwrite=True)
    path = out / f"p{character}_wall_jump.json"
    atomic_write_bytes(path, (json.dumps(res, ensure_ascii=False) + "\n").encode(), overwrite=True)
    plot = out / f"p{character}_wall_jump.png"
    write_plot(plot, res, world, title=f"character {character}: walk into a wall, turn, jump")
    ticks = res["ticks"]
    hit = next((tk for tk in ticks if tk["touching_wall"]), None)
    apex = max(tk["position"][2] for tk in ticks)
    travel = max(abs(tk["position"][1]) for tk in ticks)
    if hit is None:
        wall = "did not reach the wall" + (" (it does not move)" if travel < 1.0 else "")
    else:
        gap = abs(hit["position"][1] - WALL_Y) - float(RADIUS)
        wall = f"stopped at the wall at t = {hit['t']:.2f} s (gap {gap:.2f})"
    if stick:
        wall = f"walked by the stick, as the game walks (its frames do not move d_base), {wall}"
    return path, f"simulate: walk (pose {walk}) {wall}; jump apex z = {apex:.1f}; plot {plot}"


def _trail_ticks(ch: Any, attack: Optional[int], poses: Sequence[int], pose_times: Sequence[float],
                 fps: float) -> Optional[Tuple[Any, Any, Any]]:
    """(tick times, window open per tick, spec) of the attack's trail, or None without one."""
    import numpy as np

    from ..play.trails import trail_spec
    if attack is None:
        return None
    p = ch.pose(attack)
    spec = trail_spec(p, ch.timing(p))
    if spec is None:
        return None
    open_ = np.array([q == attack and spec.t0 <= t <= spec.t1 for q, t in zip(poses, pose_times)])
    return np.arange(len(poses)) / fps, open_, spec


def _gif_frames(data: bytes) -> int:
    """Frames in a GIF as written (Pillow merges equal consecutive frames into one longer one)."""
    import io

    from PIL import Image
    with Image.open(io.BytesIO(data)) as im:
        return int(getattr(im, "n_frames", 1))


def _quote(p: Path) -> str:
    import shlex
    return shlex.quote(str(p))




def register(sub: Any) -> None:
    p = sub.add_parser("demo", help="show the project at work on a generated sample character (no game needed)",
                       description="Write the generated sample character (or use character 0 of FOLDER), then "
                                   "export a GLB of every pose, render a walk into an attack to an animated GIF, "
                                   "simulate a walk into a wall and a jump with its plot, and print the command "
                                   "that opens the viewer. One progress line per step; see docs/synthetic.md.")
    p.add_argument("folder", type=Path, nargs="?", default=None,
                   help="a game folder (default: the generated sample character)")
    p.add_argument("--out", type=Path, default=Path("meteor-demo"), metavar="DIR",
                   help="where everything is written (default ./meteor-demo; a folder of a previous demo is "
                        "written over, any other non-empty folder only with --force)")
    p.add_argument("--force", action="store_true", help="write into a non-empty folder that is not a demo's")
    p.set_defaults(func=run_demo_command)


def run_demo_command(args: argparse.Namespace) -> int:
    from ..errors import MeteorError
    if args.out.exists() and not args.out.is_dir():
        raise MeteorError(f"{args.out}: exists and is not a folder")
    if (not args.force and args.out.is_dir() and not (args.out / "demo.json").exists()
            and any(args.out.iterdir())):
        raise MeteorError(f"{args.out}: a non-empty folder that holds no earlier demo (no demo.json); "
                          "choose another --out, or use --force to write into it")
    if args.folder is not None and not args.folder.is_dir():
        from ..model.folder import folder_error
        raise folder_error(args.folder)
    r = run_demo(args.out, args.folder, 0, progress=lambda line: print(line, flush=True))
    for note in r.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"done: outputs in {args.out} (summary in {args.out / 'demo.json'})")
    return 0
