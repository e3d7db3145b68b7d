"""A forward jump into a wall, a wall run, then a wall kick -- and the same run at four tick
rates peaking at the same height (the climb is integrated exactly within a tick).  No game
data needed."""
from __future__ import annotations

import math

from meteor_anim.motion import Body, World

WALL = {"min": [-300, -80, 0], "max": [300, -40, 600]}       # ahead: the front is native -Y


def run(hz: int, yaw_deg: float = 40.0, kick_at: float = 0.0):
    world = World.from_scene({"boxes": [WALL], "planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]})
    b = Body.at(world, yaw=math.radians(yaw_deg))
    b.step(1 / hz)
    b.jump(368.8, "forward")
    b.velocity[:2] = (0.0, -180.0)                           # straight at the wall
    top, kicked, pose = 0.0, None, None
    for i in range(int(2.5 * hz)):
        t = b.step(1 / hz, kick=bool(kick_at) and kicked is None and b.climbing and (i + 1) / hz >= kick_at)
        pose = pose or t.climb_pose
        if kick_at and kicked is None and t.climb_pose is None and pose is not None and t.velocity[2] > 300:
            kicked = t.velocity.round(1).tolist()
        free = 0.0 if t.climb_pose is not None else max(t.velocity[2], 0.0) ** 2 / 2000.0
        top = max(top, t.position[2] + free)
    return pose, top, kicked


for hz in (120, 60, 30, 10):
    pose, top, _ = run(hz)
    print(f"{hz:4d} ticks/s: wall run pose {pose}, apex {top:.2f}")
pose, top, kicked = run(60, 0.0, kick_at=0.4)
print(f"facing the wall (pose {pose}), kicked at 0.4 s: velocity after the kick tick {kicked}, apex {top:.2f}")
