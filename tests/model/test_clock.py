"""The game's clock (model/timing.py, model/clock.py) against the rules of docs/timing.md.

Three kinds of evidence: property tests on synthetic poses; a table of real P0/P1 poses whose
numbers were worked out by hand from the file text; and an independent re-implementation,
written from docs/timing.md without calling the project's clock, compared over every pose of
P0.pos and P1.pos.
"""
from __future__ import annotations

import tracemalloc
from fractions import Fraction as F

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.formats import pos as posfmt
from meteor_anim.formats.pos import Attack, Drag, NextPose, Pose, Segment
from meteor_anim.model.clock import DECISIONS, ClockError, TimingTable
from meteor_anim.model.timing import (AT_BLEND, AT_END, CUT_IN, FALL, MAX_POSE_FRAMES, NATURAL_END, NOW,
                                      LOOP_ALWAYS, LOOP_NEVER, LOOP_ON_GROUND, NotPlayableError, PoseTiming,
                                      blend_time, key_times, leaves_loop, loop_exit_kind)
from tests.conftest import real_file


def pose(start, end, segs=(), loop=None, attacks=(), next_pose=None, drags=(), pid=1):
    p = Pose(pid, source=0, start=start, end=end)
    if loop is not None:
        p.loop_start, p.loop_end = loop
    p.segments = [Segment(kind, a, b, speed) for kind, a, b, speed in segs]
    p.attacks = [Attack(start=a, end=b, bones=["weapon"]) for a, b in attacks]
    p.drags = [Drag(start=a, end=b) for a, b in drags]
    if next_pose is not None:
        p.next_poses = [NextPose(*next_pose)]
    return p


# --- properties -----------------------------------------------------------------------

speeds = st.one_of(st.none(), st.just(0.0), st.floats(0.05, 8.0))


@st.composite
def synthetic_poses(draw):
    start = draw(st.integers(0, 500))
    n = draw(st.integers(1, 60))
    end = start + n - 1
    segs = []
    for _ in range(draw(st.integers(0, 5))):
        a = draw(st.integers(start - 3, end + 3))
        b = draw(st.integers(a, end + 5))
        segs.append((draw(st.sampled_from(["blend", "action"])), a, b, draw(speeds)))
    return pose(start, end, segs)


@settings(max_examples=200, deadline=None)
@given(synthetic_poses())
def test_key_times_start_at_zero_and_increase(p):
    k = PoseTiming.from_pose(p).key_times
    assert k[0] == 0 and np.all(np.diff(k) > 0) and len(k) == p.end - p.start + 1


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 400), st.sampled_from([24.0, 30.0, 60.0]), st.integers(0, 10_000))
def test_uniform_pose_lasts_n_minus_one_frames(n, fps, start):
    assert PoseTiming.from_pose(pose(start, start + n - 1), fps).duration == pytest.approx((n - 1) / fps)


@settings(max_examples=100, deadline=None)
@given(st.integers(2, 300), st.sampled_from(["blend", "action"]))
def test_half_speed_pose_lasts_twice_as_long(n, kind):
    plain = PoseTiming.from_pose(pose(0, n - 1)).duration
    slow = PoseTiming.from_pose(pose(0, n - 1, [(kind, 0, n - 1, 0.5)])).duration
    assert slow == pytest.approx(2 * plain)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.1, 5), st.floats(0.1, 5), st.integers(0, 9), st.integers(0, 9))
def test_overlapping_segments_take_the_first(s1, s2, a, b):
    lo, hi = min(a, b), max(a, b)
    k = key_times(0, 9, 30, [Segment("action", 0, 9, s1), Segment("blend", lo, hi, s2)])
    assert np.allclose(np.diff(k), 1 / (30 * s1))


def test_step_takes_the_speed_of_the_frame_it_arrives_at():
    # frames 0..4, frame 2 at speed 0.5: only the step 1 -> 2 is slow
    k = key_times(0, 4, 30, [Segment("action", 2, 2, 0.5)])
    assert np.allclose(np.diff(k) * 30, [1, 2, 1, 1])


def test_speed_zero_or_missing_means_one():
    for s in (None, 0.0):
        assert PoseTiming.from_pose(pose(0, 9, [("action", 0, 9, s)])).duration == pytest.approx(9 / 30)


def test_loop_needs_both_values_and_raises_loop_start():
    assert PoseTiming.from_pose(pose(0, 20, loop=(0, 15))).loop is None        # LoopStart 0
    assert PoseTiming.from_pose(pose(10, 20, loop=(None, 15))).loop is None    # no LoopStart line
    # a written 0 below Start is raised to Start first, and then it is non-zero
    assert PoseTiming.from_pose(pose(10, 20, loop=(0, 15))).loop == (10, 15)
    assert PoseTiming.from_pose(pose(10, 20, loop=(12, 0))).loop is None       # LoopEnd 0
    assert PoseTiming.from_pose(pose(10, 20, loop=(3, 15))).loop == (10, 15)   # raised to Start
    assert PoseTiming.from_pose(pose(10, 20, loop=(14, 14))).loop_seconds == pytest.approx((4 / 30, 4 / 30))


def test_only_last_next_pose_and_drag_count():
    p = pose(0, 30, drags=[(1, 3), (10, 12)])
    p.next_poses = [NextPose(1, 5, 0.5), NextPose(10, 20, 0.2)]
    pt = PoseTiming.from_pose(p)
    assert pt.drag == (10, 12) and pt.next_pose.start == 10 and pt.next_pose.time == 0.2
    assert not pt.input_open(10) and pt.input_open(11) and pt.input_open(19) and not pt.input_open(20)


def test_first_active_attack_wins_and_frames_are_clamped():
    pt = PoseTiming.from_pose(pose(10, 20, attacks=[(12, 30), (5, 14)]))
    assert pt.attacks[0].end == 20 and pt.attacks[1].start == 10
    assert pt.attack_at(0.0) == 1 and pt.attack_at(3 / 30) == 0 and pt.attack_at(10 / 30) == 0


def test_current_frame_is_the_upper_frame_of_the_interval():
    pt = PoseTiming.from_pose(pose(10, 20, [("action", 12, 14, 0.5)]))
    k = pt.key_times
    assert list(pt.frame_at(k)) == [11] + list(range(11, 21))          # at a key: that key
    assert list(pt.frame_at((k[:-1] + k[1:]) / 2)) == list(range(11, 21))
    assert int(PoseTiming.from_pose(pose(7, 7)).frame_at(0.0)) == 7


def test_decide_follows_blend_segments():
    pt = PoseTiming.from_pose(pose(0, 30, [("blend", 5, 8, 1), ("action", 9, 20, 1), ("blend", 21, 24, 1)],
                                   attacks=[(10, 12)]))
    assert [pt.decide(f) for f in (3, 5, 8, 12, 21, 24, 25)] == \
        [AT_BLEND, NOW, NOW, AT_BLEND, NOW, NOW, AT_END]
    plain = PoseTiming.from_pose(pose(0, 30, [("blend", 5, 8, 1)]))
    assert plain.decide(9) == NOW      # not an attack, no NextPose: takes the input at once
    with_next = PoseTiming.from_pose(pose(0, 30, [("blend", 5, 8, 1)], next_pose=(1, 20, 0.2)))
    assert with_next.decide(9) == AT_END


def test_entry_frames():
    segs = [("blend", 0, 30, 1), ("blend", 4, 8, 1), ("action", 9, 30, 1)]
    pt = PoseTiming.from_pose(pose(0, 30, segs))
    assert pt.entry(False) == 0 and pt.entry(True) == 8          # whole-span segment skipped
    pt = PoseTiming.from_pose(pose(10, 30, [("action", 14, 30, 1)]))
    assert pt.entry(False) == 10 and pt.entry(True) == 14
    pt = PoseTiming.from_pose(pose(10, 30, [("blend", 2, 40, 1)], loop=(12, 20)))
    assert pt.entry(False) == 10 and pt.entry(True) == 12         # clamped to Start, to LoopStart
    assert pt.start_time(True, 0.2) == pytest.approx(2 / 30) and pt.start_time(True, 0.0) == 0.0


def test_blend_time_rule():
    with_next = PoseTiming.from_pose(pose(0, 9, next_pose=(1, 8, 0.3)))
    plain = PoseTiming.from_pose(pose(0, 9))
    assert blend_time(with_next, CUT_IN) == 0.3 and blend_time(with_next, NATURAL_END) == 0.3
    assert blend_time(plain, CUT_IN) == 0.0 and blend_time(plain, NATURAL_END) == 0.1
    assert blend_time(with_next, FALL) == 0.1 and blend_time(with_next, NATURAL_END, same_pose=True) == 0.0
    assert blend_time(PoseTiming.from_pose(pose(0, 9, next_pose=(1, 8, 0.01))), NATURAL_END) == 0.0
    with pytest.raises(ValueError, match="blend reason"):
        blend_time(plain, "idle")


def test_loop_exit_kinds():
    kinds = loop_exit_kind(np.array([0, 21, 22, 140, 150, 180, 24, 36, 219, 332]))
    assert list(kinds) == [LOOP_NEVER, LOOP_NEVER, LOOP_ON_GROUND, LOOP_NEVER, LOOP_NEVER, LOOP_ON_GROUND,
                           LOOP_ALWAYS, LOOP_ALWAYS, LOOP_NEVER, LOOP_ON_GROUND]
    assert list(leaves_loop(kinds[[0, 2, 2, 6]], np.array([True, True, False, False]))) == \
        [False, True, False, True]


# --- the per-tick clock ----------------------------------------------------------------

def run(table, i, ticks, dt=1 / 30, leave=False):
    p = np.array([i])
    t, lp = np.zeros(1), table.has_loop[p].copy()
    samples, finished_at = [], None
    for n in range(ticks):
        tick = table.advance(p, t, dt, lp, leave=np.array([leave]))
        samples.append(float(tick.sample_time[0]))
        t, lp = tick.time, tick.looping
        if tick.finished[0]:
            finished_at = n
            break
    return samples, finished_at


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 90))
def test_one_shot_pose_finishes_when_the_clock_reaches_end(n):
    table = TimingTable.build([PoseTiming.from_pose(pose(0, n - 1))])
    samples, fin = run(table, 0, 10 * n)
    assert fin == n - 2 and samples[-1] == pytest.approx((n - 2) / 30)  # shows t, then adds dt


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 20), st.integers(0, 20), st.integers(25, 40))
def test_loop_snaps_back_dropping_the_overshoot(a, b, n):
    ls, le = 1 + min(a, b), 1 + max(a, b)
    pt = PoseTiming.from_pose(pose(1, n, loop=(ls, le)))
    table = TimingTable.build([pt])
    t0, t1 = pt.loop_seconds
    samples, fin = run(table, 0, 200, dt=0.045)
    assert fin is None and max(samples) < t1 + 1e-9
    later = samples[len(samples) // 2:]
    assert min(later) >= t0 - 1e-9
    # each cycle restarts exactly at t(LoopStart): the overshoot is dropped
    if le > ls:
        assert sum(abs(s - t0) < 1e-12 for s in samples) >= 2
    else:
        assert all(abs(s - t0) < 1e-12 for s in later)              # a frame hold


def test_leaving_a_loop_plays_on_to_end():
    pt = PoseTiming.from_pose(pose(1, 40, loop=(5, 20)))
    table = TimingTable.build([pt])
    samples, fin = run(table, 0, 500, leave=True)
    assert fin == 38 and samples[-1] == pytest.approx(38 / 30)      # t(LoopEnd) then on to End
    tick = table.advance([0], [6 / 30], 1 / 30, [True], exit_now=[True])
    assert tick.time[0] == pytest.approx(19 / 30) and not tick.looping[0]


def test_tick_keys_and_frame_are_those_of_the_sample_time(real_poses):
    timings = [PoseTiming.from_pose(p) for p in real_poses["P0"] if not p.empty]
    table = TimingTable.build(timings)
    rng = np.random.default_rng(4)
    who = rng.integers(0, table.num_poses, 3000)
    t = rng.uniform(0, 1.1, 3000) * table.duration[who]
    t[::7] = table.key_times[table.offsets[who[::7]] + 1]            # exactly on keys too
    lp = table.has_loop[who] & (rng.random(3000) < 0.7)
    tick = table.advance(who, t, 1 / 30, lp)
    ka, kb, al = table.locate(who, tick.sample_time, lp)
    assert np.array_equal(tick.key_a, ka) and np.array_equal(tick.key_b, kb) and np.array_equal(tick.alpha, al)
    assert np.array_equal(tick.frame, table.frame_at(who, tick.sample_time))


@settings(max_examples=60, deadline=None)
@given(synthetic_poses(), st.lists(st.floats(-1, 5), min_size=1, max_size=20), st.booleans())
def test_the_locate_job_is_the_same_locator(p, ts, loop):
    """runtime's locate job and the clock give the same keys: one locator, one loop rule."""
    from meteor_anim.runtime.jobs import locate
    if loop:
        p.loop_start, p.loop_end = p.start, p.start + (p.end - p.start) // 2
    pt = PoseTiming.from_pose(p)
    t = np.clip(np.array(ts), 0, None)
    got = pt.locate(t)
    want = locate(pt.key_times, t, loop=pt.loop_seconds)
    assert all(np.array_equal(a, b) for a, b in zip(got, want))


def test_advance_refuses_bad_input():
    table = TimingTable.build([PoseTiming.from_pose(pose(0, 9))])
    with pytest.raises(ClockError, match="finite"):
        table.advance([0], [np.nan], 1 / 30, [False])
    with pytest.raises(ClockError, match=r"\[0, 1\)"):
        table.locate([1], [0.0])
    with pytest.raises(ClockError, match="dt"):
        table.advance([0], [0.0], -1.0, [False])


# --- limits ----------------------------------------------------------------------------

def test_huge_end_is_not_playable_in_bounded_memory(tmp_path):
    src = b"Pose 0 #huge\n{\n  source 1\n  Start 1\n  End 2147483647\n}\n"
    path = tmp_path / "huge.pos"
    path.write_bytes(posfmt.serialize(posfmt.parse(src)))
    p = posfmt.parse(path.read_bytes(), path).get(0)
    tracemalloc.start()
    try:
        with pytest.raises(NotPlayableError, match=f"pose 0: not playable: .*limit of {MAX_POSE_FRAMES}"):
            PoseTiming.from_pose(p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20
    with pytest.raises(NotPlayableError, match=r"not all in .*frames 1\.\.100"):
        PoseTiming.from_pose(pose(1, 200), source_frames=(1, 100), source="p0.amb")
    with pytest.raises(NotPlayableError, match="before Start"):
        PoseTiming.from_pose(pose(5, 4))


def test_huge_end_in_a_game_folder_is_refused_cleanly(data_dir, tmp_path):
    from meteor_anim.model.character import load_character
    from meteor_anim.model.clip import ClipError
    from meteor_anim.synthetic import make_game_folder
    folder = make_game_folder(data_dir, tmp_path / "game", characters=(0,), shared_frames=None)
    pos_path = folder / "P0.pos"
    pf = posfmt.parse(pos_path.read_bytes(), pos_path)
    pf.get(0).end = 2147483647
    pos_path.write_bytes(posfmt.serialize(pf))
    tracemalloc.start()
    try:
        ch = load_character(folder, 0, with_mesh=False)
        assert not ch.is_playable(ch.pose(0)) and ch.timing(ch.pose(0)) is None
        with pytest.raises(ClipError, match="pose 0 is not playable: 2147483647 frames"):
            ch.clip(0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 256 << 20


# --- real poses worked out by hand from the file text -----------------------------------
# (character, pose, duration in 1/30 s, loop frames, loop start/end in 1/30 s,
#  entry frame, entry frame after an attack, {frame: key time in 1/30 s})
HAND = [
    ("P0", 0, F(64), (1, 65), (0, 64), 1, 1, {33: F(32)}),            # no segments, loops whole
    ("P0", 80, F(9), (11461, 11461), (5, 5), 11456, 11456, {}),        # LoopStart == LoopEnd: a hold
    ("P0", 206, F(9) + F(20) / F("0.6"), None, None, 3738, 3738,       # second Action at 0.6
     {3747: F(9), 3748: F(9) + F(10, 6)}),
    ("P0", 224, F(53), None, None, 4325, 4325, {}),                   # Action from 4324: clamped
    ("P0", 221, F(59), (4155, 4185), (0, 30), 4155, 4155, {}),          # after attack 4170 > LoopStart
    ("P0", 271, F("50.75"), None, None, 10179, 10183,                  # overlapping Actions: first wins
     {10188: F(18), 10202: F(32), 10195: F(25)}),
    ("P0", 427, F(6), (13666, 13666), (0, 0), 13666, 13666, {}),       # Action 13667.. at 1.5
    ("P0", 446, F(304, 9), None, None, 12949, 12949,                   # 0.9, 1, 0.25, 0.45, then 1
     {12953: F(40, 9), 12958: F(40, 9) + 11}),
    ("P0", 471, F(38), None, None, 15193, 15210,                       # Blend from before Start
     {15215: F(17) + F(20, 3), 15220: F(27), 15225: F(31)}),
    ("P0", 516, F(9), (15610, 15610), (5, 5), 15605, 15605, {}),
    ("P0", 520, F(319, 15), None, None, 12597, 12600,                  # speeds 5, 3 (over 1), 1, 1.25, 1.5
     {12600: F(3, 5), 12612: F("4.6"), 12622: F("14.6"), 12627: F("18.6")}),
    ("P0", 565, F(69) * F(4, 5), None, None, 16777, 16790,             # whole-span Blend at 1.25
     {16805: F(28) * F(4, 5)}),
    ("P1", 140, F(90), (239, 282), (21, 64), 218, 218, {}),
    ("P1", 180, F(15), (674, 674), (0, 0), 674, 674, {}),
    ("P1", 35, F(4) / F("0.63"), None, None, 11610, 11610, {}),        # whole-span Action, skipped
]


@pytest.fixture(scope="module")
def real_poses():
    return {n: posfmt.parse(real_file(f"{n}.pos").read_bytes()) for n in ("P0", "P1")}


@pytest.mark.parametrize("row", HAND, ids=[f"{r[0]}-{r[1]}" for r in HAND])
def test_hand_worked_real_poses(real_poses, row):
    name, pid, dur, loop, loop_t, entry, entry_att, keys = row
    pt = PoseTiming.from_pose(real_poses[name].get(pid), 30)
    assert pt.duration == pytest.approx(float(dur) / 30, abs=1e-9)
    assert pt.loop == loop
    if loop_t is None:
        assert pt.loop_seconds is None
    else:
        assert pt.loop_seconds == pytest.approx((loop_t[0] / 30, loop_t[1] / 30), abs=1e-9)
    assert (pt.entry_frame, pt.entry_frame_after_attack) == (entry, entry_att)
    for frame, t in keys.items():
        assert pt.key_time(frame) == pytest.approx(float(t) / 30, abs=1e-9)


def test_worked_example_windows(real_poses):
    w = PoseTiming.from_pose(real_poses["P0"].get(271)).windows()
    assert w["attack"][0][:2] == pytest.approx([25 / 30, 27 / 30], abs=1e-6)
    assert w["attack"][0][2] == ["bau_R_Forearm", "bau_R_UpperArm", "bau_R_Hand", "bau_Spine1", "weapon"]
    assert w["next_pose"] == pytest.approx([12 / 30, 37 / 30], abs=1e-6)
    assert w["blend"] == [pytest.approx([0, 8 / 30], abs=1e-6), pytest.approx([32 / 30, 50.75 / 30], abs=1e-6)]
    assert w["drag"] is None


# --- an independent re-implementation from docs/timing.md -------------------------------

class Ref:
    """docs/timing.md, re-read line by line; plain Python, no project clock."""

    def __init__(self, p, fps=30.0):
        self.s, self.e = p.start, p.end
        self.segs = [(x.kind, x.start, x.end, x.speed) for x in p.segments]
        self.k = [0.0]
        for i in range(self.s + 1, self.e + 1):
            sp = 1.0
            for _, a, b, v in self.segs:
                if a <= i <= b:
                    sp = v if v else 1.0
                    break
            self.k.append(self.k[-1] + (1.0 / fps) / sp)
        ls, le = p.loop_start, p.loop_end
        if ls is not None and ls < self.s:
            ls = self.s
        self.loop = (ls, le) if ls and le else None
        self.attack = bool(p.attacks)
        self.attacks = [(self.t(a.start), self.t(a.end)) for a in p.attacks]
        self.next = p.next_poses[-1] if p.next_poses else None
        self.drag = p.drags[-1] if p.drags else None

    def t(self, frame):
        return self.k[min(max(frame, self.s), self.e) - self.s]

    def entry(self, after_attack):
        seg = None
        if self.segs:
            seg = self.segs[0]
            if after_attack:
                seg = next((x for x in self.segs if (x[1], x[2]) != (self.s, self.e)), None)
        if seg is None:
            f = self.s
        elif seg[0] == "blend":
            f = seg[2] if after_attack else seg[1]
        else:
            f = seg[1] if after_attack else self.s
        f = min(max(f, self.s), self.e)
        return min(f, self.loop[0]) if self.loop else f

    def frame(self, t):
        below = sum(1 for x in self.k if x < t)
        return min(self.s + max(1, below), self.e)

    def decide(self, f):
        for kind, a, b, _ in self.segs:
            if kind != "blend":
                continue
            if a <= f <= b:
                return NOW
            if f < a:
                return AT_BLEND
        return AT_END if (self.attack or self.next is not None) else NOW


@pytest.mark.parametrize("name", ["P0", "P1"])
def test_whole_pos_matches_independent_reimplementation(real_poses, name):
    timings, refs = [], []
    for p in real_poses[name]:
        if p.empty:
            continue
        pt, ref = PoseTiming.from_pose(p), Ref(p)
        assert np.allclose(pt.key_times, ref.k, rtol=0, atol=1e-9), p.id
        assert pt.duration == pytest.approx(ref.k[-1], abs=1e-9)
        assert pt.loop == ref.loop, p.id
        if ref.loop:
            assert pt.loop_seconds == pytest.approx((ref.t(ref.loop[0]), ref.t(ref.loop[1])), abs=1e-9)
        assert (pt.entry_frame, pt.entry_frame_after_attack) == (ref.entry(False), ref.entry(True)), p.id
        assert np.allclose(np.array([(a.t0, a.t1) for a in pt.attacks]).reshape(-1, 2),
                           np.array(ref.attacks).reshape(-1, 2), rtol=0, atol=1e-9)
        if ref.drag is None:
            assert pt.drag_seconds is None
        else:
            assert pt.drag_seconds == pytest.approx((ref.t(ref.drag.start), ref.t(ref.drag.end)), abs=1e-9)
        frames = range(pt.start - 2, pt.end + 3)
        assert [pt.decide(f) for f in frames] == [ref.decide(f) for f in frames], p.id
        if ref.next is not None:
            assert [pt.input_open(f) for f in frames] == [ref.next.start < f < ref.next.end for f in frames]
        # either side of each key (at a key itself two float sums may differ in the last bit)
        ts = sorted({x + d for x in ref.k for d in (-1e-7, 1e-7) if x + d >= 0}
                    | {(a + b) / 2 for a, b in zip(ref.k, ref.k[1:])})
        assert list(pt.frame_at(np.array(ts))) == [ref.frame(t) for t in ts], p.id
        timings.append(pt)
        refs.append(ref)
    assert len(timings) >= 470
    # the arrays of the table agree with the per-pose answers, for every pose at once
    table = TimingTable.build(timings)
    idx = np.repeat(np.arange(len(timings)), 7)
    rng = np.random.default_rng(9)
    t = rng.uniform(-0.1, 1.2, len(idx)) * table.duration[idx]
    frames = np.concatenate([[r.frame(x) for x in t[i * 7:(i + 1) * 7]] for i, r in enumerate(refs)])
    assert np.array_equal(table.frame_at(idx, np.clip(t, 0, None)), frames)
    codes = table.decide(idx, frames)
    assert [DECISIONS[c] for c in codes] == [refs[i].decide(f) for i, f in zip(idx, frames)]
    att = table.attack_at(idx, t)
    assert list(att) == [timings[i].attack_at(x) for i, x in zip(idx, t)]
    ka, kb, alpha = table.locate(idx, t, looping=False)
    tt = np.clip(t, 0, table.duration[idx])
    got = (1 - alpha) * table.key_times[ka] + alpha * table.key_times[kb]
    assert np.allclose(got, tt, atol=1e-5)


def test_unchecked_cores_answer_as_the_checked_methods(real_poses):
    """The action player calls the ``_..._unchecked`` cores on arrays it owns; they must give
    the public methods' answers bit for bit (the public method is checks + the core)."""
    timings = [PoseTiming.from_pose(p) for p in real_poses["P0"] if not p.empty]
    table = TimingTable.build(timings)
    rng = np.random.default_rng(11)
    n = 4000
    who = rng.integers(0, table.num_poses, n).astype(np.int64)
    t = rng.uniform(-0.05, 1.2, n) * table.duration[who]
    t[::5] = table.key_times[table.offsets[who[::5]]]                 # exactly on keys
    t[1::9] = table.loop_times[who[1::9], 1]                          # exactly at LoopEnd
    lp = table.has_loop[who] & (rng.random(n) < 0.8)
    lv, ex = rng.random(n) < 0.5, rng.random(n) < 0.1
    same = lambda a, b: all(np.array_equal(x, y) and x.dtype == y.dtype for x, y in zip(a, b))  # noqa: E731
    assert same(table._locate_unchecked(who, t, lp), table.locate(who, t, lp))
    assert same(table._locate_unchecked(who, t), table.locate(who, t))
    for tt in (t, np.clip(t, 0, None), t + 0.3):               # times before 0, past LoopEnd, past End
        for ww in (who, who[:50]):                               # many queries are searched sorted, few not
            assert same(table._locate_frame_unchecked(ww, tt[:ww.size], lp[:ww.size]),
                        (*table.locate(ww, tt[:ww.size], lp[:ww.size]), table.frame_at(ww, tt[:ww.size])))
    for leave, exit_now in ((None, None), (lv, None), (None, ex), (lv, ex)):
        tick = table.advance(who, t, 1 / 30, lp, leave, exit_now)
        step = table._step_unchecked(who, t, 1 / 30, lp, leave, exit_now)
        assert same(step, (tick.time, tick.looping, tick.finished, tick.loop_end))
    # attack_at's core looks only at poses with Attack blocks: the whole-array rule agrees
    tt = t[:, None]
    on = table.attack_valid[who] & (table.attack_times[who, :, 0] <= tt) & (tt <= table.attack_times[who, :, 1])
    assert np.array_equal(table.attack_at(who, t), np.where(on.any(axis=-1), np.argmax(on, axis=-1), -1))
    assert table.attack_at(int(who[0]), float(t[0])) == table.attack_at(who[:1], t[:1])[0]   # scalars too
    f = table.frame_at(who, np.clip(t, 0, None))
    assert np.array_equal(table._input_open_unchecked(who, f), table.input_open(who, f))
    assert np.array_equal(table._decide_unchecked(who, f), table.decide(who, f))
    aa, blend = rng.random(n) < 0.5, rng.choice([0.0, 0.005, 0.1, 0.3], n)
    assert np.array_equal(table._start_time_unchecked(who, aa, blend), table.start_time(who, aa, blend))
    assert np.array_equal(table._entry_unchecked(who, aa), table.entry(who, aa))


def test_checked_methods_keep_refusing_what_the_cores_do_not_check():
    table = TimingTable.build([PoseTiming.from_pose(pose(0, 9, loop=(2, 5)))])
    for call in (lambda: table.wrap([0], [np.inf]), lambda: table.frame_at([0], [np.nan]),
                 lambda: table.attack_at([0], [np.nan]), lambda: table.start_time([0], [False], [np.nan])):
        with pytest.raises(ClockError, match="finite"):
            call()
    for call in (lambda: table.locate([-1], [0.0]), lambda: table.input_open([1], [3]),
                 lambda: table.decide([5], [3]), lambda: table.entry([2], [False])):
        with pytest.raises(ClockError, match=r"\[0, 1\)"):
            call()
    with pytest.raises(ClockError, match="integers"):
        table.advance([0.5], [0.0], 1 / 30, [False])
    with pytest.raises(ClockError, match="does not match"):
        table.advance([0, 0], [0.0, 0.1, 0.2], 1 / 30, [False])
