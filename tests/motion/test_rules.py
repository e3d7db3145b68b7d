"""The controller's rules 7-12 (issue 22) and the game integrator, each checked against the
remake's own arithmetic written out here (MU = MeteorUnit.cs, MC = MeteorController.cs,
MB = MeteorBehaviour.cs, P = ResLoader/PoseStatus.cs), not against this project's output.

The remake's frame: Unity, Y up; a character's ``transform.forward`` is its **back**
(``SetJumpVelocity``: forward motion is ``-transform.forward``) and ``transform.right`` its
**left** (the stick's right is ``-transform.right``).  ``_unity_axes`` gives them in native
space for a facing, so the remake's formulas can be written as they stand."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.motion import Body, CrowdMover, WorldMover
from meteor_anim.motion import constants as K
from meteor_anim.motion import rules as R
from meteor_anim.play import Crowd
from meteor_anim.play.script import INTEGRATORS

from .helpers import world

WALL = {"min": [-300, -80, 0], "max": [300, -40, 600]}      # its face at y = -40; the front is -Y
DT = 1 / 30


def _unity_axes(yaw: float):
    """(transform.forward, transform.right, transform.up) of a character facing ``yaw``."""
    front = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    left = np.array([-front[1], front[0], 0.0])
    return -front, left, np.array([0.0, 0.0, 1.0])


def _calc_velocity(h: float) -> float:
    """MU CalcVelocity: sqrt(2 h g), at most SpeedMax."""
    return min(math.sqrt(2 * h * 1000.0), 500.0)


# ------------------------------------------------------------------ rule 8: the stick
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("stick", [(1.0, 1.0), (-1.0, 1.0), (0.5, 0.0), (0.3, -0.3), (1.0, 0.25)])
def test_a_diagonal_stick_walks_at_the_normalised_speed(stick, integrator: str) -> None:
    """UpdateMoveInput (MC ~1781-1833): ``direction = mInputVector.normalized``, then
    x = direction.x * 1000 * 0.045, y = direction.y * 1000 * (0.135 forward, else 0.045),
    the velocity ``y * -transform.forward + x * -transform.right``: a diagonal at 95.5 / 31.8."""
    yaw = math.radians(30)
    b = Body.at(world(), yaw=yaw, integrator=integrator)
    b.step(DT)
    m = math.hypot(*stick)
    dx, dy = stick[0] / m, stick[1] / m
    x, y = dx * 1000 * 0.045, dy * 1000 * (0.135 if dy >= 0 else 0.045)
    fwd, right, _ = _unity_axes(yaw)
    want = (y * -fwd + x * -right)[:2]
    p0 = b.position[:2].copy()
    b.step(DT, move=stick)
    assert np.allclose((b.position[:2] - p0) / DT, want, atol=1e-9)
    if stick == (1.0, 1.0):
        assert (round(y, 1), round(x, 1)) == (95.5, 31.8)


def test_a_stick_at_rest_sets_no_speed() -> None:
    """A zero stick: ``normalized`` is zero, UpdateMoveInput returns (MC ~1782-1785), so a
    slide goes on under friction instead of stopping dead."""
    b = Body.at(world())
    b.step(DT)
    b.velocity[0] = 200.0
    r = b.step(DT, move=(0.0, 0.0))
    assert r.velocity[0] == pytest.approx(200.0 - K.FRICTION * DT)


def test_the_stick_is_normalised_through_both_movers(sample_character) -> None:
    """WorldMover and CrowdMover (the batched path) walk a diagonal alike, at 95.5 / 31.8."""
    got = []
    for mover in (WorldMover(world(), 1), CrowdMover(world(), 1)):
        cr = Crowd(sample_character, 1, mover=mover)
        mover.bind(cr)
        cr.update(DT)
        mover.set_move(0, (1.0, 1.0))
        cr.update(DT)
        cr.update(DT)
        got.append(cr.velocity[0, :2].copy())
    assert np.array_equal(got[0], got[1])
    assert got[0] == pytest.approx([-1000 * 0.045 / math.sqrt(2), -1000 * 0.135 / math.sqrt(2)])


# ------------------------------------------------------------------ rule 7: kicks
def _on_wall_run(yaw_deg: float, integrator: str = "exact") -> Body:
    b = Body.at(world(WALL), yaw=math.radians(yaw_deg), integrator=integrator)
    b.step(DT)
    b.jump()
    b.velocity[1] = -K.JUMP_FORWARD
    for _ in range(60):
        b.step(DT)
        if b.climbing:
            break
    b.step(DT)
    b.step(DT)
    assert b.climbing
    return b


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("yaw_deg, climb, kick_pose", [(-40.0, K.POSE_CLIMB_RIGHT, K.POSE_WALL_LEFT_JUMP),
                                                       (40.0, K.POSE_CLIMB_LEFT, K.POSE_WALL_RIGHT_JUMP)])
def test_a_wall_run_kick_is_100_off_the_wall_and_200_up(yaw_deg: float, climb: int, kick_pose: int,
                                                        integrator: str) -> None:
    """Rising on the wall (MB ~333-336): ProcessTouchWallJump (MU ~1465-1478): from
    ClimbRight (163) ``(-2 right + hitNormal + 2 up) * 100``, from ClimbLeft (162) ``(2 right
    + hitNormal + 2 up) * 100``; Jump3 plays WallLeftJump (160) / WallRightJump (159)."""
    b = _on_wall_run(yaw_deg, integrator)
    assert b.climb_pose == climb and b.velocity[2] > 0 and b.touching_wall
    fwd, right, up = _unity_axes(b.yaw)
    normal = np.array([0.0, 1.0, 0.0])                       # the wall's face looks along +Y
    sign = -2.0 if climb == K.POSE_CLIMB_RIGHT else 2.0
    want = (sign * right + normal + 2 * up) * 100.0
    r = b.step(DT, kick=True)
    assert r.kick_pose == kick_pose and not b.climbing
    assert b.jump_pose == kick_pose and b.jumping
    # the speed the kick sets (before the tick that follows moves and pulls on it)
    b2 = _on_wall_run(yaw_deg, integrator)
    assert b2.wall_kick() is True
    assert np.allclose(b2.velocity, want, atol=1e-9)                        # 100 of it along the normal
    assert b2.velocity[2] == pytest.approx(200.0) and b2.velocity[2] != pytest.approx(K.WALL_KICK_UP)


def test_a_wall_run_kick_facing_the_wall_and_while_sinking() -> None:
    """From ClimbUp (161) both kicks are ``(forward + up) * 100`` (MU ~1415, 1470): 100 back
    and 100 up, JumpBack 157.  Sinking on the wall (not rising: MB ~338-340) it is ProcessJump2
    on the wall (MU ~1413-1424): from 162 ``(right + up) * 100`` -- 100 up, never 447.2."""
    b = _on_wall_run(0.0)
    assert b.climb_pose == K.POSE_CLIMB_UP
    fwd, right, up = _unity_axes(b.yaw)
    assert b.wall_kick() and np.allclose(b.velocity, (fwd + up) * 100.0, atol=1e-9)
    assert b.jump_pose == K.POSE_JUMP_BACK
    for yaw, pose, sign, kick_pose in ((40.0, K.POSE_CLIMB_LEFT, 1.0, K.POSE_WALL_RIGHT_JUMP),
                                       (-40.0, K.POSE_CLIMB_RIGHT, -1.0, K.POSE_WALL_LEFT_JUMP)):
        s = _on_wall_run(yaw)
        assert s.climb_pose == pose
        s.velocity[2] = -10.0                                   # sinking on the wall
        fwd, right, up = _unity_axes(s.yaw)
        assert s.wall_kick() and np.allclose(s.velocity, (sign * right + up) * 100.0, atol=1e-9)
        assert s.jump_pose == kick_pose
    off = _on_wall_run(40.0)
    off.touching_wall = False                                   # rising, but this tick off the wall
    fwd, right, up = _unity_axes(off.yaw)
    assert off.wall_kick() and np.allclose(off.velocity, (right + up) * 100.0, atol=1e-9)


@pytest.mark.parametrize("yaw_deg, ray", [(0.0, 0), (-50.0, -1), (50.0, 1)])
def test_the_mid_jump_kick_off_a_nearby_wall_is_447_up(yaw_deg: float, ray: int) -> None:
    """ProcessJump2 off a wall run (MU ~1426-1459), rising in a jump pose (MB ~342-347): rays
    from the feet along ``AngleAxis(i * 45, up) * -forward`` for i = -1, 0, 1, length 13; the
    nearest hit gives ``normalize(position - hit.point) * 100`` and CalcVelocity(100) = 447.2 up;
    i = -1 WallLeftJump 160, 0 JumpBack 157, 1 WallRightJump 159."""
    w = world(WALL)
    b = Body.at(w, (0.0, -40.0 + K.RADIUS + 2.0, 0.0), yaw=math.radians(yaw_deg))
    b.step(DT)
    b.step(DT, jump=K.JUMP_SPEED, stick=False)                 # rising beside the wall, no wall run
    assert b.velocity[2] > 0 and not b.climbing
    fwd, _, _ = _unity_axes(b.yaw)
    i = math.radians(ray * 45)
    # Quaternion.AngleAxis(a, up) turns clockwise seen from above (Unity): in native Z-up terms -a
    d = -fwd
    d = np.array([d[0] * math.cos(-i) - d[1] * math.sin(-i), d[0] * math.sin(-i) + d[1] * math.cos(-i), 0.0])
    want = np.array([-d[0] * 100.0, -d[1] * 100.0, _calc_velocity(100.0)])
    assert b.wall_kick() is True
    assert np.allclose(b.velocity, want, atol=1e-9)
    assert b.velocity[2] == pytest.approx(447.2136, abs=1e-4)
    assert b.jump_pose == {-1: K.POSE_WALL_LEFT_JUMP, 0: K.POSE_JUMP_BACK, 1: K.POSE_WALL_RIGHT_JUMP}[ray]


def test_no_mid_jump_kick_falling_far_from_walls_or_outside_a_jump_pose() -> None:
    w = world(WALL)
    far = Body.at(world())
    far.step(DT)
    far.step(DT, jump=K.JUMP_SPEED)
    assert far.wall_kick() is False                              # no ray hits
    near = Body.at(w, (0.0, -40.0 + K.RADIUS + 2.0, 0.0))
    near.step(DT)
    near.step(DT, jump=K.JUMP_SPEED, stick=False)
    near.velocity[2] = -10.0
    assert near.wall_kick() is False                             # not rising
    near.velocity[2] = 200.0
    near.pose = 144                                              # the player shows the run, not a jump
    assert near.wall_kick() is False
    near.pose = 152                                              # 151-160 all kick (MB ~342)
    assert near.wall_kick() is True


@pytest.mark.parametrize("mover_cls", [WorldMover, CrowdMover])
def test_a_kick_plays_its_pose_through_both_movers(synth_folder, mover_cls) -> None:
    """With the player: a wall run in 151 starts 161 on the real P0 table, the kick plays
    JumpBack 157 (Jump3's ChangeAction, blend 0.1) and sets 100 back and 100 up."""
    from meteor_anim.model import load_character
    ch = load_character(synth_folder, 0, with_mesh=False)
    m = mover_cls(world(WALL), 1)
    cr = Crowd(ch, 1, mover=m)
    m.bind(cr)
    cr.update(DT)
    cr.play(151, blend=0)
    m.jump(0, K.JUMP_SPEED)
    m.bodies[0].velocity[1] = -K.JUMP_FORWARD
    for _ in range(30):
        cr.update(DT)
        if int(cr.pose_ids[0]) == K.POSE_CLIMB_UP:
            break
    assert int(cr.pose_ids[0]) == K.POSE_CLIMB_UP
    m.wall_kick(0)
    cr.update(DT)
    assert int(cr.pose_ids[0]) == K.POSE_JUMP_BACK and not m.bodies[0].climbing
    # 100 back, less at most one tick of the 0.3 wall friction (the exact step takes the last tick's contacts)
    assert 100.0 - 0.3 * K.FRICTION * DT - 1e-9 <= m.bodies[0].velocity[1] <= 100.0


# ------------------------------------------------------------------ rule 11: which pose starts a wall run
def _jump_at_wall(pose, direction=None, integrator: str = "exact"):
    b = Body.at(world(WALL), integrator=integrator)
    b.step(DT)
    b.pose = pose
    b.jump(K.JUMP_SPEED, direction)
    b.velocity[0], b.velocity[1] = 0.0, -K.JUMP_FORWARD
    return [b.step(DT) for _ in range(30)]


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_wall_run_starts_only_from_jump_151(integrator: str) -> None:
    """MU ~1607-1613: ``Idx == Jump || Climbing || Idx == JumpFallOnGround && Floating``:
    rising into the wall in 151 climbs; in 152, 157 (a back jump), 159 (a kick) or any other
    rising pose it does not."""
    assert any(t.climb_pose is not None for t in _jump_at_wall(151, integrator=integrator))
    assert any(t.climb_pose is not None for t in _jump_at_wall(None, "forward", integrator))   # no player: 151
    for pose in (152, 157, 159, 144, 295):
        ticks = _jump_at_wall(pose, integrator=integrator)
        assert any(t.touching_wall and t.velocity[2] > 100 for t in ticks)
        assert all(t.climb_pose is None for t in ticks), pose
    assert all(t.climb_pose is None for t in _jump_at_wall(None, "back", integrator))    # no player: 157


def test_wall_run_pose_rule_reads_as_the_remake() -> None:
    assert R.wall_run_may_start(151, False, False)
    assert R.wall_run_may_start(180, False, True) and not R.wall_run_may_start(180, False, False)
    assert R.wall_run_may_start(None, True, False)
    assert not any(R.wall_run_may_start(p, False, True) for p in (152, 153, 155, 157, 159, 160, 0))


@pytest.mark.parametrize("mover_cls", [WorldMover, CrowdMover])
def test_both_movers_refuse_a_wall_run_outside_151(sample_character, mover_cls) -> None:
    """The run (144) jumping into a wall: the game plays 151 for the jump and climbs; a
    script that leaves 144 playing does not climb (the pose the player shows is the rule's)."""
    def run(jump_pose):
        m = mover_cls(world({"min": [-500, -140, 0], "max": [500, -80, 600]}), 1)
        cr = Crowd(sample_character, 1, mover=m)
        m.bind(cr)
        cr.play(144, blend=0)
        for _ in range(6):
            cr.update(DT)
        if jump_pose is not None:
            cr.play(jump_pose, blend=0)
        m.jump(0, K.JUMP_SPEED)
        m.bodies[0].velocity[1] = -K.JUMP_FORWARD
        poses = []
        for _ in range(40):
            cr.update(DT)
            poses.append(int(cr.pose_ids[0]))
        return poses
    assert K.POSE_CLIMB_UP in run(151)
    assert K.POSE_CLIMB_UP not in run(None)


# ------------------------------------------------------------------ rule 9: a move started in the air
@pytest.mark.parametrize("mover_cls", [WorldMover, CrowdMover])
def test_starting_a_move_in_the_air_zeroes_the_vertical_speed(sample_character, mover_cls) -> None:
    """LinkAction (P ~340-341, 360-361): ``if (!IsOnGround()) ResetYVelocity()`` when a move
    is taken by input; on the ground nothing; a move waiting for a Blend segment (P ~349-352)
    does not."""
    m = mover_cls(world(), 1)
    cr = Crowd(sample_character, 1, mover=m)
    m.bind(cr)
    cr.update(DT)
    assert m.queue(0, 295) and m.bodies[0].velocity[2] == -K.GROUND_HOLD      # on the ground: kept
    cr.play(0, blend=0)
    cr.update(DT)
    cr.play(151, blend=0)
    m.jump(0, K.JUMP_SPEED)
    for _ in range(4):
        cr.update(DT)
    vz = float(m.bodies[0].velocity[2])
    assert vz > 100.0 and not m.bodies[0].on_ground
    assert m.queue(0, 295)                                    # 151 has no Blend: it cuts in now
    assert m.bodies[0].velocity[2] == 0.0 and int(cr.pose_ids[0]) == 295
    z = float(m.bodies[0].position[2])
    cr.update(DT)
    assert m.bodies[0].position[2] < z                        # from 0 it falls: the jump's rise is gone
    # high in the air, in 295's input window (frames 255-269) before its Blend (261): the move
    # waits for the Blend, the speed is kept, and when it cuts in there (TestInputLink) too
    cr.place((0.0, 0.0, 600.0))
    cr.play(295, blend=0)
    while int(cr.frame[0]) < 256:
        cr.update(1 / 120)
    assert int(cr.frame[0]) < 261 and not m.bodies[0].on_ground
    before = float(m.bodies[0].velocity[2])
    assert before < -100.0
    assert m.queue(0, 296)
    assert float(m.bodies[0].velocity[2]) == before and int(cr.pose_ids[0]) == 295
    while int(cr.pose_ids[0]) == 295:
        cr.update(1 / 120)
    assert float(m.bodies[0].velocity[2]) < before


def test_a_queue_in_a_script_zeroes_the_vertical_speed_in_the_air(sample_character) -> None:
    import json
    from meteor_anim.motion.simulate import simulate
    from meteor_anim.play.script import parse_script
    s = parse_script(json.dumps({"dt": DT, "duration": 0.5, "commands": [
        {"t": 0.1, "play": 151, "blend": 0}, {"t": 0.1, "jump": 368.8}, {"t": 0.2, "queue": 295}]}))
    ticks = simulate(sample_character, s)["ticks"]
    at = next(i for i, t in enumerate(ticks) if abs(t["t"] - 0.2) < 1e-9)
    # the tick after the queue starts from 0: it moves by -g dt^2 / 2, not up
    assert ticks[at + 1]["position"][2] - ticks[at]["position"][2] == pytest.approx(-0.5 * 1000 * DT * DT, abs=1e-6)


# ------------------------------------------------------------------ rule 10: the facing snap
def test_facing_snap_tests_the_outgoing_pose(synth_folder) -> None:
    """ChangeAction (P ~748): ``LockTarget != null && !onDefence && !onhurt`` is evaluated on
    the active action, the pose being left: leaving defence 16 (SwordDefence) into the
    attack 300 does not turn; leaving idle into hurt 95 does (the old rule tested the pose
    started); the player does not turn into idle 0 (P ~758)."""
    from meteor_anim.model import load_character
    ch = load_character(synth_folder, 0, with_mesh=False)

    def facing_after(first: int, then: int) -> float:
        m = WorldMover(world(), 1, warp=False)
        cr = Crowd(ch, 1, mover=m)
        m.bind(cr)
        cr.play(first, blend=0)
        cr.update(DT)
        m.set_target(0, (100.0, 0.0, 0.0))                    # due +X: facing 90 degrees
        cr.play(then, blend=0)
        cr.update(DT)
        return float(cr.facing_deg[0])
    assert facing_after(16, 300) == pytest.approx(0.0)        # out of defence: no turn
    assert facing_after(95, 300) == pytest.approx(0.0)        # out of hurt: no turn
    assert facing_after(0, 95) == pytest.approx(90.0)         # into hurt from idle: turns
    assert facing_after(0, 16) == pytest.approx(90.0)         # into defence from idle: turns
    assert facing_after(300, 0) == pytest.approx(0.0)         # into idle: no turn
    assert facing_after(0, 300) == pytest.approx(90.0)
    for p in (11, 19, 40, 88, 480, 482, 490, 500, 513, 519, 90, 121):
        assert not R.snap_to_target(p, 300)
    for p in (10, 20, 89, 122, 483, 489, 501, 512, 520):
        assert R.snap_to_target(p, 300)


# ------------------------------------------------------------------ rule 12: the 500 cap
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_the_500_cap_clamps_only_the_fall(integrator: str) -> None:
    """ProcessVelocity (MU ~929-933): ``ImpluseVec.y -= g dt; if (y < -SpeedMax) y =
    -SpeedMax``; nothing caps rising or horizontal speed there (AddWorldVelocity's clamp,
    MU ~1764, is for pushes)."""
    up = Body.at(world(), (0.0, 0.0, 5000.0), integrator=integrator)
    up.velocity[:] = (600.0, -700.0, 600.0)
    r = up.step(DT)
    assert r.velocity[0] == 600.0 and r.velocity[1] == -700.0               # free air: no friction, no cap
    assert r.velocity[2] == pytest.approx(600.0 - 1000.0 * DT)
    assert r.position[2] - 5000.0 > 500.0 * DT                              # rose faster than 500
    down = Body.at(world(), (0.0, 0.0, 5000.0), integrator=integrator)
    down.velocity[:] = (0.0, 0.0, -490.0)
    assert down.step(DT).velocity[2] == -500.0
    assert down.step(DT).velocity[2] == -500.0
    assert R.clamp_fall(-800.0) == -500.0 and R.clamp_fall(800.0) == 800.0


# ------------------------------------------------------------------ the game integrator
def _game_apex(hz: int, v0: float = _calc_velocity(68.0)) -> float:
    """ProcessVelocity frame by frame: move by v dt, then v -= g dt, from CalcVelocity(68)."""
    v, z, top = v0, 0.0, 0.0
    while v > 0 or z > 0:
        z += v / hz
        v -= 1000.0 / hz
        top = max(top, z)
        if z < 0:
            break
    return top


@pytest.mark.parametrize("hz, apex", [(30, 74.18), (60, 71.09)])
def test_the_game_integrator_gives_the_games_apex(hz: int, apex: float) -> None:
    b = Body.at(world(), integrator="game")
    b.step(1 / hz)
    z0 = float(b.position[2])
    b.jump()
    ticks = [b.step(1 / hz) for _ in range(int(1.5 * hz))]
    top = max(float(t.position[2]) for t in ticks) - z0
    assert top == pytest.approx(_game_apex(hz), abs=1e-6)
    assert round(top, 2) == apex
    assert ticks[-1].on_ground
    exact = Body.at(world())
    exact.step(1 / hz)
    exact.jump()
    assert max(float(exact.step(1 / hz).position[2]) for _ in range(int(1.5 * hz))) == pytest.approx(68.0, abs=0.05)


def test_integrator_reaches_every_api_and_the_script(sample_character) -> None:
    import json
    from meteor_anim.motion import MotionCrowd
    from meteor_anim.motion.simulate import simulate
    from meteor_anim.play.script import ScriptError, parse_script
    assert tuple(R.INTEGRATORS) == tuple(INTEGRATORS)
    doc = {"dt": DT, "duration": 1.0, "integrator": "game",
           "commands": [{"t": 0.1, "play": 151, "blend": 0}, {"t": 0.1, "jump": 368.8}]}    # 151: no root motion
    ticks = simulate(sample_character, parse_script(json.dumps(doc)))["ticks"]
    z0 = next(t["position"][2] for t in ticks if abs(t["t"] - 0.1) < 1e-9)        # standing, at the jump
    assert max(t["position"][2] for t in ticks) - z0 == pytest.approx(_game_apex(30, 368.8), abs=1e-6)
    doc["integrator"] = "exact"
    ticks = simulate(sample_character, parse_script(json.dumps(doc)))["ticks"]
    assert max(t["position"][2] for t in ticks) - z0 == pytest.approx(68.0, abs=0.05)
    with pytest.raises(ScriptError, match="integrator"):
        parse_script(json.dumps({**doc, "integrator": "euler"}))
    assert parse_script(json.dumps({"dt": DT, "duration": 1.0})).integrator == "exact"
    assert parse_script(json.dumps({**doc, "integrator": "game"})).integrator == "game"
    for make in (lambda: Body.at(world(), integrator="rk4"), lambda: WorldMover(world(), 1, integrator="rk4"),
                 lambda: CrowdMover(world(), 1, integrator="rk4"),
                 lambda: MotionCrowd(world(), [(0, 0, 0)], integrator="rk4")):
        with pytest.raises(ValueError, match="integrator must be one of exact, game"):
            make()
    assert all(b.integrator == "game" for b in MotionCrowd(world(), [(0, 0, 0)] * 2, integrator="game").bodies)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_crowd_of_one_moves_like_world_mover_with_the_rules(sample_character, integrator: str) -> None:
    """Bit for bit: a run, a jump in 151 into a wall, the wall run, a kick, a queued move in
    the air, a diagonal stick -- through CrowdMover (MotionCrowd) and WorldMover alike."""
    def run(mover):
        cr = Crowd(sample_character, 1, mover=mover)
        mover.bind(cr)
        cr.play(144, blend=0)
        out = []
        for k in range(75):
            if k == 6:
                cr.play(151, blend=0)
                mover.jump(0, K.JUMP_SPEED)
                mover.bodies[0].velocity[1] = -K.JUMP_FORWARD     # 151 has no root motion: the jump's speed
            if k == 16:
                mover.wall_kick(0)
            if k == 20:
                mover.queue(0, 295)
            if k == 40:
                mover.set_move(0, (1.0, 1.0))
            cr.update(DT)
            b = mover.bodies[0]
            out.append((*cr.position[0], *b.velocity, int(cr.pose_ids[0])))
        return np.array(out)
    w = world({"min": [-500, -140, 0], "max": [500, -80, 600]})
    a = run(WorldMover(w, 1, snap=False, warp=False, integrator=integrator))
    b = run(CrowdMover(w, 1, integrator=integrator))
    assert K.POSE_CLIMB_UP in a[:, 6]
    assert a[16, 4] > 60.0 and a[15, 4] <= 0.0            # the kick (the sample has no 157: it falls) sent it back
    assert np.array_equal(a, b)


@settings(max_examples=80, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.01, 1.0), st.floats(-math.pi, math.pi))
def test_the_stick_speed_does_not_depend_on_how_far_it_is_pushed(sx: float, sy: float, k: float, yaw: float) -> None:
    """Normalised first (MC ~1781): a stick pushed k of the way moves as fast as a full one,
    along the same direction; its speed lies between the sideways 45 and the forward 135."""
    from meteor_anim.motion.body import move_velocity
    if math.hypot(sx * k, sy * k) <= 1e-5:
        assert move_velocity((sx * k, sy * k), yaw) == (0.0, 0.0)
        return
    full = np.array(move_velocity((sx, sy), yaw))
    part = np.array(move_velocity((sx * k, sy * k), yaw))
    assert np.allclose(full, part, atol=1e-9)
    assert 45.0 - 1e-9 <= float(np.hypot(*full)) <= 135.0 + 1e-9
