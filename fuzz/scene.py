"""The fuzz target of the JSON scene reader (``meteor_anim.motion.scene.parse_scene``), run
by ``python -m fuzz.cover scene``.  Seeds are scenes the project makes itself (the benchmark
room and small documents), so no game data is involved.

Property (:func:`check_scene`): the reader returns triangles or raises FormatError, never any
other exception; at most ``harness.TIME_LIMIT`` s of CPU; traced peak memory within
``harness.mem_bound(size)`` plus the triangles it returns; what it accepts is finite and
builds a World that a controller can query.
"""
from __future__ import annotations

import json
from typing import List

from fuzz import harness
from meteor_anim.errors import FormatError

SMALL = [
    {"boxes": [{"min": [0, 0, 0], "max": [1, 2, 3]}]},
    {"up": "y", "planes": [{"point": [0, 0, 0], "normal": [0, 1, 0], "size": 100}]},
    {"boxes": [{"center": [1, 2, 3], "size": [4, 5, 6], "rotation": [10, 20, 30]}],
     "planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]},
]


def seeds() -> List[harness.Seed]:
    from meteor_anim.motion.scene import closed_room
    out = [harness.Seed(f"small{i}.json", json.dumps(d, indent=1).encode()) for i, d in enumerate(SMALL)]
    out.append(harness.Seed("room.json", json.dumps(closed_room(crates=12), indent=1).encode()))
    return out


def _read(data: bytes) -> object:
    from meteor_anim.motion.scene import parse_scene
    from meteor_anim.motion.world import World, capsule_shape
    v, f = parse_scene(data, "fuzz.json")
    if not (abs(v) < 1e7).all():
        raise AssertionError("accepted scene has coordinates out of bounds")
    try:
        w = World(v, f, "fuzz.json")
    except ValueError as e:     # World.load turns this into FormatError; mirror it
        raise FormatError(str(e), "fuzz.json") from None
    w.distance(capsule_shape(8, 32), (0.0, 0.0, 16.0))
    return w


def check_scene(data: bytes, trace: bool = False) -> harness.Outcome:
    def bound(result: object) -> int:       # the input's bound plus the triangles it gives
        return harness.mem_bound(len(data)) + 2000 * getattr(result, "triangle_count", 0)
    return harness.judge("scene", _read, data, trace=trace, mem_limit=bound)[0]
