"""A character's moves through a world: walk into a wall, jump, strike at a target off the line.

    python examples/motion_simulate.py [OUT_FOLDER]

Runs the action player with character motion (meteor_anim.motion) on the generated sample
character, or on character 0 of METEOR_DATA when it is set; writes the path as CSV and a
picture into OUT_FOLDER when given.
"""
import json
import sys
from pathlib import Path

from _data import DATA

from meteor_anim.model.character import load_character
from meteor_anim.motion import World
from meteor_anim.motion.simulate import simulate, to_csv
from meteor_anim.play.script import parse_script

ch = load_character(DATA, 0, with_mesh=False)
ids = {p.id for p in ch.playable_poses()}
walk = 140 if 140 in ids else min(ids)
strike = next((p.id for p in ch.playable_poses() if p.attacks), walk)

world = World.from_scene({"boxes": [{"min": [-300, -300, -10], "max": [300, 300, 0]},      # floor
                                    {"min": [-300, -120, 0], "max": [300, -100, 120]}]})   # a wall ahead
script = parse_script(json.dumps({
    "dt": 1 / 30, "duration": 4.0,
    "commands": [{"t": 0, "play": walk},
                 {"t": 1.0, "jump": 368.8},
                 {"t": 2.6, "target": [40, -60, 0]},
                 {"t": 2.7, "play": strike},
                 {"t": 3.6, "target": None}]}))
out = simulate(ch, script, world)
ticks = out["ticks"]
top = max(ticks, key=lambda t: t["position"][2])
wall = next((t for t in ticks if t["touching_wall"]), None)
print(f"{len(ticks)} ticks; highest feet z {top['position'][2]:.2f} at t = {top['t']:.2f} s (the full jump: 68)")
if wall:
    print(f"first touched the wall at t = {wall['t']:.2f} s, normal {wall['contact_normal']}, "
          f"feet y {wall['position'][1]:.2f} (the wall's face is at y = -100, the capsule's radius 8)")
end = ticks[-1]
print(f"end: feet {[round(v, 2) for v in end['position']]}, pose {end['pose']}, on the ground {end['on_ground']}")
if len(sys.argv) > 1:
    folder = Path(sys.argv[1])
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "path.csv").write_text(to_csv(out))
    from meteor_anim.outputs.trajectory_plot import write_plot
    write_plot(folder / "path.png", out, world, title="motion_simulate")
    print(f"wrote {folder / 'path.csv'} and {folder / 'path.png'}")
