"""Root-motion rules: the loop wrap never steps back; facing turns the move; the track."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from meteor_anim.play import root_motion as rm
from meteor_anim.runtime import quat


@settings(max_examples=200, deadline=None)
@given(ls=st.floats(0, 10), span=st.floats(0.1, 10), prev=st.floats(0, 1), cur=st.floats(0, 1),
       speed=st.floats(0.1, 100))
def test_a_wrap_adds_the_last_stretch_and_the_first(ls, span, prev, cur, speed) -> None:
    """On a track moving forward at constant speed, the wrap from just before LoopEnd to just
    after LoopStart moves forward by exactly the clock time that passed."""
    le = ls + span
    p_t = ls + prev * span                      # clock before, inside the loop
    c_t = ls + cur * min(span, 1.0) * 0.5       # clock after the wrap
    track = lambda t: np.array([[speed * t, 0, 0, 0]])   # noqa: E731
    d = rm.tick_delta(track(p_t), track(c_t), np.array([True]), track(le), track(ls))
    assert d[0, 0] >= -1e-9
    assert np.isclose(d[0, 0], speed * ((le - p_t) + (c_t - ls)))


def test_no_wrap_is_the_plain_difference() -> None:
    a, b = np.array([[1.0, 2, 3, 0]]), np.array([[2.0, 2, 5, 0.5]])
    assert np.array_equal(rm.tick_delta(a, b, np.array([False]), a, a), b - a)


@given(facing=st.floats(-7, 7), scale=st.floats(0, 3))
def test_to_world_turns_about_z_and_keeps_length(facing, scale) -> None:
    d = np.array([[0.0, -2.0, 0.5, 0.0]])
    w = rm.to_world(d, np.array([facing]), np.array([scale]))
    q = quat.from_axis_angle(np.array([0, 0, 1.0]), facing)
    np.testing.assert_allclose(w[0], quat.rotate(q, d[0, :3] * scale), atol=1e-9)


def test_track_unwraps_the_turn() -> None:
    ang = np.linspace(0, 4 * np.pi, 30)
    q = quat.from_axis_angle(np.array([0, 0, 1.0]), ang).astype(np.float32)
    rot = np.zeros((30, 2, 4), np.float32)
    rot[:, 1] = q
    rot[:, 0, 0] = 1
    tr = rm.track(rot, np.zeros((30, 2, 3), np.float32), 1)
    np.testing.assert_allclose(tr[:, 3], ang, atol=1e-5)
    assert np.all(rm.track(rot, np.zeros((30, 2, 3), np.float32), None) == 0)
