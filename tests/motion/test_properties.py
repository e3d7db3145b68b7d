"""Property tests of the controller: whatever the scene and the moves, the capsule never ends
inside geometry and never crosses a wall it could not have gone around."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from meteor_anim.motion import CharacterController, World
from meteor_anim.motion import constants as K

coord = st.floats(-60, 60, allow_nan=False)
size = st.floats(0.5, 40, allow_nan=False)
box = st.tuples(coord, coord, st.floats(0, 30), size, size, size, st.floats(0, 90))
move = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.sampled_from([0.1, 3.0, 20.0, 500.0]))


def _scene(boxes) -> World:
    doc = {"planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]}],
           "boxes": [{"center": [x, y, z], "size": [a, b, c], "rotation": [0, 0, r]} for x, y, z, a, b, c, r in boxes]}
    return World.from_scene(doc)


@settings(max_examples=40, deadline=None)
@given(st.lists(box, min_size=1, max_size=6), st.lists(move, min_size=1, max_size=25))
def test_never_ends_inside_geometry(boxes, moves) -> None:
    w = _scene(boxes)
    c = CharacterController(w, (0.0, 0.0, 40.0))
    c.move((0, 0, 0))                          # pushed out if it started inside
    for dx, dy, dz, scale in moves:
        c.move((dx * scale, dy * scale, dz * scale))
        assert c.distance() >= -1e-6
        assert np.isfinite(c.position).all()


@settings(max_examples=40, deadline=None)
@given(st.floats(0.2, 5.0), st.floats(20, 5000), st.floats(-60, 60))
def test_a_wall_across_the_whole_world_is_never_crossed(thickness, speed, angle) -> None:
    w = World.from_scene({"planes": [{"point": [0, 0, 0], "normal": [0, 0, 1]}],
                          "boxes": [{"min": [30, -1e5, -10], "max": [30 + thickness, 1e5, 1e3]}]})
    c = CharacterController(w, (0.0, 0.0, 0.0))
    a = np.radians(angle)
    for _ in range(5):
        c.move((speed * np.cos(a), speed * np.sin(a), -3.0))
    assert c.position[0] + K.RADIUS <= 30.0 + 1e-9
