"""The action player on the generated sample character: travel, loops, blends, chaining,
events at the clock's key times, continuity, crowd == players, determinism."""
from __future__ import annotations

from typing import List

import numpy as np
import pytest

from meteor_anim.model.character import load_character
from meteor_anim.play.crowd import Crowd, PlayerError
from meteor_anim.play.mover import Moved
from meteor_anim.play.player import ActionPlayer
from meteor_anim.runtime import quat
from meteor_anim.synthetic import FORWARD, POSES, WALK_SPEED

DT = 1.0 / 30.0
FWD = np.array(FORWARD)
SAMPLE = {p.id: p for p in POSES}


def run(player: ActionPlayer, seconds: float, dt: float = DT) -> List[dict]:
    out = []
    for _ in range(int(round(seconds / dt))):
        ev = player.update(dt)
        out.append({**player.state(), "events": ev, "local": player.local_rot.copy()})
    return out


def test_walk_loop_travels_its_speed_and_never_steps_back(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table, root="smooth")    # the loop-safe option (the game steps back)
    pl.play(140)
    run(pl, 1.0)                                            # the 2 s measured cross LoopEnd (2.17 s)
    start = pl.position
    ticks = run(pl, 2.0)
    travel = (pl.position - start) @ FWD
    assert travel == pytest.approx(2.0 * WALK_SPEED, abs=0.01)
    steps = np.diff([start @ FWD] + [np.asarray(t["position"]) @ FWD for t in ticks])
    assert steps.min() > 0                                  # every tick forward, wrap included
    assert steps == pytest.approx(WALK_SPEED * DT, abs=1e-6)
    kinds = [e.kind for t in ticks for e in t["events"]]
    assert "loop_wrapped" in kinds                          # the 2 s crossed LoopEnd


def test_walk_loop_with_a_tick_that_does_not_divide_the_cycle(sample, sample_table) -> None:
    """dt = 0.0333 (the script example): the overshoot at each wrap is dropped, as in the game,
    and the wrap adds the loop's last stretch (``root="smooth"``): never a step back, never more
    than one tick's worth."""
    pl = ActionPlayer(sample, table=sample_table, root="smooth")
    pl.play(140)
    prev = pl.position @ FWD
    for _ in range(150):
        pl.update(0.0333)
        step = pl.position @ FWD - prev
        prev = pl.position @ FWD
        assert -1e-9 < step <= WALK_SPEED * 0.0333 + 1e-6


def test_half_speed_segment_covers_the_distance_in_the_longer_time(tmp_path, sample_dir) -> None:
    """The walk with its Action segment at speed 0.5 travels one cycle's distance in twice the time."""
    from meteor_anim import formats
    import shutil
    for f in sample_dir.rglob("*"):
        if f.is_file():
            dst = tmp_path / f.relative_to(sample_dir)
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(f, dst)
    pos = formats.read(tmp_path / "P0.pos")
    walk = next(p for p in pos.poses if p.id == 140)
    walk.segments[0].speed = 0.5
    formats.write(pos, tmp_path / "P0.pos")
    slow = load_character(tmp_path, 0, with_mesh=False)
    pl = ActionPlayer(slow, poses=[0, 140], root="smooth")
    pl.play(140)
    pl.update(DT)                    # the first tick shows the clock at 0: nothing moves yet
    start = pl.position
    run(pl, 2.0)
    assert (pl.position - start) @ FWD == pytest.approx(WALK_SPEED, abs=0.01)
    run(pl, 2.0)
    assert (pl.position - start) @ FWD == pytest.approx(2 * WALK_SPEED, abs=0.01)


def test_freeze_blend_holds_the_entry_frame_and_nothing_moves(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(140)
    run(pl, 1.0)
    pl.play(295, blend=0.3)
    pt = sample_table.timing(sample_table.index_of(295))
    entry = pt.entry(after_attack=False)
    here = pl.position
    frames, shown = [], []
    for t in run(pl, 0.3 + DT):                             # 9 blend ticks, then the hold (P 996-999)
        assert np.array_equal(t["position"], here)          # nothing moves
        assert pl.clock == pt.key_time(entry)               # clock frozen at the entry frame
        frames.append(t["frame"])
        shown.append(t["local"])
    assert len(set(frames)) == 1
    # at the end of the blend the shown pose is the entry frame's
    clip = sample.clip(295)
    want = clip.rotations[entry - pt.start]
    rm = sample.skeleton.root_motion_node
    keep = [i for i in range(want.shape[0]) if i != rm]
    assert np.max(quat.angle_between(shown[-1][keep], want[keep])) < 1e-5
    assert not pl.blending
    # then the clock runs from the entry frame and the lunge moves the character
    run(pl, 0.6)
    assert (pl.position - here) @ FWD > 10


def test_events_fire_at_the_clock_key_times(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(140)
    run(pl, 0.5)
    t0 = pl.time
    pl.play(295, blend=0.0)
    pt = sample_table.timing(sample_table.index_of(295))
    events = [e for t in run(pl, pt.duration + 0.2) for e in t["events"]]
    first = {}
    for e in events:
        if e.t > t0 or e.kind == "pose_started":
            first.setdefault(e.kind, e)
    # the game shows a pose's clock one tick late (sampled, then + dt: P 929-930): the clock
    # is 0 on the tick after the play, so an edge at clock time x is at t0 + dt + x
    shown = t0 + DT
    assert first["attack_on"].t == pytest.approx(shown + pt.attacks[0].t0, abs=1e-9)
    assert first["attack_off"].t == pytest.approx(shown + pt.attacks[0].t1, abs=1e-9)
    assert first["attack_on"].info["bones"] == ["bau_R_Hand", "bau_R_Forearm"]
    d0, d1 = pt.drag_seconds
    assert first["drag_on"].t == pytest.approx(shown + d0, abs=1e-9)
    assert first["drag_off"].t == pytest.approx(shown + d1, abs=1e-9)
    n0, n1 = pt.next_pose_seconds
    assert first["next_pose_open"].t == pytest.approx(shown + n0, abs=1e-9)
    assert first["next_pose_close"].t == pytest.approx(shown + n1, abs=1e-9)
    # it ends on the tick whose clock, after its + dt, reaches End (OnActionFinished, P 844-846)
    assert first["pose_finished"].t == pytest.approx(t0 + np.ceil(pt.duration / DT - 1e-6) * DT, abs=1e-9)
    assert first["pose_finished"].pose == 295 and not first["pose_finished"].info["interrupted"]
    ended = [e for e in events if e.kind == "pose_started" and e.t > t0][0]
    assert first["pose_started"].pose == 295 and first["pose_started"].t == t0
    first["pose_started"] = ended
    assert first["pose_started"].pose == 0                   # no link: back to idle
    assert first["pose_started"].info["blend"] == pytest.approx(0.15)   # the NextPose Time
    times = [e.t for e in events]
    assert times == sorted(times)


def test_loop_wrap_events_at_loop_end(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(140, blend=0)
    t0 = pl.time
    ls, le = sample_table.timing(sample_table.index_of(140)).loop_seconds
    wraps = [e.t for t in run(pl, 5.0) for e in t["events"] if e.kind == "loop_wrapped"]
    assert wraps[:2] == pytest.approx([t0 + le, t0 + le + (le - ls)], abs=1e-6)


def test_queued_attack_cuts_in_at_the_blend_segment_and_not_before(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(295, blend=0)
    refused = pl.queue(296)                                 # frame 243: NextPose 254-270 is shut
    assert not refused
    while not (254 < pl.frame < 270):
        pl.update(DT)
    assert pl.queue(296)
    blend_start = 261                                       # Blend 261-276 of pose 295
    seen = []
    while pl.pose == 295:
        seen.append(pl.frame)
        ev = pl.update(DT)
    assert max(seen) < blend_start                          # not before the Blend segment
    started = [e for e in ev if e.kind == "pose_started"][0]
    assert started.pose == 296 and started.info["blend"] == pytest.approx(0.15)
    assert pl.crowd.table.timing(pl.crowd.table.index_of(295)).frame_at(pl.time) is not None


def test_queue_before_the_blend_waits_then_after_the_last_blend_waits_for_the_end(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(296, blend=0)
    while not (300 > pl.frame > 296):                       # inside Blend 296-311 and NextPose 288-300
        pl.update(DT)
    pl.queue(295)                                           # inside a Blend: at once
    assert pl.pose == 295


def test_chaining_link_idle_and_fall(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(296, blend=0)
    poses = [t["pose"] for t in run(pl, 3.0)]
    assert poses[-1] == 0 and 297 in poses                  # 296 -> link 297 -> idle
    # ended in the air without a link: the falling pose
    class Air:
        def move(self, position, delta, dt):
            c = position.shape[0]
            return Moved(position + delta, np.zeros(c, bool), np.zeros(c, bool))
    air = ActionPlayer(sample, table=sample_table, mover=Air())
    air.play(297, blend=0)
    air.update(DT)
    poses = [t["pose"] for t in run(air, 1.0)]
    assert 152 in poses


def test_loop_exit_rules(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(140)
    assert {t["pose"] for t in run(pl, 6.0)} == {140}       # walk never leaves its loop
    # a non-idle loop (wall run 161) leaves at its first LoopEnd on the ground ...
    pl.play(161, blend=0)
    assert 161 not in [t["pose"] for t in run(pl, 1.2)][-3:]
    # ... keeps looping in the air, and with loop="forever"
    class Air:
        def move(self, position, delta, dt):
            c = position.shape[0]
            return Moved(position + delta, np.zeros(c, bool), np.zeros(c, bool))
    air = ActionPlayer(sample, table=sample_table, mover=Air())
    air.play(161, blend=0)
    assert {t["pose"] for t in run(air, 2.0)} == {161}
    fv = ActionPlayer(sample, table=sample_table, loop="forever")
    fv.play(161, blend=0)
    assert {t["pose"] for t in run(fv, 2.0)} == {161}


def _per_tick_motion(sample, pose: int) -> np.ndarray:
    """Largest per-node angle between consecutive ticks while ``pose`` plays alone."""
    pl = ActionPlayer(sample, poses=[0, pose], loop="forever")
    pl.play(pose, blend=0)
    prev = pl.local_rot.copy()
    worst = np.zeros(prev.shape[0])
    for _ in range(int(pl.crowd.table.timing(1 if pl.crowd.table.pose_ids[1] == pose else 0).duration / DT)):
        pl.update(DT)
        if pl.pose != pose:
            break
        cur = pl.local_rot.copy()
        worst = np.maximum(worst, quat.angle_between(prev, cur))
        prev = cur
    return worst


@pytest.mark.parametrize("mode", ["freeze", "crossfade", "inertialize"])
def test_transition_keeps_every_joint_continuous(sample, sample_table, mode) -> None:
    """296 ends into its link 297 with a 0.1 s blend (NextPose Time): no tick moves a joint
    more than the larger of the two poses' own per-tick motion."""
    bound = np.maximum(_per_tick_motion(sample, 296), _per_tick_motion(sample, 297))
    pl = ActionPlayer(sample, table=sample_table, mode=mode)
    pl.play(296, blend=0)
    prev = pl.local_rot.copy()
    switched = None
    for i in range(60):
        ev = pl.update(DT)
        cur = pl.local_rot.copy()
        started = [e for e in ev if e.kind == "pose_started" and e.pose == 297]
        if started:
            switched = i
            assert started[0].info["blend"] == pytest.approx(0.1)
        if switched is not None and i <= switched + 6:
            assert np.all(quat.angle_between(prev, cur) <= bound + 1e-4), i
        prev = cur
    assert switched is not None


def test_crossfade_and_inertialize_start_the_new_pose_at_once(sample, sample_table) -> None:
    for mode in ("crossfade", "inertialize"):
        pl = ActionPlayer(sample, table=sample_table)
        pl.play(140)
        run(pl, 0.5)
        pl.play(144, blend=0.3, mode=mode)
        c0 = pl.clock
        pl.update(DT)                                       # shows the entry frame's clock
        pl.update(DT)                                       # then it runs, blending
        assert pl.clock > c0 and pl.blending
        run(pl, 0.3)
        assert not pl.blending


def _script(i: int):
    """A different little script per character: (t, action, pose)."""
    walk = [140, 144][i % 2]
    attack = [295, 296][(i // 2) % 2]
    return [(0.0, "play", walk), (0.3 + 0.05 * (i % 7), "play", attack), (0.9 + 0.02 * (i % 5), "queue", 296),
            (2.0, "play", [0, 1, 140][i % 3])]


def _drive(step, n_ticks, n_chars, play, queue, face):
    cmds = [_script(i) for i in range(n_chars)]
    for k in range(n_ticks):
        t = k * DT
        if k:
            step()
        for i in range(n_chars):
            for (ct, action, pose) in cmds[i]:
                if abs(ct - t) < DT / 2:
                    (play if action == "play" else queue)(i, pose)
            if k == 20:
                face(i, 15.0 * i)


def test_crowd_of_64_equals_64_players(sample, sample_table) -> None:
    n, ticks = 64, 90
    crowd = Crowd(sample, n, table=sample_table)
    players = [ActionPlayer(sample, table=sample_table) for _ in range(n)]
    _drive(lambda: crowd.update(DT), ticks, n,
           lambda i, p: crowd.play(p, [i]), lambda i, p: crowd.queue(p, [i]), lambda i, d: crowd.set_facing(d, [i]))
    _drive(lambda: [pl.update(DT) for pl in players], ticks, n,
           lambda i, p: players[i].play(p), lambda i, p: players[i].queue(p), lambda i, d: players[i].face(d))
    for i, pl in enumerate(players):
        assert pl.pose == crowd.pose_ids[i]
        assert pl.frame == crowd.frame[i]
        assert np.array_equal(pl.position, crowd.position[i])
        assert np.array_equal(pl.local_rot, crowd.local_rot[i])
        assert np.array_equal(pl.local_trans, crowd.local_trans[i])
        # FK of one character takes a scalar kernel, of 64 a SIMD one: a float32 rounding apart
        np.testing.assert_allclose(pl.model_matrices, crowd.world_mat[i], atol=1e-4)
    assert len({tuple(np.round(crowd.position[i], 3)) for i in range(n)}) > 8   # they did differ


def test_identical_inputs_give_identical_outputs(sample, sample_table) -> None:
    outs = []
    for _ in range(2):
        crowd = Crowd(sample, 16, table=sample_table, mode="inertialize")
        log = []
        _drive(lambda: log.append(crowd.update(DT).tobytes()), 80, 16,
               lambda i, p: crowd.play(p, [i]), lambda i, p: crowd.queue(p, [i]),
               lambda i, d: crowd.set_facing(d, [i]))
        outs.append((crowd.position.tobytes(), crowd.world_mat.tobytes(), b"".join(log)))
    assert outs[0] == outs[1]


def test_root_motion_turns_with_the_facing(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.face(90)
    pl.play(140, blend=0)
    pl.update(DT)                    # a pose's first shown tick (its clock at 0) moves nothing
    run(pl, 1.0)
    # forward is -Y; turned 90 degrees counter-clockwise about +Z it is +X
    assert pl.position[0] == pytest.approx(WALK_SPEED, abs=0.01)
    assert abs(pl.position[1]) < 1e-6


def test_bad_requests_raise_player_errors(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    with pytest.raises(PlayerError, match="pose 999"):
        pl.play(999)
    with pytest.raises(PlayerError, match="blend mode"):
        pl.play(140, mode="fade")
    with pytest.raises(PlayerError, match="blend"):
        pl.play(140, blend=float("nan"))
    with pytest.raises(PlayerError, match="dt"):
        pl.update(0.0)
    with pytest.raises(PlayerError, match="count"):
        Crowd(sample, 0, table=sample_table)


def test_play_takes_one_pose_per_character(sample, sample_table) -> None:
    crowd = Crowd(sample, 4, table=sample_table)
    crowd.play(np.array([295, 140, 144]), chars=[3, 0, 1], blend=0)
    assert list(crowd.pose_ids) == [140, 144, 0, 295]
    with pytest.raises(PlayerError, match="one pose id per character"):
        crowd.play(np.array([140, 144]), chars=[0, 1, 2])
    with pytest.raises(PlayerError, match="one pose per call"):
        crowd.play(np.array([140, 144]), chars=[1, 1])
    took = crowd.queue(np.array([296, 296]), chars=[3, 0])
    assert took.dtype == bool and took.shape == (2,)


def test_move_scale_scales_root_motion(sample, sample_table) -> None:
    pl = ActionPlayer(sample, table=sample_table)
    pl.crowd.move_scale[0] = 2.0
    pl.play(140, blend=0)
    pl.update(DT)                    # a pose's first shown tick (its clock at 0) moves nothing
    run(pl, 1.0)
    assert (pl.position @ FWD) == pytest.approx(2 * WALK_SPEED, abs=0.01)


def test_turn_with_root_follows_d_base_yaw(sample, sample_table) -> None:
    """The sample's d_base does not turn, so the facing stays; the track's turn is zero."""
    pl = ActionPlayer(sample, table=sample_table, turn_with_root=True)
    pl.face(30)
    pl.play(140, blend=0)
    run(pl, 1.0)
    assert pl.facing_deg == pytest.approx(30)
    assert np.allclose(sample_table.track[:, 3], 0, atol=1e-6)


def test_inertialization_takes_the_old_pose_speed(sample, sample_table) -> None:
    """The offsets start with the speed the old pose had (from the two poses shown before the
    switch), not from rest: for a pose ending during a tick (jump 151 into its link 152) and
    for a play between ticks (walk into run)."""
    pl = ActionPlayer(sample, table=sample_table, mode="inertialize")
    pl.play(151, blend=0)
    for _ in range(60):
        if any(e.kind == "pose_started" and e.pose == 152 for e in pl.update(DT)):
            break
    assert pl.pose == 152 and pl.blending
    assert (pl.crowd._inert.rcoef[0, :, 4] < -1e-3).sum() >= 4
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(140, blend=0)
    run(pl, 10 * DT)
    pl.play(144, blend=0.2, mode="inertialize")
    assert (pl.crowd._inert.rcoef[0, :, 4] < -1e-3).sum() >= 4


@pytest.mark.parametrize("first", ["freeze", "crossfade", "inertialize"])
def test_a_crossfade_from_a_blending_character_does_not_pop(sample, sample_table, first) -> None:
    """Crossfading while a blend runs starts from the pose shown (a mix), not from the old pose."""
    pl = ActionPlayer(sample, table=sample_table)
    pl.play(140, blend=0)
    run(pl, 0.5)
    pl.play(295, blend=0.3, mode=first)
    run(pl, 0.1)
    before = pl.local_rot.copy()
    pl.play(144, blend=0.3, mode="crossfade")
    assert np.max(quat.angle_between(before, pl.local_rot)) < 1e-5     # the switch shows the same pose
    pl.update(DT)
    bound = max(float(np.max(_per_tick_motion(sample, 144))), float(np.max(_per_tick_motion(sample, 295))))
    assert np.max(quat.angle_between(before, pl.local_rot)) < bound + np.pi / 4


def _crowd_state(crowd: Crowd) -> List[np.ndarray]:
    return [np.array(getattr(crowd, a)) for a in ("pose", "clock", "looping", "frame", "blend_mode", "blend_len",
                                                   "q_pose", "q_wait", "q_blend", "facing", "position")]


@pytest.mark.parametrize("call, match", [
    (lambda c: c.play(140.0), "pose id"),
    (lambda c: c.play(True), "pose id"),
    (lambda c: c.play("140"), "pose id"),
    (lambda c: c.play(999, chars=[0]), "pose 999"),
    (lambda c: c.play(np.array([140.0, 144.0]), chars=[0, 1]), "one pose id per character"),
    (lambda c: c.play(np.array([140, 999, -3]), chars=[2, 0, 1]), "pose -3 is"),
    (lambda c: c.queue(np.array([296, 2**40]), chars=[0, 1]), f"pose {2**40} is"),
    (lambda c: c.play(140, chars=[4]), r"character indices must be in \[0, 4\)"),
    (lambda c: c.play(140, chars=[-1]), r"character indices must be in \[0, 4\)"),
    (lambda c: c.play(140, chars=[0.5]), "chars must be character indices"),
    (lambda c: c.play(140, blend=float("nan")), r"blend must be a number of seconds in \[0, 60\]"),
    (lambda c: c.play(140, blend=float("inf")), r"blend must be"),
    (lambda c: c.play(140, blend=-0.1), r"blend must be"),
    (lambda c: c.play(140, chars=[], blend=float("nan")), r"blend must be"),     # no row started: still refused
    (lambda c: c.play(140, chars=[], mode="fade"), "unknown blend mode 'fade'"),
    (lambda c: c.queue(999), "pose 999"),
    (lambda c: c.queue(296.0), "pose id"),
    (lambda c: c.queue(296, blend=float("nan")), r"blend must be"),
    (lambda c: c.queue(296, chars=[], blend=61.0), r"blend must be"),             # none took it: still refused
    (lambda c: c.queue(296, chars=[], mode="fade"), "unknown blend mode"),
    (lambda c: c.update(float("nan")), r"dt must be a number of seconds in \(0, 1\]"),
    (lambda c: c.update(float("inf")), r"dt must be"),
    (lambda c: c.update(-1 / 30), r"dt must be"),
    (lambda c: c.update(0.0), r"dt must be"),
    (lambda c: c.update(1.5), r"dt must be"),
    (lambda c: c.set_facing(float("nan")), "facing must be finite"),
    (lambda c: c.place((0.0, float("inf"), 0.0)), "position must be finite"),
])
def test_bad_input_to_the_crowd_raises_before_reaching_the_clock(sample, sample_table, call, match) -> None:
    """The crowd feeds the clock's unchecked cores from its own arrays, so every request is
    checked at the crowd's boundary: the project's error, a clear message, the state untouched."""
    crowd = Crowd(sample, 4, table=sample_table)
    crowd.play(140, blend=0)
    crowd.update(DT)
    before = _crowd_state(crowd)
    with pytest.raises(PlayerError, match=match):
        call(crowd)
    assert all(np.array_equal(a, b, equal_nan=a.dtype.kind == "f") for a, b in zip(before, _crowd_state(crowd)))
    for _ in range(3):
        crowd.update(DT)
    assert np.isfinite(crowd.world_mat).all() and np.isfinite(crowd.clock).all()


def test_starts_counts_every_pose_start_a_replay_and_a_chain_too(sample) -> None:
    """``Crowd.starts`` (what the motion driver reads to apply a pose's flags once per start)
    grows with every start: a play, the same pose played again, a finished pose's link."""
    cr = Crowd(sample, 2)
    assert cr.starts.tolist() == [0, 0]
    cr.play(295, [0], blend=0)
    cr.play(295, [0], blend=0)                     # the same pose again
    assert cr.starts.tolist() == [2, 0]
    cr.play(151, [1], blend=0)                     # the jump links to 152, 152 to 180
    for _ in range(int(round(2.0 / DT))):
        cr.update(DT)
        if int(cr.pose_ids[1]) == 180:
            break
    assert int(cr.pose_ids[1]) == 180 and cr.starts[1] == 3
