"""Key presses in the player (Crowd.press / ActionPlayer.press, the script's ``press``) and
the combo table's check in ``queue``.

The expected pose ids are read BY HAND from the game's ``characteract`` (1.07) and the
remake's ``Input.json``, not from this project's output:

* ``Input.json`` item 1: ``"InputString": "J"``, ``"Lines": "1,5,9,13,25,35,48,61,..."``;
  MeteorController.CheckPos: the blade (EquipWeaponType 5) takes rows 61-70;
* ``characteract``: the 61st ``group`` line is ``group(295-297)``; idle may start the first
  pose of a group, 295; line 267 ``295(296,303)``: 296 is in row 61; line 268
  ``296(297,301,303,572,565)``: 297 is.  So J, J, J with the blade: 295, 296, 297.
"""
from __future__ import annotations

from typing import Dict, List, Tuple

import numpy as np
import pytest

from meteor_anim.errors import MeteorError
from meteor_anim.model.character import Character, load_character
from meteor_anim.play import ActionPlayer, Crowd, PoseTable, simulate
from meteor_anim.play.script import ScriptError, parse_script

DT = 1.0 / 30.0
_CACHE: Dict[str, Tuple[Character, PoseTable]] = {}


@pytest.fixture(scope="module")
def p0(synth_folder) -> Tuple[Character, PoseTable]:
    """Real P0 (its .pos, the game's characteract) with the synthetic character.amb."""
    key = str(synth_folder)
    if key not in _CACHE:
        ch = load_character(synth_folder, 0, with_mesh=False)
        _CACHE[key] = (ch, PoseTable.build(ch))
    return _CACHE[key]


def _press_in_windows(pl: ActionPlayer, keys: List[str], seconds: float = 6.0) -> Tuple[List[int], List[float]]:
    """Press the first key now, each next one on the first tick its pose's NextPose window is
    open; the poses started, in order, and the press times."""
    started, times = [], [0.0]
    pl.press(keys[0])
    todo = list(keys[1:])
    for _ in range(int(seconds / DT)):
        for e in pl.update(DT):
            if e.kind == "pose_started":
                started.append(e.pose)
            if e.kind == "next_pose_open" and todo:
                pl.press(todo.pop(0))
                times.append(pl.time)
    return started, times


def test_p0_blade_j_j_j_plays_295_296_297(p0) -> None:
    ch, tb = p0
    pl = ActionPlayer(ch, table=tb)
    pl.set_controls(weapon="blade")
    started, times = _press_in_windows(pl, ["J", "J", "J"])
    assert started[:3] == [295, 296, 297] and started[3] == 0        # then idle
    # the same as a simulate script pressing J at those times
    cmds = [{"t": round(t, 6), "press": "J", **({"weapon": "blade"} if i == 0 else {})} for i, t in enumerate(times)]
    script = parse_script('{"dt": %r, "duration": 6, "commands": %s}' % (DT, str(cmds).replace("'", '"')))
    out = simulate(ch, script, table=tb)
    seen = [e["pose"] for t in out["ticks"] for e in t["events"] if e["type"] == "pose_started"]
    assert seen[:3] == [295, 296, 297]
    pressed = [(e["pose"], e["move"], e["keys"]) for t in out["ticks"] for e in t["events"] if e["type"] == "pressed"]
    assert pressed == [(0, 295, "J"), (295, 296, "J"), (296, 297, "J")]


def test_p0_j_outside_the_window_is_refused_and_other_keys(p0) -> None:
    ch, tb = p0
    pl = ActionPlayer(ch, table=tb)
    pl.set_controls(weapon="blade")
    assert pl.press("J") == 295
    pl.update(DT)
    assert pl.press("J") == -1                       # 295's NextPose window is not open yet
    ev = [e for e in pl.crowd.events(0, pl.crowd.take_events())]
    assert [(e.kind, e.info.get("reason")) for e in ev if e.kind == "queue_refused"] == [("queue_refused", "window_shut")]
    # from idle: SJ -> row 63 = group(300); WWJ -> row 66 = group(303-304)
    for keys, want in (("SJ", 300), ("WWJ", 303)):
        pl = ActionPlayer(ch, table=tb)
        pl.set_controls(weapon="blade")
        assert pl.press(keys) == want and pl.pose == want


def test_anger_is_spent(p0) -> None:
    # ADSJ: Input.json item 14 "Lines": "71,..."; the blade's row 71 = group(310-314) costs 100
    ch, tb = p0
    cr = Crowd(ch, 2, table=tb)
    cr.set_controls(weapon="blade", anger=100.0, chars=[0])
    cr.set_controls(weapon="blade", anger=50.0, chars=[1])
    got = cr.press("ADSJ")
    assert list(got) == [310, 374]                  # 50 anger: ADJ (row 69 = group(374-375)) instead
    assert list(cr.controls.anger) == [0.0, 50.0]


def test_sample_j_j_j_without_a_weapon(sample_with_combos) -> None:
    pl = ActionPlayer(sample_with_combos)
    started, _ = _press_in_windows(pl, ["J", "J", "J"])
    assert started[:3] == [295, 296, 297]


def test_queue_follows_the_table_unless_allow_any(sample_with_combos) -> None:
    pl = ActionPlayer(sample_with_combos)
    assert not pl.queue(296)                          # idle may start 295 only (the group's first)
    ev = pl.crowd.events(0, pl.crowd.take_events())
    assert [(e.kind, e.pose, e.info) for e in ev] == [("queue_refused", 0, {"queued": 296, "reason": "table_refuses"})]
    assert pl.queue(296, allow_any=True) and pl.pose == 296
    pl = ActionPlayer(sample_with_combos)
    assert pl.queue(140) and pl.pose == 140           # walking: not a move of the table, not its to refuse
    assert ActionPlayer(sample_with_combos, combos=None).queue(296)   # no table: today's behaviour


def test_press_other_keys_and_reasons(sample_with_combos) -> None:
    pl = ActionPlayer(sample_with_combos)
    assert pl.press("K") == 151 and pl.pose == 151    # jump
    pl = ActionPlayer(sample_with_combos)
    assert pl.press("W") == -1
    ev = pl.crowd.events(0, pl.crowd.take_events())
    assert [(e.kind, e.info["reason"]) for e in ev] == [("press_unanswered", "direction_only")]
    assert pl.press("L") == -1                        # defence needs a weapon
    with pytest.raises(MeteorError, match="letters"):
        pl.press("X")
    with pytest.raises(MeteorError, match="no combo table"):
        ActionPlayer(sample_with_combos, combos=None).press("J")


def test_crowd_press_is_per_character(sample_with_combos) -> None:
    cr = Crowd(sample_with_combos, 3)
    cr.play(np.array([0, 295, 297]), None, blend=0)
    got = cr.press("J")
    assert list(got) == [295, -1, -1]                 # 295's window is shut; 297 has no links


def test_script_press_is_checked() -> None:
    with pytest.raises(ScriptError, match="press"):
        parse_script('{"dt": 0.05, "duration": 1, "commands": [{"t": 0, "press": "XJ"}]}')
    with pytest.raises(ScriptError, match="weapon"):
        parse_script('{"dt": 0.05, "duration": 1, "commands": [{"t": 0, "press": "J", "weapon": "spoon"}]}')
    s = parse_script('{"dt": 0.05, "duration": 1, "commands": [{"t": 0, "queue": 296, "allow_any": true}]}')
    assert s.commands[0].extra == {"allow_any": True}


def test_allowed_matrix_is_the_graph(p0) -> None:
    from meteor_anim.play.controls import allowed_matrix
    ch, tb = p0
    g = ch.combos
    m = allowed_matrix(g, tb.pose_ids)
    ids = [int(p) for p in tb.pose_ids]
    rng = np.random.default_rng(0)
    for i, j in rng.integers(0, len(ids), size=(3000, 2)):
        assert m[i, j] == (not g.is_move(ids[j]) or g.allows(ids[i], ids[j])), (ids[i], ids[j])
    i295, i296, i297 = (ids.index(p) for p in (295, 296, 297))
    assert m[i295, i296] and not m[i295, i297] and m[ids.index(0), i295] and not m[ids.index(0), i296]
