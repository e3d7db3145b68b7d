"""Worlds and drivers shared by the motion tests."""
from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from meteor_anim.motion import Body, CharacterController, World

FLOOR = {"point": [0, 0, 0], "normal": [0, 0, 1]}


def world(*boxes: dict, planes: Sequence[dict] = (FLOOR,)) -> World:
    return World.from_scene({"boxes": list(boxes), "planes": list(planes)})


def walk(body: Body, velocity: Sequence[float], seconds: float, hz: float, **kw) -> list:
    """Constant-velocity root motion (the stand-in for a walk's d_base) for ``seconds``."""
    dt = 1.0 / hz
    v = np.asarray(velocity, dtype=float)
    return [body.step(dt, v * dt, **kw) for _ in range(int(round(seconds * hz)))]


def settle(body: Body, hz: float = 30.0) -> None:
    for _ in range(3):
        body.step(1.0 / hz)
