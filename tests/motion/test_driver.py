"""Root motion through the controller, facing snap, target warping, and simulate with a
world, on the generated sample character (its walk moves d_base at a constant 60 units/s)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from meteor_anim.motion import World
from meteor_anim.motion import constants as K
from meteor_anim.motion.driver import WorldMover
from meteor_anim.motion.simulate import simulate, to_csv
from meteor_anim.play import Crowd
from meteor_anim.play.script import parse_script
from meteor_anim.synthetic import WALK_SPEED

from .helpers import world

WALK, LUNGE = 140, 295          # the sample's walk (d_base at 60 u/s along the front) and lunging swing


def _crowd(ch, w: World, facing_deg: float = 0.0, **mover):
    m = WorldMover(w, 1, **mover)
    cr = Crowd(ch, 1, mover=m, root="smooth")     # the synthetic walk travels by d_base: loop-safe wrap
    cr.set_facing(facing_deg)
    m.bind(cr)
    return cr, m


def _run(cr, seconds: float, hz: float = 30.0):
    return [cr.update(1 / hz) for _ in range(int(round(seconds * hz)))]


@pytest.mark.parametrize("angle", [0, 20, 40, 60, 80])
def test_synthetic_walk_into_wall_stops_touching_and_slides(sample_character, angle: float) -> None:
    # front is native -Y; the wall's face is 50 units ahead of the capsule (radius 8)
    w = world({"min": [-5000, -78, 0], "max": [5000, -58, 200]})
    cr, m = _crowd(sample_character, w, facing_deg=angle)
    cr.play(WALK, blend=0)
    _run(cr, 50.0 / (WALK_SPEED * math.cos(math.radians(angle))) + 0.5)   # long enough to reach it
    x0 = cr.position[0, 0]
    _run(cr, 1.0)
    gap = (cr.position[0, 1] - K.RADIUS) - (-58.0)
    assert 0.0 <= gap < 0.05
    assert cr.touching_wall[0]
    assert m.contact_normal(0) == pytest.approx([0, 1, 0], abs=1e-6)
    # oblique: the walk's part along the wall goes on (facing angle a turns -Y toward +x)
    assert cr.position[0, 0] - x0 == pytest.approx(WALK_SPEED * math.sin(math.radians(angle)), abs=0.5)


def test_lunge_against_a_wall_ends_pressed_against_it(sample_character) -> None:
    # the swing lunges 24 units; a wall 10 units ahead of the capsule stops it there
    w = world({"min": [-500, -40, 0], "max": [500, -18, 100]})
    cr, _ = _crowd(sample_character, w)
    cr.play(LUNGE, blend=0)
    _run(cr, 1.5)
    assert cr.position[0, 1] - K.RADIUS == pytest.approx(-18.0, abs=0.05)
    assert cr.position[0, 1] - K.RADIUS >= -18.0


def test_lunge_goes_its_full_length_in_the_open(sample_character) -> None:
    cr, _ = _crowd(sample_character, world())
    cr.play(LUNGE, blend=0)
    _run(cr, 1.5)
    assert cr.position[0, 1] == pytest.approx(-24.0, abs=0.05)


@pytest.mark.parametrize("side", [30.0, -30.0])
def test_target_warping_ends_at_a_target_off_the_line(sample_character, side: float) -> None:
    """A target 30 units to the side of the lunge's straight line (which ends at y = -24):
    the warp turns and stretches the remaining root motion to end within 5 units of it."""
    target = np.array([side, -24.0, 0.0])
    cr, m = _crowd(sample_character, world(), snap=False)
    m.set_target(0, target)
    cr.play(LUNGE, blend=0)
    _run(cr, 1.5)
    assert float(np.hypot(*(cr.position[0, :2] - target[:2]))) < 5.0
    # without the warp it ends on the straight line, 30 away
    cr2, _ = _crowd(sample_character, world(), snap=False, warp=False)
    cr2.set_facing(0)
    cr2.play(LUNGE, blend=0)
    _run(cr2, 1.5)
    assert float(np.hypot(*(cr2.position[0, :2] - target[:2]))) > 25.0


def test_warping_never_goes_through_a_wall(sample_character) -> None:
    target = np.array([30.0, -24.0, 0.0])
    w = world({"min": [12, -500, 0], "max": [13, 500, 100]})     # a thin wall between
    cr, m = _crowd(sample_character, w, snap=False)
    m.set_target(0, target)
    cr.play(LUNGE, blend=0)
    _run(cr, 1.5)
    assert cr.position[0, 0] + K.RADIUS <= 12.0
    assert m.bodies[0].controller.distance() >= 0.0


def test_facing_snaps_to_the_target_when_a_pose_starts(sample_character) -> None:
    cr, m = _crowd(sample_character, world())
    m.set_target(0, (100.0, 0.0, 0.0))             # due +x: facing 90 degrees
    _run(cr, 0.2)
    assert cr.facing_deg[0] == pytest.approx(0.0)   # no pose change yet: no snap
    cr.play(LUNGE, blend=0)
    _run(cr, 0.1)
    assert cr.facing_deg[0] == pytest.approx(90.0, abs=1e-6)
    m.set_target(0, None)
    cr.play(WALK, blend=0)
    _run(cr, 0.1)
    assert cr.facing_deg[0] == pytest.approx(90.0, abs=1e-6)


def test_facing_snaps_when_the_same_pose_starts_again(sample_character) -> None:
    """The remake's ChangeAction faces the target on every start, a replayed attack too."""
    cr, m = _crowd(sample_character, world(), warp=False)
    cr.play(LUNGE, blend=0)
    _run(cr, 0.1)
    assert cr.facing_deg[0] == pytest.approx(0.0)
    m.set_target(0, (100.0, 0.0, 0.0))             # locked while the swing plays: no turn yet
    _run(cr, 0.1)
    assert cr.facing_deg[0] == pytest.approx(0.0)
    cr.play(LUNGE, blend=0)                        # the same swing again
    _run(cr, 0.1)
    x, y = cr.position[0, :2]
    assert cr.facing_deg[0] == pytest.approx(math.degrees(math.atan2(100.0 - x, y)), abs=1e-6)
    assert cr.facing_deg[0] > 80.0


def _script(commands, duration=2.5, dt=1 / 30):
    return parse_script(json.dumps({"dt": dt, "duration": duration, "commands": commands}))


@pytest.mark.parametrize("dt", [1 / 10, 1 / 30, 1 / 120])
def test_simulate_jump_peaks_at_68_and_lands(sample_character, dt: float) -> None:
    out = simulate(sample_character, _script([{"t": 0.0, "play": 0}, {"t": 0.5, "jump": 368.8}], dt=dt))
    z = [t["position"][2] for t in out["ticks"]]
    assert max(z) == pytest.approx(68.0, abs=0.5)
    assert out["ticks"][-1]["on_ground"] and z[-1] < 0.05
    assert all("contact_normal" in t for t in out["ticks"])
    air = [t for t in out["ticks"] if t["position"][2] > 10]
    assert air and all(not t["on_ground"] and t["contact_normal"] is None for t in air)


def test_simulate_in_a_world_reports_walls_and_is_deterministic(sample_character, tmp_path) -> None:
    p = tmp_path / "w.json"
    p.write_text(json.dumps({"boxes": [{"min": [-200, -200, -10], "max": [200, 200, 0]},
                                       {"min": [-200, -100, 0], "max": [200, -90, 100]}]}))
    w = World.load(p)
    s = _script([{"t": 0, "play": WALK}, {"t": 1.9, "target": [30, -60, 0]}, {"t": 2.0, "play": LUNGE},
                 {"t": 2.4, "target": None}], duration=3.0)
    a, b = simulate(sample_character, s, w), simulate(sample_character, s, World.load(p))
    assert a == b
    walls = [t for t in a["ticks"] if t["touching_wall"]]
    assert walls and all(t["contact_normal"] == pytest.approx([0, 1, 0], abs=1e-6) for t in walls)
    assert min(t["position"][1] for t in a["ticks"]) >= -90 + K.RADIUS - 1e-6
    csv = to_csv(a).splitlines()
    assert csv[0].startswith("t,x,y,z") and len(csv) == 1 + len(a["ticks"])


def test_jump_and_target_need_character_motion(sample_character) -> None:
    from meteor_anim.errors import MeteorError
    from meteor_anim.play.simulate import simulate as play_simulate
    with pytest.raises(MeteorError, match="jump"):
        play_simulate(sample_character, _script([{"t": 0, "jump": 300}]))


def test_running_keeps_facing_a_far_target(sample_character) -> None:
    cr, m = _crowd(sample_character, world())
    cr.play(144, blend=0)                           # the sample's run (d_base 180 u/s)
    _run(cr, 0.2)
    m.set_target(0, (300.0, 0.0, 0.0))
    _run(cr, 0.5)
    x, y = cr.position[0, :2]
    bearing = math.degrees(math.atan2(300.0 - x, -(0.0 - y)))      # facing 0 looks along -Y
    assert cr.facing_deg[0] == pytest.approx(bearing, abs=2.0)    # kept facing it while running
    assert x > 40.0


def test_a_wall_run_plays_the_climb_pose_then_falls(sample_character) -> None:
    """Run at a wall and jump forward in 151 (the game's jump pose): touching it while rising
    starts pose 161 on the player (the sample has it); sinking on the wall ends it with the
    fall pose."""
    # the jump starts 36 units along; the wall's face is 36 further (0.2 s of the jump, rising)
    w = world({"min": [-500, -140, 0], "max": [500, -80, 600]})
    cr, m = _crowd(sample_character, w)
    cr.play(144, blend=0)                          # run: d_base 180 u/s forward (-Y)
    _run(cr, 0.2)
    cr.play(151, blend=0)                          # 151 has no root motion: the jump's 180 carries it
    m.jump(0, 368.8, "forward")
    poses = []
    for _ in range(90):
        cr.update(1 / 30)
        poses.append(int(cr.pose_ids[0]))
    assert K.POSE_CLIMB_UP in poses
    first = poses.index(K.POSE_CLIMB_UP)
    last = len(poses) - 1 - poses[::-1].index(K.POSE_CLIMB_UP)
    assert last > first and poses[last + 1] != K.POSE_CLIMB_UP and m.bodies[0].climb_pose is None


@pytest.mark.parametrize("hz", [120, 30])
def test_a_jump_pressed_against_a_wall_is_not_stopped_by_it(sample_character, hz: float) -> None:
    """Walk (pose 140) into a wall until pressed against it, then jump: rising along the wall
    it touches (contact normals like (0, 1, -3e-5)) is a wall, not a ceiling, so the wall run
    it starts (in jump 151) climbs well past a plain jump's 68 (a false ceiling stopped it at z = 76)."""
    w = world({"min": [-5000, -78, 0], "max": [5000, -58, 200]})
    cr, m = _crowd(sample_character, w)
    cr.play(WALK, blend=0)
    _run(cr, 50.0 / WALK_SPEED + 0.5, hz)
    assert cr.touching_wall[0]
    cr.play(151, blend=0)
    m.jump(0, 368.8, "forward")
    ticks = []
    for _ in range(int(1.5 * hz)):
        cr.update(1 / hz)
        ticks.append(m.last[0])
    rising = [t for t in ticks if t.velocity[2] > 0]
    assert rising and not any(t.flags & 2 for t in rising)          # never "above"
    assert K.POSE_CLIMB_UP in {t.climb_pose for t in ticks}
    assert max(t.position[2] for t in ticks) > 100.0


def test_the_real_run_moves_by_the_stick_as_the_game_does(data_dir) -> None:
    """The game's run (P0 pose 144) does not move d_base: held forward, the stick carries it at
    135 units/s through the world (a wall stops it); let go, it slides to a stop; the crowd's
    velocity is the stick's speed; WorldMover checks the stick."""
    from meteor_anim.model import load_character
    ch = load_character(data_dir, 0, with_mesh=False)
    w = world({"min": [-500, -240, 0], "max": [500, -200, 200]})   # a wall 200 ahead (front: -Y)
    out = simulate(ch, _script([{"t": 0, "play": 144, "blend": 0}, {"t": 0, "move": "forward"},
                                {"t": 1.0, "move": None}, {"t": 1.5, "face_deg": 180},
                                {"t": 1.5, "move": "forward"}], duration=3.0), w)
    ticks = out["ticks"]
    still = simulate(ch, _script([{"t": 0, "play": 144, "blend": 0}], duration=1.0), w)["ticks"]
    assert max(abs(t["position"][1]) for t in still) < 1e-6          # its frames do not move it
    t1 = next(t for t in ticks if abs(t["t"] - 0.5) < 1e-9)
    assert t1["velocity"][1] == pytest.approx(-135.0) and t1["position"][1] == pytest.approx(-135.0 * (0.5 - 1 / 30))
    t2 = next(t for t in ticks if abs(t["t"] - 1.4) < 1e-9)
    assert t2["velocity"][1] == 0.0                                   # slid to a stop after letting go
    assert not any(t["touching_wall"] for t in ticks if t["t"] < 1.5)
    back = next(t for t in ticks if abs(t["t"] - 3.0) < 1e-9)
    assert back["position"][1] > t2["position"][1] + 150              # turned round, ran the other way
    near = simulate(ch, _script([{"t": 0, "play": 144, "blend": 0}, {"t": 0, "move": "forward"}], duration=2.5), w)
    ys = [t["position"][1] for t in near["ticks"]]
    assert min(ys) == pytest.approx(-200.0 + K.RADIUS, abs=0.05)      # stopped at the wall, not through it
    m = WorldMover(world(), 1)
    with pytest.raises(ValueError, match="move must be one of"):
        m.set_move(0, "up")
    with pytest.raises(ValueError, match="move speed"):
        m.set_move(0, "forward", -5.0)
