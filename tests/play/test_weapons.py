"""A weapon follows the hand as the remake places it: holder = hand(t) x inverse(hand rest)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.model import load_character
from meteor_anim.model.weapon import load_weapon
from meteor_anim.play.character import sample_world
from meteor_anim.play.weapons import hold, holder_matrices, trail_segments, weapon_world
from meteor_anim.runtime import quat
from meteor_anim.runtime.local_to_model import local_to_model
from tests.conftest import _need


@pytest.fixture(scope="module")
def p1(data_dir):
    _need(data_dir / "weapons")
    return load_character(data_dir, 1)


def test_at_rest_the_holder_is_world_identity_not_the_hand_frame(p1):
    w = load_weapon(p1.folder, "w1_5")
    rot, pos = sample_world(p1, rest=True, weapon=w)
    n = p1.skeleton.num_nodes
    hand = p1.skeleton.index("d_wpnR")
    assert np.allclose(np.abs(rot[n, 0]), 1, atol=1e-6)                 # identity
    assert np.allclose(pos[n], pos[hand], atol=1e-5)
    assert 7.0 < np.degrees(quat.angle_between(rot[hand], rot[n])) < 9.0   # "about 8 degrees apart on P1"
    held = hold(p1.skeleton, w)
    assert held.names == ["weapon_R", "weapon_R/d_wpnRS", "weapon_R/d_wpnRE"]
    d = w.right.dummy("d_wpnRE")
    assert np.allclose(pos[n + 2], pos[hand] + d.position, atol=1e-4)


_q = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(lambda q: sum(x * x for x in q) > 0.1)


@settings(max_examples=40, deadline=None)
@given(_q, st.tuples(*[st.floats(-50, 50, allow_nan=False)] * 3))
def test_holder_turns_with_the_hand(p1, q, t):
    """Turn and move the whole skeleton: the holder turns and moves with it exactly."""
    sk = p1.skeleton
    held = hold(sk, load_weapon(p1.folder, "w8_0"))
    rot, trans = sk.rest_rotations.copy(), sk.rest_translations.copy()
    qn = quat.normalize(np.asarray(q, np.float32))
    roots = sk.parents < 0
    rot[roots] = quat.mul(qn, rot[roots])
    trans[roots] = quat.rotate(qn, trans[roots]) + np.asarray(t, np.float32)
    w = local_to_model(sk.parents, rot, trans, want_matrices=True)
    r, p = weapon_world(held, w.rot, w.pos)
    for i in range(len(held.sides)):
        assert quat.angle_between(r[i], qn) < 2e-3
        assert np.allclose(p[i], w.pos[held.hand_nodes[i]], atol=1e-3)
    mats = holder_matrices(held, w.mat[None])[0]
    for i in range(len(held.sides)):
        assert np.allclose(mats[i, :3, :3], quat.to_matrix(r[i]), atol=2e-3)
        assert np.allclose(mats[i, :3, 3], p[i], atol=1e-3)


def test_trail_segments_follow_a_pose(p1):
    held = hold(p1.skeleton, load_weapon(p1.folder, "w1_5"))
    pid = p1.playable_poses()[3].id
    rot, pos = sample_world(p1, pose=pid, time=0.2)
    seg = trail_segments(held, rot, pos)
    assert seg.shape == (1, 2, 3) and np.isfinite(seg).all()
    length = np.linalg.norm(seg[0, 1] - seg[0, 0])
    d = held.models[0]
    assert length == pytest.approx(np.linalg.norm(d.dummy("d_wpnRE").position - d.dummy("d_wpnRS").position), rel=1e-4)


def test_crowd_tick_carries_weapon_matrices_and_trail_points(sample_character, sample_folder):
    from meteor_anim.play import Crowd
    w = load_weapon(sample_folder, "w0_90")
    crowd = Crowd(sample_character, 5)
    assert crowd.weapon_mat is None
    crowd.set_weapon(w)
    crowd.play(295, chars=[1, 3])
    held = hold(sample_character.skeleton, w)
    for _ in range(12):
        crowd.update(1 / 30)
        for i in range(5):
            r, p = weapon_world(held, crowd.world_rot[i], crowd.world_pos[i])
            assert np.allclose(crowd.weapon_mat[i, 0, :3, 3], p[0], atol=1e-4)
            assert np.allclose(crowd.weapon_mat[i, 0, :3, :3], quat.to_matrix(r[0]), atol=1e-4)
            seg = trail_segments(held, crowd.world_rot[i], crowd.world_pos[i])
            assert np.allclose(crowd.weapon_trail[i], seg, atol=1e-3)
    crowd.play(0, chars=[0])             # a start between ticks: flushed when read
    r, p = weapon_world(held, crowd.world_rot[0], crowd.world_pos[0])
    assert np.allclose(crowd.weapon_mat[0, 0, :3, 3], p[0], atol=1e-4)
