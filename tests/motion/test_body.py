"""Body: exact gravity and jumps, friction, wall runs, determinism, a random soak."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.motion import Body, World
from meteor_anim.motion import constants as K
from meteor_anim.motion.body import climb_span, friction_step, vertical_step
from meteor_anim.motion.scene import closed_room

from .helpers import world, walk

finite = st.floats(-600, 600, allow_nan=False)


def _fine(v0: float, dt: float, accel: float, lo: float, hi: float, n: int = 20000):
    """Reference: many tiny clamped steps (midpoint displacement)."""
    h = dt / n
    v, z = min(max(v0, lo), hi), 0.0
    for _ in range(n):
        v1 = min(max(v + accel * h, lo), hi)
        z += (v + v1) * 0.5 * h
        v = v1
    return z, v


@settings(max_examples=60, deadline=None)
@given(finite, st.floats(1e-3, 0.5), st.sampled_from([-K.GRAVITY, K.CLIMB_BOOST - K.GRAVITY, 300.0, 0.0]))
def test_vertical_step_is_exact(v0: float, dt: float, accel: float) -> None:
    z, v = vertical_step(v0, dt, accel, -K.SPEED_MAX, K.CLIMB_SPEED_MAX)
    zr, vr = _fine(v0, dt, accel, -K.SPEED_MAX, K.CLIMB_SPEED_MAX)
    assert v == pytest.approx(vr, abs=1e-6)
    assert z == pytest.approx(zr, abs=1e-3 + 1e-4 * abs(zr))


@settings(max_examples=60, deadline=None)
@given(finite, st.floats(1e-3, 0.5))
def test_vertical_step_composes(v0: float, dt: float) -> None:
    """Two half ticks equal one tick: the result does not depend on the tick."""
    z1, v1 = vertical_step(v0, dt, -K.GRAVITY, -K.SPEED_MAX, K.SPEED_MAX)
    za, va = vertical_step(v0, dt / 2, -K.GRAVITY, -K.SPEED_MAX, K.SPEED_MAX)
    zb, vb = vertical_step(va, dt / 2, -K.GRAVITY, -K.SPEED_MAX, K.SPEED_MAX)
    assert za + zb == pytest.approx(z1, abs=1e-9)
    assert vb == pytest.approx(v1, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(finite, st.floats(1e-3, 0.5), st.floats(0, 3000))
def test_friction_step_composes_and_never_reverses(v0: float, dt: float, decel: float) -> None:
    d1, v1 = friction_step(v0, dt, decel)
    da, va = friction_step(v0, dt / 2, decel)
    db, vb = friction_step(va, dt / 2, decel)
    assert da + db == pytest.approx(d1, abs=1e-9)
    assert vb == pytest.approx(v1, abs=1e-9)
    assert v1 * v0 >= 0 and abs(v1) <= abs(v0)


@pytest.mark.parametrize("hz", [10, 20, 30, 60, 120])
def test_jump_apex_is_68_at_every_frame_rate(hz: int) -> None:
    b = Body.at(world())
    b.step(1 / hz)
    b.jump(368.8)
    ticks = walk(b, (0, 0, 0), 1.5, hz)
    top = max(t.position[2] for t in ticks)
    assert top == pytest.approx(68.0, abs=0.5)
    assert ticks[-1].on_ground and ticks[-1].position[2] < 0.05


def test_game_step_would_overshoot_and_ours_does_not() -> None:
    """The game's move-then-gravity at 30 ticks/s reaches ~74; the exact step stays at 68."""
    v, z, top = K.JUMP_SPEED, 0.0, 0.0
    for _ in range(30):
        z += v / 30
        v -= K.GRAVITY / 30
        top = max(top, z)
    assert top > 73.0
    assert K.JUMP_SPEED == pytest.approx(368.8, abs=0.05)


def test_friction_stops_a_slide_on_the_ground() -> None:
    b = Body.at(world())
    b.step(1 / 30)
    b.velocity[0] = 300.0
    ticks = walk(b, (0, 0, 0), 0.5, 30)
    # 300 u/s at 3000 u/s^2: stops after 0.1 s and 15 units
    assert ticks[-1].velocity[0] == 0.0
    assert b.position[0] == pytest.approx(15.0, abs=1e-6)


def _wall_run(hz: float = 30):
    # a wall in front (the front is native -Y)
    b = Body.at(world({"min": [-300, -80, 0], "max": [300, -40, 600]}))
    b.step(1 / hz)
    b.jump()
    b.velocity[1] = -K.JUMP_FORWARD
    return b, walk(b, (0, 0, 0), 3.0, hz)


def test_wall_run_rises_then_falls_off() -> None:
    b, ticks = _wall_run()
    poses = [t.climb_pose for t in ticks]
    first = next(i for i, p in enumerate(poses) if p is not None)
    assert poses[first] == K.POSE_CLIMB_UP                     # facing the wall: the middle ray
    last = max(i for i, p in enumerate(poses) if p is not None)
    climb = ticks[first:last + 1]
    assert all(t.touching_wall for t in climb)
    assert all(t.velocity[2] <= K.CLIMB_SPEED_MAX + 1e-9 for t in climb[1:])
    top = max(t.position[2] for t in climb)
    assert top > 100.0                                          # higher than a plain jump's 68
    assert ticks[last + 1].position[2] < top                    # it fell off, sinking
    assert (last - first) / 30 < K.CLIMB_BOOST_TIME + K.CLIMB_FALL_TIME + 0.5
    assert ticks[-1].on_ground and ticks[-1].climb_pose is None  # back on the floor, not on the wall


def _run_apex_and_end(yaw_deg: float, hz: int):
    """A jump toward the wall at ``yaw_deg`` from it: (pose, apex, time the run ended).  The
    apex between ticks is found exactly in free flight (``z + vz^2 / 2g``); on the wall the
    net deceleration is only 200, so a tick's sample is within 0.25 of it even at 10 Hz."""
    b = Body.at(world({"min": [-300, -80, 0], "max": [300, -40, 600]}), yaw=math.radians(yaw_deg))
    b.step(1 / hz)
    b.jump()
    b.velocity[1] = -K.JUMP_FORWARD
    ticks = walk(b, (0, 0, 0), 4.0, hz)
    pose = next(t.climb_pose for t in ticks if t.climb_pose is not None)
    apex = max(t.position[2] + (0.0 if t.climb_pose is not None else max(t.velocity[2], 0.0) ** 2
                                / (2 * K.GRAVITY)) for t in ticks)
    last = max(i for i, t in enumerate(ticks) if t.climb_pose is not None)
    return pose, apex, (last + 1) / hz


@pytest.mark.parametrize("yaw, pose", [(0.0, K.POSE_CLIMB_UP), (30.0, K.POSE_CLIMB_LEFT),
                                       (45.0, K.POSE_CLIMB_LEFT), (-45.0, K.POSE_CLIMB_RIGHT),
                                       (60.0, K.POSE_CLIMB_LEFT)])
def test_wall_run_does_not_depend_on_the_tick(yaw: float, pose: int) -> None:
    """The climb (800 boost against 1000 gravity, upward cap 180, each horizontal axis +-180,
    the start, leaving the wall and falling off all inside a tick) is integrated exactly:
    the same run at 120, 60, 30 and 10 ticks/s peaks within 0.5 and ends within one tick."""
    ref_pose, ref_apex, ref_end = _run_apex_and_end(yaw, 120)
    assert ref_pose == pose and ref_apex > 90.0                 # well above a plain jump's 68
    for hz in (60, 30, 10):
        p, apex, end = _run_apex_and_end(yaw, hz)
        assert p == pose
        assert apex == pytest.approx(ref_apex, abs=0.5), hz
        assert abs(end - ref_end) <= 1.0 / hz + 1e-9, hz


@settings(max_examples=40, deadline=None)
@given(st.floats(-180, 180), st.floats(-180, 180), st.floats(-200, 180), st.floats(0.0, 2.5),
       st.floats(0.0, 0.6), st.floats(1e-3, 0.3), st.floats(0.0, 2 * math.pi))
def test_climb_span_composes(vx: float, vy: float, vz: float, ct: float, ft: float, dt: float,
                             a: float) -> None:
    """Two half spans equal one span (when the run does not end inside): no tick dependence."""
    push = (1250.0 * math.cos(a), 1250.0 * math.sin(a))
    one = climb_span((vx, vy, vz), dt, push, ct, ft, None)
    h1 = climb_span((vx, vy, vz), dt / 2, push, ct, ft, None)
    if one.ended or h1.ended:
        return
    h2 = climb_span(h1.velocity, dt / 2, push, h1.climb_time, h1.fall_time, None)
    if h2.ended:
        return
    assert np.allclose(h1.motion + h2.motion, one.motion, atol=1e-7)
    assert np.allclose(h2.velocity, one.velocity, atol=1e-7)
    assert h2.fall_time == pytest.approx(one.fall_time, abs=1e-9)
    assert abs(one.velocity[0]) <= K.CLIMB_SPEED_MAX + 1e-9 and abs(one.velocity[1]) <= K.CLIMB_SPEED_MAX + 1e-9


def test_wall_run_pose_follows_the_rays() -> None:
    w = world({"min": [-300, -80, 0], "max": [300, -40, 600]})
    for yaw, pose in ((math.radians(40), K.POSE_CLIMB_LEFT), (math.radians(-40), K.POSE_CLIMB_RIGHT)):
        b = Body.at(w, yaw=yaw)
        b.step(1 / 30)
        b.jump()
        b.velocity[1] = -K.JUMP_FORWARD
        poses = [t.climb_pose for t in walk(b, (0, 0, 0), 1.0, 30)]
        assert pose in poses


def test_no_wall_run_without_the_stick_or_too_slow() -> None:
    b = Body.at(world({"min": [-300, -80, 0], "max": [300, -40, 600]}))
    b.step(1 / 30)
    b.jump()
    b.velocity[1] = -K.JUMP_FORWARD
    assert all(t.climb_pose is None for t in walk(b, (0, 0, 0), 1.5, 30, stick=False))


def test_same_script_same_trajectory() -> None:
    def run():
        _, ticks = _wall_run(60)
        return np.array([t.position for t in ticks])
    assert np.array_equal(run(), run())


def test_random_soak_in_closed_room() -> None:
    """10,000 ticks of random commands and random dt in [1/120, 1/10]: never out of the room,
    never inside geometry."""
    room = closed_room(size=300, height=150, crates=20, seed=3)
    w = World.from_scene(room)
    rng = np.random.default_rng(7)
    b = Body.at(w, (0, 0, 0))
    inside = escaped = 0
    for i in range(10_000):
        dt = float(rng.uniform(1 / 120, 1 / 10))
        speed = float(rng.choice([0.0, 145.0, 600.0, 3000.0]))
        a = float(rng.uniform(0, 2 * math.pi))
        rm = np.array([math.cos(a), math.sin(a), rng.uniform(-0.5, 0.5)]) * speed * dt
        jump = 368.8 if rng.random() < 0.02 else None
        if rng.random() < 0.05:
            b.yaw = float(rng.uniform(-math.pi, math.pi))
        if rng.random() < 0.01:
            b.velocity[:2] = rng.uniform(-500, 500, 2)
        r = b.step(dt, rm, jump=jump, stick=bool(rng.random() < 0.8))
        p = r.position
        if not (-150 < p[0] < 150 and -150 < p[1] < 150 and 0 <= p[2] and p[2] + K.HEIGHT <= 150):
            escaped += 1
        if b.controller.distance() < -1e-6:
            inside += 1
    assert (escaped, inside) == (0, 0)


@pytest.mark.parametrize("direction, speed, along", [("forward", K.JUMP_FORWARD, (1.0, 0.0)),
                                                     ("back", K.JUMP_OTHER, (-1.0, 0.0)),
                                                     ("left", K.JUMP_OTHER, (0.0, 1.0)),
                                                     ("right", K.JUMP_OTHER, (0.0, -1.0))])
def test_jump_direction_sets_the_games_horizontal_speed(direction: str, speed: float, along) -> None:
    """180 forward, 100 in the other directions, relative to the facing; the apex stays 68."""
    yaw = math.radians(30)
    b = Body.at(world(), yaw=yaw)
    b.step(1 / 30)
    ticks = [b.step(1 / 30, jump=K.JUMP_SPEED, direction=direction)] + walk(b, (0, 0, 0), 0.6, 30)
    front = np.array([math.sin(yaw), -math.cos(yaw)])
    left = np.array([-front[1], front[0]])
    want = speed * (along[0] * front + along[1] * left)
    assert np.allclose(ticks[0].velocity[:2], want, atol=1e-9)
    top = max(ticks, key=lambda t: t.position[2])
    assert top.position[2] == pytest.approx(68.0, abs=0.5)
    flown = ticks[-1].position[:2] - ticks[0].position[:2] + want / 30   # the whole flight, no friction
    assert ticks[-1].position[2] > 5.0                                   # still in the air
    assert np.linalg.norm(flown) == pytest.approx(speed * len(ticks) / 30, rel=1e-6)
    with pytest.raises(ValueError, match="direction must be one of"):
        b.jump(368.8, "up")


def test_wall_kick_pushes_off_the_wall_and_up() -> None:
    """Facing the wall on a wall run (161) the kick is 100 back off it and 100 up (MU ~1415,
    1470; tests/motion/test_rules.py has the others): a new jump that peaks 100^2 / 2000 = 5
    above the kick; off a wall, in a jump far from walls, it does nothing."""
    free = Body.at(world())
    free.step(1 / 30)
    assert free.wall_kick() is False and free.velocity[2] == -K.GROUND_HOLD
    b = Body.at(world({"min": [-300, -80, 0], "max": [300, -40, 600]}))
    b.step(1 / 30)
    b.jump()
    b.velocity[1] = -K.JUMP_FORWARD
    while not b.climbing:
        b.step(1 / 30)
    walk(b, (0, 0, 0), 0.2, 30)
    assert b.climbing
    z0, y0 = float(b.position[2]), float(b.position[1])
    assert b.wall_kick() is True and not b.climbing
    assert np.allclose(b.velocity, (0.0, K.WALL_KICK_SIDE, K.JUMP2_VELOCITY), atol=1e-9)   # wall at y = -40
    first = b.step(1 / 30)
    assert first.climb_pose is None and not first.touching_wall
    assert first.velocity[1] > 0.6 * K.WALL_KICK_SIDE    # minus the first tick's 0.3 wall friction
    ticks = [first] + walk(b, (0, 0, 0), 0.8, 30)
    top = max(t.position[2] + max(t.velocity[2], 0.0) ** 2 / (2 * K.GRAVITY) for t in ticks)
    assert top - z0 == pytest.approx(K.JUMP2_VELOCITY ** 2 / (2 * K.GRAVITY), abs=0.5)
    assert ticks[-1].position[1] > y0 + 20.0


_R5 = math.sqrt(1.25)


@pytest.mark.parametrize("move, fwd, side", [("forward", 135.0, 0.0), ("back", -45.0, 0.0), ("left", 0.0, -45.0),
                                             ("right", 0.0, 45.0), ((0.5, 1.0), 135.0 / _R5, 22.5 / _R5),
                                             ((-1.0, -1.0), -45.0 / math.sqrt(2), -45.0 / math.sqrt(2)),
                                             ((0.0, 0.5), 135.0, 0.0)])
def test_the_stick_moves_at_the_games_ground_speed(move, fwd: float, side: float) -> None:
    """MeteorController on the ground: the stick normalised (MC ~1781), then 0.135 x MoveSpeed
    forward, 0.045 x back and sideways (135 and 45 at 1000), relative to the facing; each tick moves by speed x dt, then
    friction takes one step (3000 x dt) off the speed; let go, it slides to a stop."""
    yaw = math.radians(30)
    dt = 1 / 30
    b = Body.at(world(), yaw=yaw)
    b.step(dt)                                              # on the ground
    front = np.array([math.sin(yaw), -math.cos(yaw)])
    right = np.array([front[1], -front[0]])
    want = fwd * front + side * right
    p0 = b.position[:2].copy()
    z0 = float(b.position[2])                               # resting on the floor (skin width above it)
    for i in range(10):
        r = b.step(dt, move=move)
        assert np.allclose(r.position[:2] - p0, want * dt * (i + 1), atol=1e-9)
        for axis in range(2):   # one friction step toward 0 per axis, not past it
            v = want[axis]
            assert r.velocity[axis] == pytest.approx(math.copysign(max(0.0, abs(v) - K.FRICTION * dt), v), abs=1e-9)
        assert r.on_ground and r.position[2] == pytest.approx(z0, abs=1e-9)
    stop = b.position[:2].copy()
    ticks = walk(b, (0, 0, 0), 0.3, 30)                     # stick released
    assert np.allclose(ticks[-1].velocity[:2], 0.0)
    assert np.linalg.norm(b.position[:2] - stop) < np.linalg.norm(want) * dt


def test_the_stick_scales_with_the_move_speed_does_nothing_in_the_air_and_stops_at_walls() -> None:
    dt = 1 / 30
    b = Body.at(world())
    b.step(dt)
    y0 = b.position[1]
    b.step(dt, move="forward", move_speed=2000.0)
    assert b.position[1] - y0 == pytest.approx(-270.0 * dt)
    air = Body.at(world(), position=(0.0, 0.0, 100.0))
    air.step(dt)
    r = air.step(dt, move="forward")
    assert not r.on_ground and r.velocity[0] == 0.0 and r.velocity[1] == 0.0
    walled = Body.at(world({"min": [-300, -80, 0], "max": [300, -40, 600]}))   # front is -Y
    walled.step(dt)
    ys = [walled.step(dt, move="forward").position[1] for _ in range(40)]
    assert ys[-1] == pytest.approx(-40.0 + K.RADIUS, abs=0.05) and ys[-1] == ys[-2]   # pressed, not through
    for bad, msg in (("up", "move must be one of"), ((2.0, 0.0), r"components must be in \[-1, 1\]"),
                     ((0.0, 1.0, 0.0), "move must be one of"), ((float("nan"), 0.0), "components must be in")):
        with pytest.raises(ValueError, match=msg):
            b.step(dt, move=bad)
    with pytest.raises(ValueError, match="move speed must be in"):
        b.step(dt, move="forward", move_speed=float("nan"))


def test_the_stick_steers_a_standing_jump_once() -> None:
    """MeteorController in the air: a jump with no horizontal speed, not yet stopped by a
    wall, is given 0.035 x MoveSpeed (35 units/s) toward the stick, once (then it has speed);
    a jump that already moves, or one that touched a wall, is not steered."""
    dt = 1 / 30
    b = Body.at(world(), yaw=0.0)
    b.step(dt)
    b.step(dt, jump=K.JUMP_SPEED)
    b.step(dt)
    r = b.step(dt, move="left")
    assert np.allclose(r.velocity[:2], [35.0, 0.0])          # left of a character facing -Y is +X
    r = b.step(dt, move="forward")
    assert np.allclose(r.velocity[:2], [35.0, 0.0])          # once: it moves now, so no second steer
    moving = Body.at(world())
    moving.step(dt)
    moving.step(dt, jump=K.JUMP_SPEED, direction="back")
    r = moving.step(dt, move="forward")
    assert np.allclose(r.velocity[:2], [0.0, K.JUMP_OTHER])   # a directed jump keeps its own speed
    walled = Body.at(world({"min": [-300, -40, 0], "max": [300, -9.0, 600]}))   # a wall 1 unit ahead
    walled.step(dt)
    walled.step(dt, root_motion=(0.0, -5.0, 0.0))
    walled.step(dt, root_motion=(0.0, -5.0, 0.0), jump=K.JUMP_SPEED, stick=False)   # up, pressed against it
    walled.velocity[:2] = 0.0
    assert not walled.can_adjust
    r = walled.step(dt, move="back", stick=False)
    assert np.allclose(r.velocity[:2], 0.0)
