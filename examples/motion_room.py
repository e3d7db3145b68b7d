"""Character motion: walk into a wall, climb a step, jump, wall-run, in a JSON room.

    python examples/motion_room.py [WORLD_FILE]

Without an argument the world is a small JSON scene written here (a room with a step and a
tall wall); any OBJ / glTF / GLB / STL or JSON scene can be passed instead.  No game data needed.
"""
import json
import sys
import tempfile
from pathlib import Path

from meteor_anim.motion import Body, World

if len(sys.argv) > 1:
    world = World.load(sys.argv[1])
else:
    scene = {
        "boxes": [
            {"min": [-200, -200, -10], "max": [200, 200, 0]},     # floor
            {"min": [40, -200, 0], "max": [200, 200, 6]},         # a 6-unit step
            {"min": [-200, -70, 0], "max": [200, -50, 300]},      # a tall wall (south)
        ]
    }
    with tempfile.TemporaryDirectory() as td:
        path = Path(td) / "room.json"
        path.write_text(json.dumps(scene, indent=1))
        world = World.load(path)
print(f"world: {world.triangle_count} triangles from {world.source}")

hz = 30
body = Body.at(world, (0, 0, 0))
for _ in range(hz):                       # walk east onto the step (145 units/s root motion)
    t = body.step(1 / hz, (145 / hz, 0, 0))
print(f"after walking east: feet at {t.position.round(2)}, on ground {t.on_ground}")

body.yaw = 0.0                            # face native -Y: the wall
body.jump()
body.velocity[1] = -180                   # the game's forward jump speed
top, poses = 0.0, set()
for _ in range(3 * hz):
    t = body.step(1 / hz)
    top = max(top, t.position[2])
    if t.climb_pose is not None:
        poses.add(t.climb_pose)
print(f"jump at the wall: highest feet {top:.1f} (a plain jump reaches 68 above the step), "
      f"climb poses {sorted(poses)}, back on the ground {t.on_ground}, "
      f"contact normal {None if t.contact_normal is None else t.contact_normal.round(3)}")
