"""The memory budget of heavy requests (docs/robustness.md): ask what a render would cost
before drawing it, see a too-large one refused in one line, and a world or script checked
the same way.  ``meteor-anim --memory 4G render ...`` or METEOR_ANIM_MEMORY=4G raises it.

    python examples/memory_budget.py [GAME_FOLDER] [NUMBER]
"""
import sys

from _data import DATA

import meteor_anim as ma
from meteor_anim import _budget
from meteor_anim.motion.scene import closed_room
from meteor_anim.motion.world import World
from meteor_anim.outputs.preview import PreviewOptions, render, render_memory

folder = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else DATA
number = int(sys.argv[2]) if len(sys.argv) > 2 else 0
print(f"budget: {_budget.human(_budget.memory_budget())}")
for size, ss in ((512, 3), (2048, 4), (4096, 8)):
    opt = PreviewOptions(size=size, supersample=ss)
    print(f"render {size}x{size} at supersample {ss}: about {_budget.human(render_memory(opt))}")

ch = ma.load_character(folder, number, with_mesh=True)
try:
    render(ch, rest=True, options=PreviewOptions(size=4096, supersample=8))
except _budget.BudgetError as e:          # refused before a single buffer is allocated
    print(f"refused: {e}")

_budget.set_budget(64 << 20)              # what `meteor-anim --memory 64M` does for one command
try:
    World.from_scene(closed_room(crates=6000), "room.json")
except _budget.BudgetError as e:
    print(f"refused: {e}")
finally:
    _budget.set_budget(None)
print(f"the same room within the default budget: {World.from_scene(closed_room(crates=6000)).triangle_count} triangles")
