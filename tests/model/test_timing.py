"""The game's clock: per-segment speeds, loops, clamping."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.model.timing import Timeline, effective_speed, frame_durations


def seg(start, end, speed=None):
    return SimpleNamespace(start=start, end=end, speed=speed)


def test_speed_zero_or_missing_is_one():
    assert effective_speed(None) == 1.0
    assert effective_speed(0) == 1.0
    assert effective_speed(2) == 2.0


def test_quarter_speed_segment_lasts_four_times_as_long():
    plain = frame_durations(10, 19, 30, [])
    slow = frame_durations(10, 19, 30, [seg(10, 19, 0.25)])
    assert np.isclose(slow.sum(), 4 * plain.sum())
    mixed = frame_durations(0, 9, 30, [seg(0, 4, 1), seg(5, 9, 0.25)])
    assert np.allclose(mixed[:5], 1 / 30) and np.allclose(mixed[5:], 4 / 30)


def test_frames_outside_segments_play_at_fps():
    d = frame_durations(0, 9, 30, [seg(3, 4, 2)])
    assert np.allclose(d[[0, 1, 2, 5, 9]], 1 / 30)
    assert np.allclose(d[[3, 4]], 1 / 60)


def test_sampling_at_key_time_gives_that_key():
    tl = Timeline.build(100, 110, 30, [seg(100, 104, 2)])
    for k in range(tl.num_keys):
        a, b, alpha = tl.locate([tl.frame_time(k)])
        assert a[0] == k and alpha[0] == pytest.approx(0.0, abs=1e-6)


def test_halfway_between_keys():
    tl = Timeline.build(0, 4, 30)
    a, b, alpha = tl.locate([1.5 / 30])
    assert (a[0], b[0]) == (1, 2) and alpha[0] == pytest.approx(0.5)


def test_one_shot_clamps_at_end():
    tl = Timeline.build(0, 4, 30)
    a, b, alpha = tl.locate([10.0])
    assert a[0] == 4 and b[0] == 4


def test_loop_wraps_after_loop_end():
    tl = Timeline.build(0, 9, 30, loop_start=2, loop_end=6)
    period = 5 / 30  # frames 2..6 each last 1/30, LoopEnd interpolates back to LoopStart
    t_in = tl.frame_time(3)
    a1, _, al1 = tl.locate([t_in])
    a2, _, al2 = tl.locate([t_in + 3 * period])
    assert a1[0] == a2[0] == 3 and al2[0] == pytest.approx(0.0, abs=1e-4)
    # across the seam, the key after LoopEnd is LoopStart
    a, b, alpha = tl.locate([tl.frame_time(6) + 0.5 / 30])
    assert (a[0], b[0]) == (6, 2) and alpha[0] == pytest.approx(0.5, abs=1e-4)


def test_loop_start_below_start_is_clamped():
    tl = Timeline.build(50, 60, 30, loop_start=1, loop_end=60)
    assert tl.loop == (0, 10)


def test_end_before_start_is_rejected():
    with pytest.raises(ValueError, match="before it starts"):
        frame_durations(10, 5, 30, [])


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 40), speeds=st.lists(st.sampled_from([None, 0, 0.25, 0.5, 1, 2, 3]), min_size=1, max_size=4),
       t=st.floats(0, 20))
def test_locate_is_consistent(n, speeds, t):
    segs = [seg(i * n // len(speeds), (i + 1) * n // len(speeds) - 1, s) for i, s in enumerate(speeds)]
    tl = Timeline.build(0, n - 1, 30, segs, loop_start=0, loop_end=n - 1)
    a, b, alpha = tl.locate([t])
    assert 0 <= a[0] < n and 0 <= b[0] < n and 0 <= alpha[0] <= 1
    expected = sum(1 / (30 * effective_speed(s.speed)) * (s.end - s.start + 1) for s in segs)
    assert tl.duration == pytest.approx(expected)
