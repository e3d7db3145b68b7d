"""A forward jump into a wall, a wall run, then the game's kicks -- and the same run at four
tick rates peaking at the same height (the climb is integrated exactly within a tick), and
the full jump's apex with the game's own per-frame integrator.  No game data needed.

The kicks (the remake's jump key in the air, docs/motion.md): on a wall run rising along the
wall, 100 off it and 200 up (100 back and 100 up facing it); rising in a jump beside a wall,
100 away from it and 447.2 up.
"""
from __future__ import annotations

import math

from meteor_anim.motion import Body, World

WALL = {"min": [-300, -80, 0], "max": [300, -40, 600]}       # ahead: the front is native -Y
SCENE = {"boxes": [WALL], "planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]}


def run(hz: int, yaw_deg: float = 40.0):
    """A jump at the wall: (the wall-run pose, the apex)."""
    b = Body.at(World.from_scene(SCENE), yaw=math.radians(yaw_deg))
    b.step(1 / hz)
    b.jump(368.8, "forward")
    b.velocity[:2] = (0.0, -180.0)                           # straight at the wall
    top, pose = 0.0, None
    for _ in range(int(2.5 * hz)):
        t = b.step(1 / hz)
        pose = pose or t.climb_pose
        free = 0.0 if t.climb_pose is not None else max(t.velocity[2], 0.0) ** 2 / 2000.0
        top = max(top, t.position[2] + free)
    return pose, top


def kick_on_the_run(yaw_deg: float):
    """Kick 0.1 s into a wall run: (the run's pose, the kick's pose, the velocity it set)."""
    b = Body.at(World.from_scene(SCENE), yaw=math.radians(yaw_deg))
    b.step(1 / 60)
    b.jump(368.8, "forward")
    b.velocity[:2] = (0.0, -180.0)
    while not b.climbing:
        b.step(1 / 60)
    for _ in range(6):
        b.step(1 / 60)
    pose = b.climb_pose
    b.wall_kick()
    return pose, b.jump_pose, b.velocity.round(1).tolist()


for hz in (120, 60, 30, 10):
    pose, top = run(hz)
    print(f"{hz:4d} ticks/s: wall run pose {pose}, apex {top:.2f}")
for yaw in (0.0, 40.0, -40.0):
    pose, kick, v = kick_on_the_run(yaw)
    print(f"facing {yaw:+.0f} deg: wall run {pose}, kick pose {kick}, velocity {v}")
beside = Body.at(World.from_scene(SCENE), (0.0, -30.0, 0.0))     # 2 units from the wall, facing it
beside.step(1 / 30)
beside.step(1 / 30, jump=368.8, stick=False)                      # rising, no wall run
beside.wall_kick()
print(f"mid-jump kick beside the wall: pose {beside.jump_pose}, velocity {(beside.velocity + 0.0).round(1).tolist()}")
for integrator in ("exact", "game"):
    for hz in (30, 60):
        b = Body.at(World.from_scene(SCENE), (0.0, 200.0, 0.0), integrator=integrator)
        b.step(1 / hz)
        z0 = float(b.position[2])
        b.jump()
        top = max(float(b.step(1 / hz).position[2]) for _ in range(hz)) - z0
        print(f"integrator {integrator}: full jump apex at {hz} ticks/s {top:.2f}")
