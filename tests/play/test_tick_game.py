"""The player, tick for tick, against an independent model of the remake's per-frame code
(tests/play/remake_model.py) on real P0 chains (METEOR_DATA, with the synthetic
character.amb so every source-0 pose plays): pose, blending, clock, frame, attack and
NextPose windows and the pose events of every tick, at dt 1/30, 1/60 and 0.013."""
from __future__ import annotations

from typing import Any, Callable, Dict, List, Optional, Tuple

import pytest

from meteor_anim.model import input_gate as G
from meteor_anim.model.character import Character, load_character
from meteor_anim.play import Crowd, PoseTable

from .remake_model import Remake, RPose

DTS = (1.0 / 30.0, 1.0 / 60.0, 0.013)
_CACHE: Dict[str, Tuple[Character, PoseTable, Dict[int, RPose]]] = {}

#: what a scenario does after each tick: (pose shown, tick) -> [("play" | "press", pose id)]
Policy = Callable[[int, int], List[Tuple[str, int]]]


def _character(folder, number: int) -> Tuple[Character, PoseTable, Dict[int, RPose]]:
    key = f"{folder}:{number}"
    if key not in _CACHE:
        ch = load_character(folder, number, with_mesh=False)
        tb = PoseTable.build(ch)
        rposes = {int(i): RPose(ch.pose(int(i)), ch.clip(int(i)).fps) for i in tb.pose_ids}
        _CACHE[key] = (ch, tb, rposes)
    return _CACHE[key]


@pytest.fixture(scope="module")
def p0(synth_folder) -> Tuple[Character, PoseTable, Dict[int, RPose]]:
    return _character(synth_folder, 0)


@pytest.fixture(scope="module", params=[0, 1])
def p01(request, synth_folder) -> Tuple[Character, PoseTable, Dict[int, RPose]]:
    return _character(synth_folder, request.param)


def _crowd_state(cr: Crowd) -> Dict[str, Any]:
    return {"pose": int(cr.pose_ids[0]), "blending": bool(cr.blending[0]), "frame": int(cr.frame[0]),
            "clock": float(cr.clock[0]), "attack": int(cr.attack[0]), "next_open": bool(cr.next_open[0])}


def _crowd_events(cr: Crowd, rec) -> List[Tuple[str, int, Any]]:
    out = []
    for e in cr.events(0, rec):
        if e.kind == "pose_started":
            out.append(("pose_started", e.pose, round(e.info["blend"], 9)))
        elif e.kind == "pose_finished" and not e.info["interrupted"]:
            out.append(("pose_finished", e.pose, None))
        elif e.kind in ("blend_done", "loop_wrapped"):
            out.append((e.kind, e.pose, None))
    return out


def run_both(p0, dt: float, ticks: int, policy: Policy, hits: Optional[Dict[int, float]] = None,
             **options: Any) -> List[Dict[str, Any]]:
    """Play a scenario on the crowd and on the remake model; assert every tick agrees;
    returns the ticks (state, events, answers of the presses).  ``hits``: a play of these
    poses comes with a stun of that many seconds (a hit's LockTime, MU 2541-2737)."""
    ch, tb, rposes = p0
    cr = Crowd(ch, 1, table=tb, **options)
    rm = Remake(rposes)
    out: List[Dict[str, Any]] = []
    for k in range(ticks):
        if k:
            rec = cr.update(dt)
            rm.frame(dt)
            ev_c = _crowd_events(cr, rec)
        else:
            ev_c = []
        answers: List[Tuple[str, str]] = []
        for what, pose in policy(int(cr.pose_ids[0]), k):
            if what == "play":
                cr.play(pose)
                rm.change_action(pose, 0.0)
                if hits and pose in hits:
                    cr.set_stun(hits[pose])
                    rm.straight = hits[pose]
            else:
                why = cr.accepts(0)[0]
                took = bool(cr.queue(pose, 0)[0])
                assert took == (why == G.OK)
                answers.append((G.REASONS[int(why)], rm.press(pose)))
        ev_c += _crowd_events(cr, cr.take_events())
        want, got = rm.state(), _crowd_state(cr)
        ev_r, rm.events = rm.events, []
        ctx = f"dt {dt:g}, tick {k}"
        assert got["clock"] == pytest.approx(want.pop("clock"), abs=1e-7), (ctx, got, want)
        got.pop("clock")
        assert got == want, ctx
        assert ev_c == ev_r, ctx
        for mine, game in answers:
            assert mine == game, ctx
        out.append({**got, "clock": float(cr.clock[0]), "events": ev_c, "answers": answers,
                    "t": cr.time, "stun": float(cr.stun[0])})
    return out


def _starts(ticks: List[Dict[str, Any]], pose: int) -> List[int]:
    return [k for k, t in enumerate(ticks) for e in t["events"] if e[0] == "pose_started" and e[1] == pose]


def combo(pose: int, tick: int) -> List[Tuple[str, int]]:
    """295 on the first tick, then each next hit pressed on every tick of the one before."""
    if tick == 0:
        return [("play", 295)]
    return {295: [("press", 296)], 296: [("press", 297)]}.get(pose, [])


@pytest.mark.parametrize("dt", DTS)
def test_three_hit_combo_tick_for_tick(p0, dt) -> None:
    ticks = run_both(p0, dt, int(4.0 / dt), combo)
    if dt == DTS[0]:
        # the numbers for the game: 17 / 37 / 98 (the old player: 16 / 34 / 94)
        assert (_starts(ticks, 296)[0], _starts(ticks, 297)[0], _starts(ticks, 0)[-1]) == (17, 37, 98)


@pytest.mark.parametrize("dt", DTS)
def test_pose_295_window_opens_on_the_frame_shown(p0, dt) -> None:
    ticks = run_both(p0, dt, int(1.2 / dt), lambda pose, k: [("play", 295)] if k == 0 else [])
    first = next(k for k, t in enumerate(ticks) if t["next_open"] and t["pose"] == 295)
    # NextPose 5757..5777 opens when the frame shown is 5758 (shown clock 0.2 s, frame 5758's
    # interval 0.183..0.217 s), one tick after the clock got there: at 0.233 s of the 30 fps game
    assert ticks[first]["frame"] == 5758
    assert ticks[first]["t"] == pytest.approx(ticks[first]["clock"] + dt, abs=1e-9)
    if dt == DTS[0]:
        assert ticks[first]["clock"] == pytest.approx(0.2, abs=1e-9)
        assert first == 7 and ticks[first]["t"] == pytest.approx(0.2333333, abs=1e-6)


@pytest.mark.parametrize("dt", DTS)
@pytest.mark.parametrize("hurt", [95, 218])
def test_hurt_and_boomerang_poses_refuse_queued_moves(p0, dt, hurt) -> None:
    ticks = run_both(p0, dt, int(1.0 / dt),
                     lambda pose, k: [("play", hurt)] if k == 0 else [("press", 295)] if pose == hurt else [])
    answers = [a for t in ticks if t["pose"] == hurt for a, _ in t["answers"]]
    assert answers and set(answers) == {"pose_refuses"}
    ch, tb, _ = p0                                  # the event says why
    cr = Crowd(ch, 1, table=tb)
    cr.play(hurt)
    cr.update(dt)
    cr.queue(295)
    ev = [e for e in cr.events(0, cr.take_events()) if e.kind == "queue_refused"]
    assert ev and ev[0].info == {"queued": 295, "reason": "pose_refuses"}
    assert 295 not in [t["pose"] for t in ticks]


@pytest.mark.parametrize("dt", DTS)
def test_struggle_113_stuns_then_accepts_and_never_ends(p0, dt) -> None:
    def policy(pose: int, k: int) -> List[Tuple[str, int]]:
        if k == 0:
            return [("play", 113)]
        return [("press", 0)] if k % 7 == 0 and pose == 113 else []
    ticks = run_both(p0, dt, int(0.9 / dt), policy)
    answers = [a for t in ticks for a, _ in t["answers"]]
    assert answers[0] == "stunned" and "ok" in answers     # refused during the 0.32 s, then taken
    first_ok = next(k for k, t in enumerate(ticks) if ("ok", "ok") in t["answers"])
    assert ticks[first_ok - 1]["stun"] <= 0.0 or any(a == ("stunned", "stunned") for a in ticks[first_ok - 7]["answers"])
    # alone, 113 never ends
    alone = run_both(p0, dt, int(5.0 / dt), lambda pose, k: [("play", 113)] if k == 0 else [])
    assert {t["pose"] for t in alone} == {113} and not any(e[0] == "pose_finished" for t in alone for e in t["events"])


@pytest.mark.parametrize("dt", DTS)
def test_hurt_95_links_to_struggle_and_stays(p0, dt) -> None:
    ticks = run_both(p0, dt, int(2.0 / dt), lambda pose, k: [("play", 95)] if k == 0 else [])
    assert ticks[-1]["pose"] == 113


@pytest.mark.parametrize("dt", DTS)
def test_a_move_queued_in_526_is_swallowed(p0, dt) -> None:
    def policy(pose: int, k: int) -> List[Tuple[str, int]]:
        return [("play", 526)] if k == 0 else [("press", 295)] if pose == 526 else []
    ticks = run_both(p0, dt, int(1.5 / dt), policy)
    end = next(k for k, t in enumerate(ticks) if ("pose_finished", 526, None) in t["events"])
    started = [e[1] for e in ticks[end]["events"] if e[0] == "pose_started"]
    assert started == [295, 0]                  # 295 starts and is replaced by idle in the same tick
    assert ticks[end]["pose"] == 0 and 295 not in [t["pose"] for t in ticks]


def test_taking_the_swallowed_move_is_an_option(p0) -> None:
    ch, tb, _ = p0
    cr = Crowd(ch, 1, table=tb, swallow="take")
    cr.play(526)
    seen = []
    for _ in range(90):
        cr.update(1 / 30)
        seen.append(int(cr.pose_ids[0]))
        if cr.pose_ids[0] == 526:
            assert cr.queue(295)[0]
    after = seen[seen.index(526):]
    first_other = next(p for p in after if p != 526)
    assert first_other == 295 and after.count(295) > 10     # it plays instead of being replaced


@pytest.mark.parametrize("dt", DTS)
def test_replay_cuts_even_with_a_blend_and_asked_keeps_it(p0, dt) -> None:
    ch, tb, _ = p0
    for replay, want in (("game", 0.0), ("asked", 0.2)):
        cr = Crowd(ch, 1, table=tb, replay=replay)
        cr.play(295, blend=0)
        for _ in range(5):
            cr.update(dt)
        cr.play(295, blend=0.2)
        ev = [e for e in cr.events(0, cr.take_events()) if e.kind == "pose_started"]
        assert ev[-1].info["blend"] == pytest.approx(want)
        assert bool(cr.blending[0]) == (want > 0)


def test_a_blend_lasts_one_hold_frame_more(p0) -> None:
    """0.15 s from 295 into 296 at 30 ticks/s: 5 blend ticks, 1 hold tick at the entry frame,
    then the clock runs from the entry frame (P 949-952, 996-999)."""
    ticks = run_both(p0, 1 / 30, 40, combo)
    s = _starts(ticks, 296)[0]
    blends = [t["blending"] for t in ticks[s + 1:s + 8]]
    assert blends == [True] * 5 + [False, False]
    entry = ticks[s]["clock"]
    assert [t["clock"] for t in ticks[s + 1:s + 8]] == pytest.approx([entry] * 7)     # shown at entry on s+7
    assert ticks[s + 8]["clock"] == pytest.approx(entry + 1 / 30)


@pytest.mark.parametrize("dt", DTS)
@pytest.mark.parametrize("stun", [0.0, 0.2, 0.45])
def test_a_stun_holds_the_hurt_pose_loop_then_lets_go(p0, dt, stun) -> None:
    """Hurt 91 (a hold loop at its End) hit with a stun (LockTime, MU 2574: the attack's
    TargetValue): it holds from its first LoopEnd until the stun has counted down
    (P 819-828, 1124-1128), refusing moves (MC 1932), then ends into idle."""
    def policy(pose: int, k: int) -> List[Tuple[str, int]]:
        return [("play", 91)] if k == 0 else [("press", 295)] if pose == 91 else []
    ticks = run_both(p0, dt, int(1.5 / dt), policy, hits={91: stun})
    held = [t for t in ticks if t["pose"] == 91]
    hold = sum(dt for t in held if t["frame"] == 1720)
    answers = [a for t in held for a, _ in t["answers"]]
    if stun == 0.0:
        assert hold < 0.1 and set(answers) == {"pose_refuses"}
    else:                                # stunned first, then a hurt pose refusing till its end
        assert hold >= stun - 1e-9 and answers[0] == "stunned" and set(answers) == {"stunned", "pose_refuses"}
    assert ticks[-1]["pose"] == 0 and ticks[-1]["stun"] <= 0.0


def _follow_ups(tb: PoseTable) -> List[Tuple[int, int]]:
    """(pose, next move) pairs of real P0 chains: each pose with NextPose whose id + 1 plays."""
    ck, ids = tb.clock, [int(i) for i in tb.pose_ids]
    have = set(ids)
    return [(i, i + 1) for k, i in enumerate(ids) if ck.has_next[k] and i + 1 in have and i >= 200][::6][:14]


@pytest.mark.parametrize("dt", DTS)
@pytest.mark.parametrize("every", [1, 4, 9])
def test_real_chains_pressed_early_late_and_on_time(p01, dt, every) -> None:
    """Many real P0 and P1 chains, the next move pressed every ``every`` ticks from the start
    (too early, in the window, too late, past the last Blend): tick for tick as the remake."""
    p0 = p01
    _, tb, _ = p0
    pairs = _follow_ups(tb)
    assert len(pairs) >= 10
    for a, b in pairs:
        def policy(pose: int, k: int, a: int = a, b: int = b) -> List[Tuple[str, int]]:
            return [("play", a)] if k == 0 else [("press", b)] if pose == a and k % every == 0 else []
        run_both(p0, dt, int(2.5 / dt), policy)
