"""Walk and run the game's way: by the stick, not by the frames.  The game's own walks and
runs (P0 poses 140-150) do not move d_base; MeteorController moves a character on the ground
at 135 units/s forward and 45 back or sideways (MoveSpeed 1000) while the stick is held.
Here a run is played with the stick held forward into a wall, then let go.

    python examples/motion_stick.py

Runs on the generated sample character, or on character 0 of METEOR_DATA when it is set (the
sample's run also moves d_base, so there the two add up).
"""
from _data import DATA

from meteor_anim.model.character import load_character
from meteor_anim.motion import World
from meteor_anim.motion.simulate import simulate
from meteor_anim.play.script import check_script

ch = load_character(DATA, 0, with_mesh=False)
run = 144 if any(p.id == 144 for p in ch.playable_poses()) else ch.playable_poses()[0].id
# a wall whose face is 150 units ahead (the character faces native -Y)
world = World.from_scene({"up": "z", "planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]}],
                          "boxes": [{"min": [-300, -190, 0], "max": [300, -150, 100]}]})
script = check_script({"dt": 1 / 30, "duration": 2.0,
                       "commands": [{"t": 0, "play": run, "blend": 0}, {"t": 0, "move": "forward"},
                                    {"t": 1.6, "move": None}]})
for tick in simulate(ch, script, world)["ticks"][::6]:
    x, y, z = tick["position"]
    print(f"t {tick['t']:.2f} s  y {y:8.2f}  speed {0.0 - tick['velocity'][1]:6.1f}  "
          f"{'at the wall' if tick['touching_wall'] else ''}")
