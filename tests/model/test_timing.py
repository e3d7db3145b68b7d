"""Sampling on the game's clock (PoseTiming.locate): keys, halfway points, clamping, loops.

These tests predate issue 9 and encoded the project's old rules (a frame lasts 1/(fps*speed)
of the frame it leaves, End held one frame, a loop interpolating LoopEnd back to LoopStart);
they now state the game's rules (docs/timing.md).
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.formats.pos import Pose, Segment
from meteor_anim.model.timing import NotPlayableError, PoseTiming, effective_speed, key_times


def timing(start, end, segs=(), loop=None):
    p = Pose(1, source=0, start=start, end=end)
    p.segments = [Segment("action", a, b, s) for a, b, s in segs]
    if loop:
        p.loop_start, p.loop_end = loop
    return PoseTiming.from_pose(p, 30)


def test_speed_zero_or_missing_is_normal_speed():
    assert effective_speed(None) == effective_speed(0) == 1.0 and effective_speed(2) == 2.0


def test_quarter_speed_segment_lasts_four_times_as_long():
    plain = np.diff(key_times(10, 19, 30))
    slow = np.diff(key_times(10, 19, 30, [Segment("action", 10, 19, 0.25)]))
    assert np.isclose(slow.sum(), 4 * plain.sum())


def test_frames_outside_segments_play_at_fps():
    d = np.diff(key_times(0, 9, 30, [Segment("blend", 3, 4, 2)]))   # steps into frames 1..9
    assert np.allclose(d[[0, 1, 4, 8]], 1 / 30)
    assert np.allclose(d[[2, 3]], 1 / 60)                            # into frames 3 and 4


def test_sampling_at_key_time_gives_that_key():
    tl = timing(100, 110, [(100, 104, 2)])
    for k in range(tl.num_keys):
        a, b, alpha = tl.locate([tl.key_times[k]])
        assert a[0] == k and alpha[0] == pytest.approx(0.0, abs=1e-6)


def test_halfway_between_keys():
    a, b, alpha = timing(0, 4).locate([1.5 / 30])
    assert (a[0], b[0]) == (1, 2) and alpha[0] == pytest.approx(0.5)


def test_one_shot_clamps_at_end():
    tl = timing(0, 4)
    assert tl.duration == pytest.approx(4 / 30)
    a, b, alpha = tl.locate([10.0])
    assert a[0] == 4 and b[0] == 4


def test_loop_wraps_after_loop_end_without_crossing_the_seam():
    tl = timing(0, 9, loop=(2, 6))
    period = 4 / 30          # t(6) - t(2): the clock snaps back, no LoopEnd -> LoopStart step
    t_in = 0.5 * (tl.key_time(3) + tl.key_time(4))
    assert tuple(x[0] for x in tl.locate([t_in])) == pytest.approx(tuple(x[0] for x in tl.locate([t_in + 3 * period])),
                                                                   abs=1e-4)
    a, b, alpha = tl.locate([tl.key_time(6) + 0.5 / 30])           # half a frame past LoopEnd
    assert (a[0], b[0]) == (2, 3) and alpha[0] == pytest.approx(0.5, abs=1e-4)


def test_loop_start_below_start_is_raised():
    assert timing(50, 60, loop=(1, 60)).loop == (50, 60)


def test_end_before_start_is_rejected():
    with pytest.raises(NotPlayableError, match="before Start"):
        key_times(10, 5, 30)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 40), speeds=st.lists(st.sampled_from([None, 0, 0.25, 0.5, 1, 2, 3]), min_size=1, max_size=4),
       t=st.floats(0, 20))
def test_locate_is_consistent(n, speeds, t):
    segs = [(i * n // len(speeds), (i + 1) * n // len(speeds) - 1, s) for i, s in enumerate(speeds)]
    tl = timing(0, n - 1, segs, loop=(1, n - 1) if n > 1 else None)
    a, b, alpha = tl.locate([t])
    assert 0 <= a[0] < n and 0 <= b[0] < n and 0 <= alpha[0] <= 1
    # each step lasts 1/(30*speed) of the frame it arrives at
    speed = {f: effective_speed(s) for lo, hi, s in reversed(segs) for f in range(lo, hi + 1)}
    assert tl.duration == pytest.approx(sum(1 / (30 * speed.get(f, 1.0)) for f in range(1, n)))
