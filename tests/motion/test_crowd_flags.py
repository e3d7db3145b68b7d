"""The action table's flags on the many-characters path: ``MotionCrowd.step``'s per-body
``ignore_gravity`` / ``xz_scale`` and the :class:`CrowdMover` that derives them from an action
crowd, checked against :class:`WorldMover` (the single-character path) on the real P0 poses
(with the game's table) and on the generated sample character."""
from __future__ import annotations

from typing import List, Optional, Tuple

import numpy as np
import pytest

from meteor_anim.model import load_character
from meteor_anim.model.action_flags import GAME_FLAGS, ActionFlags
from meteor_anim.motion import Body, MotionCrowd
from meteor_anim.motion import constants as K
from meteor_anim.motion.driver import CrowdMover, WorldMover, pose_flags
from meteor_anim.play import Crowd

from .helpers import world

IDLE, WALK, RUN = 0, 140, 144
DT = 1.0 / 30.0


def _pair(ch, flags: Optional[ActionFlags], count: int = 1, w=None, height: float = 200.0):
    """The same crowd twice: under a WorldMover and under a CrowdMover."""
    out = []
    for cls in (WorldMover, CrowdMover):
        m = cls(w if w is not None else world(), count)
        cr = Crowd(ch, count, mover=m, flags=flags)
        cr.place([0.0, 0.0, height])
        m.bind(cr)
        out.append((cr, m))
    return out


def _tick(pair, plays=(), velocity=None) -> List[Tuple[np.ndarray, np.ndarray]]:
    """One tick of both crowds (after the same ``plays`` and body velocities)."""
    got = []
    for cr, m in pair:
        for pose, chars in plays:
            cr.play(pose, chars, blend=0)
        if velocity is not None:
            for b, v in zip(m.bodies, velocity):
                b.velocity[:] = v
        cr.update(DT)
        got.append((cr.position.copy(), np.array([b.velocity for b in m.bodies])))
    return got


def _same(got) -> None:
    (pa, va), (pb, vb) = got
    assert np.array_equal(pa, pb) and np.array_equal(va, vb), (pa - pb, va - vb)


@pytest.fixture(scope="module")
def p0(synth_folder):
    """The real P0 (its .bnc/.pos/.amb) with the synthetic shared poses: the game's flagged
    poses (203: IgnoreGravity, linking to 204: IgnoreGravity + IgnoreMove; 229 and 235:
    IgnoreGravity + IgnoreXZVelocity; 236: IgnoreXZVelocity only) are playable."""
    return load_character(synth_folder, 0, with_mesh=False)


def test_real_flagged_sequence_crowd_of_one_moves_exactly_like_world_mover(p0) -> None:
    pair = _pair(p0, GAME_FLAGS)
    tb = pair[0][0].table
    for pid in (203, 204, 229, 235, 236):
        assert tb.has(pid)
    _same(_tick(pair, velocity=[(120.0, -40.0, -150.0)]))           # falling, sliding
    flagged_z, scaled = [], []
    for pid, ticks in ((203, 40), (IDLE, 8), (229, 25), (235, 35), (236, 15), (IDLE, 10)):
        before = pair[1][1].bodies[0].velocity.copy()
        got = _tick(pair, [(pid, None)])
        _same(got)
        if pid in GAME_FLAGS.ignore_xz_velocity:
            scaled.append((before, got[1][1][0]))
        for _ in range(ticks - 1):
            cr = pair[1][0]
            z0, grav = cr.position[0, 2], int(cr.pose_ids[0]) in GAME_FLAGS.ignore_gravity
            got = _tick(pair)
            _same(got)
            if grav and int(cr.pose_ids[0]) in GAME_FLAGS.ignore_gravity and not cr.on_ground[0]:
                flagged_z.append(got[1][0][0, 2] - z0)
                assert got[1][1][0, 2] == 0.0
    assert len(flagged_z) > 20 and np.allclose(flagged_z, 0.0, atol=1e-9)  # vertical speed held at 0
    assert scaled and all(np.linalg.norm(b[:2]) > 0 for b, _ in scaled)
    assert [float(np.linalg.norm(a[:2])) for _, a in scaled] == pytest.approx(
        [0.3 * float(np.linalg.norm(b[:2])) for b, _ in scaled])        # x0.3 at the start (in the air)
    assert pair[1][0].on_ground[0]                                   # gravity resumed after them: landed


def test_crowd_of_one_with_flags_equals_world_mover_on_the_sample(sample_character) -> None:
    flags = ActionFlags(ignore_gravity={WALK}, ignore_xz_velocity={WALK, RUN})
    pair = _pair(sample_character, flags, height=120.0)
    _same(_tick(pair, velocity=[(80.0, 30.0, 50.0)]))
    for pose, n in ((WALK, 12), (RUN, 6), (WALK, 5), (IDLE, 30), (RUN, 10)):
        _same(_tick(pair, [(pose, None)]))
        for _ in range(n):
            _same(_tick(pair))


def test_wall_run_through_the_crowd_mover_plays_the_climb_pose_like_world_mover(sample_character) -> None:
    w = world({"min": [-500, -140, 0], "max": [500, -80, 600]})
    pair = _pair(sample_character, GAME_FLAGS, w=w, height=0.0)
    _same(_tick(pair, [(RUN, None)]))
    for _ in range(5):
        _same(_tick(pair))
    for cr, m in pair:
        cr.play(151, blend=0)                     # the jump's pose (a wall run starts only from 151)
        m.jump(0, 368.8)
        m.bodies[0].velocity[1] = -180.0          # 151 has no root motion: the forward jump's speed
    poses = []
    for _ in range(90):
        _same(_tick(pair))
        assert pair[0][0].pose_ids[0] == pair[1][0].pose_ids[0]
        poses.append(int(pair[1][0].pose_ids[0]))
    assert K.POSE_CLIMB_UP in poses and poses[-1] != K.POSE_CLIMB_UP


def test_mixed_crowd_only_flagged_characters_hold_their_vertical_speed(sample_character) -> None:
    flags = ActionFlags(ignore_gravity={WALK})
    m = CrowdMover(world(), 3)
    cr = Crowd(sample_character, 3, mover=m, flags=flags)
    cr.place([0.0, 0.0, 200.0])
    m.bind(cr)
    cr.place([60.0, 0.0, 200.0], [1])
    cr.place([120.0, 0.0, 200.0], [2])
    cr.update(DT)
    for b in m.bodies:
        b.velocity[2] = -120.0
    cr.play(WALK, [0, 2], blend=0)
    cr.play(RUN, [1], blend=0)
    z0 = cr.position[:, 2].copy()
    singles = []
    for i, pose in enumerate((WALK, RUN, WALK)):           # each character alone, same start
        wm = WorldMover(world(), 1)
        one = Crowd(sample_character, 1, mover=wm, flags=flags)
        one.place([60.0 * i, 0.0, 200.0])
        wm.bind(one)
        one.update(DT)
        wm.bodies[0].velocity[2] = -120.0
        one.play(pose, blend=0)
        singles.append((one, wm))
    for _ in range(10):
        cr.update(DT)
        for i, (one, wm) in enumerate(singles):
            one.update(DT)
            assert np.array_equal(one.position[0], cr.position[i])
            assert np.array_equal(wm.bodies[0].velocity, m.bodies[i].velocity)
    drop = z0 - cr.position[:, 2]
    assert drop[0] == 0.0 and drop[2] == 0.0 and drop[1] > 30.0
    assert m.bodies[0].velocity[2] == 0.0 and m.bodies[2].velocity[2] == 0.0 and m.bodies[1].velocity[2] < -200.0


@pytest.mark.parametrize("cls,kw", [(CrowdMover, {}), (WorldMover, {}), (WorldMover, {"snap": False})])
def test_xz_scaling_happens_once_per_move_start(sample_character, cls, kw) -> None:
    flags = ActionFlags(ignore_xz_velocity={WALK}, ignore_gravity={WALK})
    m = cls(world(), 1, **kw)
    cr = Crowd(sample_character, 1, mover=m, flags=flags)
    cr.place([0.0, 0.0, 150.0])
    m.bind(cr)
    cr.update(DT)
    b = m.bodies[0]
    b.velocity[:] = [100.0, -50.0, 0.0]
    cr.play(WALK, blend=0)
    cr.update(DT)
    assert b.velocity[:2] == pytest.approx([30.0, -15.0])       # free air: no friction
    for _ in range(5):
        cr.update(DT)
    assert b.velocity[:2] == pytest.approx([30.0, -15.0])       # not every tick
    cr.play(WALK, blend=0)                                       # the same move started again
    cr.update(DT)
    assert b.velocity[:2] == pytest.approx([9.0, -4.5])          # the remake's ChangeAction: every start
    cr.play(RUN, blend=0)
    cr.update(DT)
    cr.play(WALK, blend=0)                                       # and after another pose
    cr.update(DT)
    assert b.velocity[:2] == pytest.approx([2.7, -1.35])
    cr.update(DT)
    assert b.velocity[:2] == pytest.approx([2.7, -1.35])


def test_pose_flags_arrays(sample_character) -> None:
    cr = Crowd(sample_character, 3, flags=ActionFlags(ignore_gravity={WALK}, ignore_xz_velocity={RUN},
                                                      xz_velocity_scale=0.25))
    cr.play(WALK, [0], blend=0)
    cr.play(RUN, [1, 2], blend=0)
    grav, xz = pose_flags(cr, np.array([True, True, False]))
    assert grav.tolist() == [True, False, False]
    assert xz.tolist() == [1.0, 0.25, 1.0]
    g2, x2 = pose_flags(Crowd(sample_character, 2, flags=None), np.ones(2, bool))
    assert not g2.any() and x2.tolist() == [1.0, 1.0]


def test_motion_crowd_flags_match_a_body_with_the_same_flags() -> None:
    """Without a player: the arrays do to each body what a Body with ``ignore_gravity`` set
    and its horizontal speed scaled does, and existing calls are unchanged."""
    rng = np.random.default_rng(3)
    w = world()
    starts = [(0.0, 0.0, 80.0), (50.0, 0.0, 0.0), (100.0, 0.0, 40.0)]
    mc = MotionCrowd(w, starts)
    bodies = [Body.at(w, p) for p in starts]
    for k in range(60):
        rm = rng.normal(0.0, 3.0, (3, 3))
        grav = rng.random(3) < 0.5
        xz = np.where(rng.random(3) < 0.2, 0.3, 1.0)
        jump = np.where(rng.random(3) < 0.05, 368.8, np.nan)
        tick = mc.step(DT, rm, jump, ignore_gravity=grav, xz_scale=xz) if k % 3 else mc.step(DT, rm, jump)
        for i, b in enumerate(bodies):
            if k % 3:
                b.ignore_gravity = bool(grav[i])
                if grav[i]:
                    b.velocity[2] = 0.0
                b.velocity[:2] *= xz[i]
            j = None if np.isnan(jump[i]) else float(jump[i])
            r = b.step(DT, rm[i], jump=j)
            assert np.array_equal(r.position, tick.position[i]) and np.array_equal(r.velocity, tick.velocity[i])


@pytest.mark.parametrize("kw,msg", [
    ({"ignore_gravity": [True, False]}, r"ignore_gravity must be \(3,\) bools"),
    ({"ignore_gravity": [0, 2, 1]}, r"ignore_gravity must be \(3,\) bools"),
    ({"ignore_gravity": np.array([0.5, 0.0, 1.0])}, r"ignore_gravity must be \(3,\) bools"),
    ({"xz_scale": [0.3, 1.0]}, r"xz_scale must be \(3,\) numbers in \[0, 1\]"),
    ({"xz_scale": [0.3, 1.5, 1.0]}, r"xz_scale must be \(3,\) numbers in \[0, 1\]"),
    ({"xz_scale": [0.3, -0.1, 1.0]}, r"xz_scale must be \(3,\) numbers in \[0, 1\]"),
    ({"xz_scale": [np.nan, 1.0, 1.0]}, r"xz_scale must be \(3,\) numbers in \[0, 1\]"),
])
def test_bad_flag_inputs_raise(kw, msg) -> None:
    mc = MotionCrowd(world(), [(0.0, 0.0, 0.0)] * 3)
    before = [b.velocity.copy() for b in mc.bodies]
    with pytest.raises(ValueError, match=msg):
        mc.step(DT, **kw)
    assert all(np.array_equal(a, b.velocity) for a, b in zip(before, mc.bodies))   # nothing applied


def test_crowd_mover_bad_inputs(sample_character) -> None:
    with pytest.raises(ValueError, match="count must be a positive integer"):
        CrowdMover(world(), 0)
    m = CrowdMover(world(), 2)
    with pytest.raises(ValueError, match="the crowd has 1 characters, the mover 2"):
        m.bind(Crowd(sample_character, 1))
    with pytest.raises(ValueError, match=r"jump speed must be in \[0, 500\]"):
        m.jump(0, 900.0)


def test_the_stick_moves_a_crowd_exactly_like_world_mover(p0) -> None:
    """The stick (walking and running the game's way) through MotionCrowd: a crowd of one
    under CrowdMover moves bit for bit like WorldMover, held, turned, let go; in a crowd of
    three each body has its own stick and speed (NaN rows: none)."""
    pair = _pair(p0, GAME_FLAGS, height=0.0)
    _same(_tick(pair, [(RUN, None)]))
    for move, speed, ticks in (("forward", 1000.0, 12), ((0.5, -1.0), 1500.0, 8), ("left", 800.0, 6), (None, 1000.0, 8)):
        for _, m in pair:
            m.set_move(0, move, speed)
        for _ in range(ticks):
            _same(_tick(pair))
        if move == "forward":
            assert pair[1][0].position[0, 1] == pytest.approx(-135.0 * ticks * DT)   # ran forward
    m = CrowdMover(world(), 3)
    cr = Crowd(p0, 3, mover=m, flags=GAME_FLAGS)
    cr.place([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 0.0, 0.0]])
    m.bind(cr)
    cr.play(RUN, None, blend=0)
    m.set_move(0, "forward")
    m.set_move(2, "forward", 2000.0)
    cr.update(DT)
    start = cr.position.copy()
    for _ in range(10):
        cr.update(DT)
    moved = start[:, 1] - cr.position[:, 1]
    assert moved[0] == pytest.approx(135.0 * 10 * DT) and moved[1] == 0.0 and moved[2] == pytest.approx(270.0 * 10 * DT)
    with pytest.raises(ValueError, match=r"move \(right, forward\) components"):
        m.set_move(1, (0.0, 3.0))
    with pytest.raises(ValueError, match=r"move must be \(3, 2\)"):
        m.motion.step(DT, move=np.zeros((2, 2)))
