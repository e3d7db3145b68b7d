"""The action player on the real characters: P0/P1's own poses (their own .amb) and, with a
synthetic character.amb made by our writers, every other pose of their real pose tables."""
from __future__ import annotations

from typing import Dict, Tuple

import numpy as np
import pytest

from meteor_anim.model.character import Character, load_character
from meteor_anim.play import ActionPlayer, Crowd, PoseTable
from meteor_anim.runtime import jobs

DT = 1.0 / 30.0
_CACHE: Dict[Tuple[str, int], Tuple[Character, PoseTable]] = {}


def _load(folder, number: int) -> Tuple[Character, PoseTable]:
    key = (str(folder), number)
    if key not in _CACHE:
        ch = load_character(folder, number, with_mesh=False)
        _CACHE[key] = (ch, PoseTable.build(ch))
    return _CACHE[key]


@pytest.fixture(scope="module", params=[0, 1])
def real(request, synth_folder):
    """(character, table) of real P0 / P1 with the synthetic character.amb."""
    return _load(synth_folder, request.param)


@pytest.fixture(scope="module", params=[0, 1])
def own(request, chars_dir):
    """(character, table) of real P0 / P1 from the game's files alone (own .amb poses)."""
    return _load(chars_dir, request.param)


def test_own_poses_chain_through_links_to_idle(own) -> None:
    ch, tb = own
    linked = [p for p in ch.playable_poses() if p.link and tb.has(p.link)]
    assert linked, "P0/P1 have playable poses with a link"
    for p in linked:
        pl = ActionPlayer(ch, table=tb)
        pl.play(p.id, blend=0)
        seen, blends = [], []
        for _ in range(int((tb.timing(tb.index_of(p.id)).duration + 4) / DT)):
            for e in pl.update(DT):
                if e.kind == "pose_started":
                    seen.append(e.pose)
                    blends.append(e.info["blend"])
        assert seen[0] == p.id and seen[1] == p.link           # the link wins at the natural end
        out = tb.timing(tb.index_of(p.id))
        want = out.next_pose.time if out.next_pose else 0.1
        assert blends[1] == pytest.approx(want if want > 0.01 else 0.0)


def _loops_never_step_back(ch, tb) -> int:
    """Every looping pose (up to 40), two cycles: the wrap tick moves no more than the largest
    other tick (the naive difference would jump back by the loop's whole travel).  Returns
    how many of them moved at all."""
    moving = 0
    for p in [q for q in ch.playable_poses() if q.loop_start and q.loop_end][:40]:
        pl = ActionPlayer(ch, table=tb, loop="forever")
        pl.play(p.id, blend=0)
        pt = tb.timing(tb.index_of(p.id))
        ls, le = pt.loop_seconds
        if le - ls < 3 * DT:
            continue
        steps, wrap_steps = [], []
        prev = pl.position
        for _ in range(int((le + 2 * (le - ls)) / DT) + 2):
            ev = pl.update(DT)
            step = np.linalg.norm(pl.position - prev)
            prev = pl.position
            (wrap_steps if any(e.kind == "loop_wrapped" for e in ev) else steps).append(step)
        assert wrap_steps, p.id
        assert max(wrap_steps) <= 1.5 * max(steps) + 1e-6, p.id
        moving += max(steps) > 1e-3
    return moving


def test_own_loops_never_step_back_at_the_wrap(own) -> None:
    _loops_never_step_back(*own)


def test_source0_loops_never_step_back_at_the_wrap(real) -> None:
    assert _loops_never_step_back(*real) > 5          # the synthetic d_base travels in every source-0 pose


def test_real_attack_windows_fire_at_the_clock_key_times(real) -> None:
    ch, tb = real
    poses = [p for p in ch.playable_poses() if len(p.attacks) == 1 and not (p.loop_start and p.loop_end)][:25]
    for p in poses:
        pt = tb.timing(tb.index_of(p.id))
        pl = ActionPlayer(ch, table=tb)
        pl.play(p.id, blend=0)
        t0 = pl.time
        first: Dict[str, float] = {}
        for _ in range(int(pt.duration / DT) + 3):
            for e in pl.update(DT):
                if e.pose == p.id:
                    first.setdefault(e.kind, e.t)
        a = pt.attacks[0]
        # the clock is shown one tick late (P 929-930): clock time x is at t0 + DT + x; the pose
        # ends on the tick whose clock, after its + dt, reaches End (P 844-846), and its windows
        # close then
        shown = t0 + DT
        end = t0 + np.ceil(pt.duration / DT - 1e-6) * DT
        assert first["attack_on"] == pytest.approx(shown + a.t0, abs=1e-9), p.id
        assert first["attack_off"] == pytest.approx(min(shown + a.t1, end), abs=1e-9), p.id
        assert first["pose_finished"] == pytest.approx(end, abs=1e-9), p.id
        if pt.next_pose_seconds and pt.next_pose_seconds[0] > 0:
            assert first["next_pose_open"] == pytest.approx(shown + pt.next_pose_seconds[0], abs=1e-9), p.id


def test_real_queued_move_cuts_in_at_the_first_blend_frame(real) -> None:
    ch, tb = real
    checked = 0
    for p in ch.playable_poses():
        pt = tb.timing(tb.index_of(p.id))
        if not (pt.next_pose and pt.blends and not pt.loop):
            continue
        later = [b for b in pt.blends if b[0] > pt.next_pose.start + 1 and b[0] < pt.next_pose.end]
        if not later:
            continue
        pl = ActionPlayer(ch, table=tb)
        pl.play(p.id, blend=0)
        while pl.pose == p.id and not pt.input_open(pl.frame):
            pl.update(DT)
        if pl.pose != p.id or pt.decide(pl.frame) != "at_blend":
            continue
        assert pl.queue(0)
        frames = []
        while pl.pose == p.id:
            frames.append(pl.frame)
            pl.update(DT)
        lo = later[0][0]
        assert all(f < lo for f in frames), p.id                       # never before the Blend segment
        assert pt.frame_at(pl.crowd.table.timing(tb.index_of(p.id)).key_time(min(lo, pt.end))) >= lo
        checked += 1
        if checked >= 15:
            break
    assert checked >= 5


def test_real_crowd_equals_players(real) -> None:
    ch, tb = real
    rng = np.random.default_rng(2)
    ids = tb.pose_ids
    n = 24
    # bit for bit on one backend (docs/player.md: the poses of the two backends differ by float32
    # rounding, and a crowd of 24 may load numba where a player of one stays on numpy)
    with jobs.use_backend("numpy"):
        _crowd_equals_players(ch, tb, rng, ids, n)


def _crowd_equals_players(ch, tb, rng, ids, n) -> None:
    crowd = Crowd(ch, n, table=tb, mode="crossfade")
    players = [ActionPlayer(ch, table=tb, mode="crossfade") for _ in range(n)]
    for k in range(60):
        if k % 10 == 0:
            poses = rng.choice(ids, n)
            crowd.play(poses, np.arange(n), blend=0.15)
            for i, pl in enumerate(players):
                pl.play(int(poses[i]), blend=0.15)
        if k % 10 == 5:
            q = int(rng.choice(ids))
            crowd.queue(q)
            for pl in players:
                pl.queue(q)
        crowd.update(DT)
        for pl in players:
            pl.update(DT)
    for i, pl in enumerate(players):
        assert pl.pose == crowd.pose_ids[i] and pl.frame == crowd.frame[i]
        assert np.array_equal(pl.position, crowd.position[i])
        assert np.array_equal(pl.local_rot, crowd.local_rot[i])


def test_start_states_are_the_clocks_answers(real) -> None:
    """PoseTable.starts (what the crowd gathers when ~40 poses start a tick) holds, for every
    real pose, exactly what the clock's own calls answer for a new pose after a non-attack or
    an attack, cut or blended."""
    _, tb = real
    ck, st = tb.clock, tb.starts
    p = np.arange(tb.num_poses)
    for aa in (False, True):
        for blend in (0.0, 0.005, 0.1, 0.4):
            real_blend = int(blend > 0.01)
            t = ck.start_time(p, np.full(p.size, aa), np.full(p.size, blend))
            ka, kb, al = ck.locate(p, t, ck.has_loop)
            assert np.array_equal(st.time[:, int(aa), real_blend], t)
            assert np.array_equal(st.key_a[:, int(aa), real_blend], ka)
            assert np.array_equal(st.key_b[:, int(aa), real_blend], kb)
            assert np.array_equal(st.alpha[:, int(aa), real_blend], al) and st.alpha.dtype == np.float32
            assert np.array_equal(st.frame[:, int(aa), real_blend], ck.frame_at(p, t))
            a = tb.track[ka]
            assert np.array_equal(st.track[:, int(aa), real_blend], a + al.astype(np.float64)[:, None] * (tb.track[kb] - a))
    assert (st.time[:, :, 0] == 0.0).all()               # a cut starts at the pose's first key
