"""CharacterController: walls, falls, steps, slopes, no tunnelling (the issue's tests)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from meteor_anim.motion import Body, CharacterController, CollisionFlags, World
from meteor_anim.motion import constants as K

from .helpers import world, walk

WALK = 145.0     # the game's forward walk/run speed, units/s


def _wall_world(x: float = 58.0, thick: float = 10.0) -> World:
    # the capsule (radius 8) starts at x=0: its surface is 50 units from the wall
    return world({"min": [x, -5000, 0], "max": [x + thick, 5000, 200]})


@pytest.mark.parametrize("angle", [0, 10, 20, 30, 40, 50, 60, 70, 80])
@pytest.mark.parametrize("hz", [30, 60])
def test_walk_into_wall_stops_touching_and_slides(angle: float, hz: float) -> None:
    b = Body.at(_wall_world())
    a = math.radians(angle)
    v = WALK * np.array([math.cos(a), math.sin(a), 0.0])
    ticks = walk(b, v, 3.0, hz)
    gap = 58.0 - (b.position[0] + K.RADIUS)
    assert 0.0 <= gap < 0.05
    assert b.controller.distance() >= 0.0
    assert ticks[-1].touching_wall
    n = ticks[-1].contact_normal
    assert n is not None and n[0] == pytest.approx(-1.0, abs=1e-6)
    if angle > 0:      # sliding: the tangential part of the walk goes on, undiminished
        y0 = ticks[-hz - 1].position[1]       # one second before the end
        assert b.position[1] - y0 == pytest.approx(WALK * math.sin(a), rel=0.02)
    else:
        assert abs(b.position[1]) < 1e-6


def test_fall_from_100_lands_and_stays() -> None:
    w = world()
    for hz in (10, 30, 120):
        b = Body.at(w, (0, 0, 100))
        ticks = walk(b, (0, 0, 0), 2.0, hz)
        z = [t.position[2] for t in ticks]
        assert 0.0 <= z[-1] < 0.05
        assert ticks[-1].on_ground
        landed = next(i for i, t in enumerate(ticks) if t.position[2] < 0.05)
        assert max(z[landed:]) < 0.05       # stays
        assert min(z) >= 0.0


def test_fall_speed_is_capped() -> None:
    b = Body.at(world(), (0, 0, 3000))
    for _ in range(60):
        b.step(1 / 30)
    assert b.velocity[2] == pytest.approx(-K.SPEED_MAX)


@pytest.mark.parametrize("hz", [30, 120])
def test_step_of_6_is_climbed_10_is_not(hz: float) -> None:
    for height, climbs in ((6.0, True), (10.0, False)):
        b = Body.at(world({"min": [30, -100, 0], "max": [200, 100, height]}))
        walk(b, (60, 0, 0), 1.5, hz)
        if climbs:
            assert b.position[2] == pytest.approx(height, abs=0.05)
            assert b.position[0] == pytest.approx(90.0, abs=0.5)
        else:
            assert b.position[2] < 0.05
            assert b.position[0] + K.RADIUS == pytest.approx(30.0, abs=0.05)


def _slope(deg: float) -> World:
    # a box rotated about Y: its top face rises along +x at `deg` from x = 20
    a = math.radians(deg)
    L, T = 400.0, 20.0
    cx = 20 + (L / 2) * math.cos(a) + (T / 2) * math.sin(a)
    cz = (L / 2) * math.sin(a) - (T / 2) * math.cos(a)
    return world({"center": [cx, 0, cz], "size": [L, 400, T], "rotation": [0, -deg, 0]})


def test_30_degree_slope_is_walked_up() -> None:
    b = Body.at(_slope(30))
    ticks = walk(b, (60, 0, 0), 3.0, 30)
    assert b.position[2] > 50.0                       # climbed
    assert ticks[-1].on_ground
    x_on_slope = b.position[0] - 20
    assert b.position[2] == pytest.approx(math.tan(math.radians(30)) * x_on_slope, abs=5.0)


def test_60_degree_slope_is_not_climbed_and_slides_down() -> None:
    w = _slope(60)
    b = Body.at(w)
    walk(b, (60, 0, 0), 3.0, 30)
    assert b.position[2] < 8.0                        # pressed against it, not up it
    # placed on the slope, it slides down to the floor
    b = Body.at(w, (60.0, 0.0, 80.0))
    z = [t.position[2] for t in walk(b, (0, 0, 0), 4.0, 30)]
    assert z[-1] < 1.0
    assert all(z[i + 1] <= z[i] + 1e-6 for i in range(len(z) - 1))
    assert b.controller.distance() >= 0.0


@pytest.mark.parametrize("speed,dt", [(600.0, 0.1), (5000.0, 0.1), (600.0, 1 / 120), (1e5, 0.5)])
def test_lunge_does_not_pass_thin_wall(speed: float, dt: float) -> None:
    w = world({"min": [40, -500, 0], "max": [41, 500, 100]})
    b = Body.at(w)
    walk(b, (speed, 0, 0), 1.0, 1 / dt)
    assert b.position[0] + K.RADIUS <= 40.0
    assert 40.0 - (b.position[0] + K.RADIUS) < 0.05
    assert b.controller.distance() >= 0.0


def test_single_huge_move_is_swept() -> None:
    w = world({"min": [40, -500, 0], "max": [41, 500, 100]})
    c = CharacterController(w, (0, 0, 0.01))
    r = c.move((10_000.0, 0, 0))
    assert r.sides and r.flags & CollisionFlags.SIDES
    assert r.motion[0] == pytest.approx(40 - 8 - 0.01, abs=1e-6)


def test_ceiling_stops_upward_speed() -> None:
    w = world({"min": [-100, -100, 50], "max": [100, 100, 60]})
    b = Body.at(w)
    b.step(1 / 30)
    b.jump()
    ticks = walk(b, (0, 0, 0), 0.5, 60)
    top = max(t.position[2] for t in ticks)
    assert top + K.HEIGHT <= 50.0 and top + K.HEIGHT > 49.9
    hit = next(t for t in ticks if t.flags & CollisionFlags.ABOVE)
    assert hit.velocity[2] == 0.0


def test_moves_report_flags_and_normals() -> None:
    w = _wall_world()
    c = CharacterController(w, (0, 0, 0.01))
    r = c.move((0, 0, -1))
    assert r.below and not r.sides and r.ground_normal is not None
    assert r.normals[0] == pytest.approx([0, 0, 1])
    r = c.move((100, 0, 0))
    assert r.sides and r.motion[0] < 50


def test_start_inside_geometry_is_pushed_out() -> None:
    w = world({"min": [-10, -10, 0], "max": [10, 10, 20]})
    c = CharacterController(w, (5, 0, 0.01))
    c.move((0, 0, 0))
    assert c.distance() >= -1e-9


def test_bad_arguments() -> None:
    w = world()
    with pytest.raises(ValueError, match="delta"):
        CharacterController(w).move((float("nan"), 0, 0))
    with pytest.raises(ValueError, match="height"):
        CharacterController(w, height=4)
    with pytest.raises(ValueError, match="dt"):
        Body.at(w).step(0.0)


def test_probe_volume_query_agrees_with_the_sphere_cast() -> None:
    """The yes/no probe (the capsule a falling sphere sweeps) says what the cast says."""
    from meteor_anim.motion.scene import closed_room
    w = World.from_scene(closed_room(size=200, crates=30, seed=2))
    rng = np.random.default_rng(4)
    c = CharacterController(w)
    checked = 0
    for _ in range(300):
        c.position = (float(rng.uniform(-90, 90)), float(rng.uniform(-90, 90)), float(rng.uniform(0, 70)))
        start = c.position + np.array([0.0, 0.0, K.PROBE_RISE])
        if w.distance(c._probe, start) <= 1e-6:
            continue              # the sphere starts inside something: a cast is undefined there
        d = c.probe_ground(20.0)
        for length in (K.PROBE_GROUND, K.PROBE_FLOATING):
            if d is not None and abs(d - length) < 1e-3:
                continue          # on the boundary either answer is right
            assert c.probe_within(length) == (d is not None and d <= length)
            checked += 1
    assert checked > 300


def test_distance_is_the_true_gap() -> None:
    """The distance the tests trust is measured, not assumed: the capsule 3.5 above the floor
    and 12 from a wall."""
    w = world({"min": [20, -100, 0], "max": [30, 100, 100]})
    c = CharacterController(w, (0, 0, 3.5))
    assert c.distance() == pytest.approx(3.5, abs=1e-6)
    c.position = (0, 0, 30.0)
    assert c.distance() == pytest.approx(12.0, abs=1e-6)
    c.position = (15, 0, 0.0)
    assert c.distance() < -2.9                      # 3 units into the wall (and touching the floor)


def test_flat_ground_shortcut_agrees_with_the_probe() -> None:
    """Where a move reports flat ground, the probe query says "within 4" too (the Body then
    skips it); random walks over crates and steps."""
    from meteor_anim.motion.scene import closed_room
    w = World.from_scene(closed_room(size=200, crates=40, seed=5))
    rng = np.random.default_rng(6)
    c = CharacterController(w, (0, 0, 0))
    flat = 0
    for _ in range(1500):
        a = rng.uniform(0, 2 * np.pi)
        r = c.move((5 * np.cos(a), 5 * np.sin(a), -3.3))
        if r.flat_ground:
            flat += 1
            assert c.probe_within(K.PROBE_GROUND)
    assert flat > 500


# --- nearly vertical walls: contact normals a hair off horizontal (as coal reports them, e.g.
# (0, 1, -2.7e-5)) are walls (SIDES), never a ceiling (ABOVE) nor ground (BELOW)

def _leaning_wall(yaw: float, nz: float) -> tuple:
    """A wall 50 units ahead along ``yaw`` whose face normal has z = ``nz`` (negative: it
    overhangs by a hair; positive: it leans back), and the unit direction toward it."""
    a = math.radians(yaw)
    d = np.array([math.cos(a), math.sin(a), 0.0])
    tilt = math.degrees(math.asin(nz))          # about Y: the -X face's normal gets z = sin(tilt)
    w = world({"center": (d * 63.0).tolist(), "size": [10, 4000, 600], "rotation": [0, tilt, yaw]})
    return w, d


@pytest.mark.parametrize("yaw", [0, 37, 90, 200])
@pytest.mark.parametrize("nz", [0.0, -2.7e-5, -1e-3])
@pytest.mark.parametrize("hz", [120, 30, 10])
def test_jump_pressed_against_a_wall_peaks_at_68(yaw: float, nz: float, hz: int) -> None:
    w, d = _leaning_wall(yaw, nz)
    b = Body.at(w)
    push = d * WALK
    walk(b, push, 0.6, hz, stick=False)             # 87 units of push: pressed against it
    n = b.step(1 / hz, push / hz, stick=False).contact_normal
    assert n is not None and n[2] == pytest.approx(nz, abs=2e-4)
    assert float(np.dot(n[:2], d[:2])) < -0.99
    b.jump(368.8)
    ticks = walk(b, push, 1.5, hz, stick=False)      # stick released: no wall run, a plain jump
    top = max(t.position[2] for t in ticks)
    assert top == pytest.approx(68.0, abs=0.5)
    # and the wall changes nothing: the same jump in the open, sampled at the same ticks
    b_open = Body.at(world())
    b_open.step(1 / hz)
    b_open.jump(368.8)
    assert top == pytest.approx(max(t.position[2] for t in walk(b_open, (0, 0, 0), 1.5, hz)), abs=0.02)
    rising = [t for t in ticks if t.velocity[2] > 0]
    assert rising and all(not t.flags & CollisionFlags.ABOVE for t in rising)
    assert all(t.touching_wall for t in ticks if t.position[2] > 1.0)
    assert ticks[-1].on_ground and ticks[-1].position[2] < 0.05
    assert b.controller.distance() >= 0.0


@pytest.mark.parametrize("nz", [0.0, -2.7e-5, 2.7e-5, -1e-3, 1e-3])
def test_moving_along_a_nearly_vertical_wall_is_sides(nz: float) -> None:
    w, d = _leaning_wall(0, nz)
    c = CharacterController(w, (49.98, 0, 40.0))     # 0.01 + a hair from the wall, in the air
    c.move((1.0, 0, 0))                              # pressed against it
    up = c.move((0, 0, 20.0))
    assert not up.above and not up.below
    assert up.sides == (nz < 0)                      # rising only meets an overhanging face
    assert up.motion[2] == pytest.approx(20.0, abs=0.05)
    down = c.move((0, 0, -20.0))
    assert not down.below and not down.above and not c.grounded
    assert down.sides == (nz > 0)                    # falling only meets a leaning-back face
    assert down.motion[2] == pytest.approx(-20.0, abs=0.05)
    assert c.distance() >= 0.0


@pytest.mark.parametrize("nz", [2.7e-5, 1e-3])
def test_fall_along_a_nearly_vertical_wall_is_not_grounded(nz: float) -> None:
    w, d = _leaning_wall(0, nz)
    b = Body.at(w, (49.0, 0, 100.0))
    ticks = walk(b, d * WALK, 1.0, 30, stick=False)
    air = [t for t in ticks if t.position[2] > 1.0]
    assert air and all(not t.on_ground and t.touching_wall for t in air[1:])
    # a free fall from 100 at the start's -100 units/s: 100 t + 500 t^2 = 100, t = 0.358 s
    # (held at -100 as if grounded it would take a whole second)
    landed = next(i for i, t in enumerate(ticks) if t.position[2] < 0.05)
    assert abs((landed + 1) / 30 - (math.sqrt(210_000.0) - 100.0) / 1000.0) < 1.5 / 30
