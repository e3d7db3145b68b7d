"""The combo graph and the key choice (model/combos, model/controls), checked against the
game's table and the remake's key map BY HAND: every expected pose id below was read from
``characteract`` (1.07) and ``Input.json`` in a text editor, not from this project's output."""
from __future__ import annotations

import pytest
from hypothesis import given, strategies as st

from meteor_anim.errors import MeteorError
from meteor_anim.formats import characteract as ca
from meteor_anim.model import controls as K
from meteor_anim.model.combos import ComboGraph, accepts_input, completes, load_combos, parse_keys, select
from tests.conftest import real_file


@pytest.fixture(scope="module")
def graph() -> ComboGraph:
    return load_combos(real_file("characteract"))


def _chain(graph, keys, weapon, start=0, **kw):
    out, p = [], start
    for k in keys:
        c = select(graph, p, k, weapon=weapon, **kw)
        out.append(c.pose)
        if c:
            p = c.pose
    return out


def test_blade_j_j_j_is_295_296_297(graph) -> None:
    # Input.json: J's ground rows are 1,5,9,13,25,35,48,61,...; CheckPos: the blade takes 61-70.
    # characteract: the 61st group line is group(295-297); idle may start 295 (a group's first);
    # line 267 "295(296,303)": 296 is in row 61; line 268 "296(297,301,303,572,565)": 297 is.
    assert _chain(graph, ["J", "J", "J"], "blade") == [295, 296, 297]
    c = select(graph, 0, "J", weapon="blade")
    assert (c.pose, c.row, c.keys, c.anger) == (295, 61, "J", 0)


def test_other_weapons_by_hand(graph) -> None:
    # sword: row 35 = group(262-264); 262(263,...) 263(264,...)
    assert _chain(graph, "JJJ", "sword") == [262, 263, 264]
    # knife: row 25 = group(248-249); 248(249,...); 249(250,253,371,255,343,558) has no row-25 pose
    assert _chain(graph, "JJJ", "knife") == [248, 249, -1]
    # no weapon: the first J row with a target of idle is row 1 = group(200); 200(200) again
    assert _chain(graph, "JJ", None) == [200, 200]


def test_direction_attacks_and_fallbacks(graph) -> None:
    # blade, SJ from idle: SJ's rows 3,7,11,19,37,84,49,63 ... the blade's is 63 = group(300)
    assert select(graph, 0, "SJ", weapon="blade").pose == 300
    # from 295 (targets 296, 303) no SJ row holds a target: the J sequence (completed by the
    # same press) gives 296, as the game's item 1 does after item 2 failed
    c = select(graph, 295, "SJ", weapon="blade")
    assert (c.pose, c.keys) == (296, "J")
    # ADSJ (rows 71,...: the blade's 71 = group(310-314), 100 anger) then ADJ (row 69 = 374-375)
    assert select(graph, 0, "ADSJ", weapon="blade").pose == 310
    c = select(graph, 0, "ADSJ", weapon="blade", anger=50)
    assert (c.pose, c.row, c.keys) == (374, 69, "ADJ")
    assert select(graph, 0, "ADSJ", weapon="blade", anger=100).anger == 100


def test_air_rows(graph) -> None:
    # J in the air: LinesAir 85,22,32,46,59,...: the blade takes 59 = group(338)
    assert select(graph, 0, "J", weapon="blade", on_ground=False).pose == 338
    # SJ in the air: 24,33,47,60,72: the blade's 72 = group(298)
    assert select(graph, 0, "SJ", weapon="blade", on_ground=False).pose == 298


def test_as_idle_and_unknown_poses(graph) -> None:
    # a dodge (165) and the blade's ready pose (8) are looked up as idle
    assert select(graph, 165, "J", weapon="blade").pose == 295
    assert select(graph, 8, "J", weapon="blade").pose == 295
    # 573 ("573(309,312,565)") is in no group: it has links, but no row
    assert graph.targets(573) == (309, 312, 565) and graph.row_of(573) is None
    c = select(graph, 999, "J", weapon="blade")
    assert not c and "not in the combo table" in c.reason


def test_jump_and_defence_keys(graph) -> None:
    assert select(graph, 0, "K").pose == 151 and select(graph, 0, "DK").pose == 153
    assert select(graph, 0, "L", weapon="blade").pose == 18
    assert not select(graph, 0, "K", on_ground=False)


def test_graph_matches_the_table(graph) -> None:
    t = ca.parse(real_file("characteract").read_bytes())
    want = {(k.source, x) for k in t.links for x in k.targets}
    assert set(graph.links()) == want and len(list(graph.links())) == len(want)
    assert not graph.problems
    # idle leads to the first pose of each of the 160 groups
    assert graph.targets(0) == tuple(g.first for g in t.groups)
    assert graph.targets(144) == graph.targets(0)          # running: a level-0 pose
    assert graph.row_poses(61) == (295, 296, 297) and graph.row_of(297) == 61


def test_problems_are_named_with_their_line() -> None:
    g = ComboGraph(ca.parse(b"group(600)\ngroup(600-601)\n600(605)\ngroup(1)\n"), "t")
    assert any("t:2" in p for p in g.problems) and any("t:3" in p and "target 605" in p for p in g.problems)
    assert any("t:4" in p for p in g.problems)               # 1 is a ready pose (level 0) already
    assert g.targets(600) == () and g.row_of(601) == 2


def test_accepts_input_rules(graph) -> None:
    assert accepts_input(graph, 0, 5, None) and not accepts_input(graph, 95, 5, (1, 10))
    assert accepts_input(graph, 295, 5, (3, 8)) and not accepts_input(graph, 295, 3, (3, 8))
    assert not accepts_input(graph, 295, 8, (3, 8))          # strict at both ends
    assert accepts_input(graph, 573, 1, None)                # no NextPose, but links
    assert not accepts_input(graph, 24, 1, None)


def test_keys_checked() -> None:
    assert parse_keys(" s j ") == "SJ"
    for bad in ("", "X", "J1", 5):
        with pytest.raises(MeteorError):
            parse_keys(bad)  # type: ignore[arg-type]


def test_key_map_facts() -> None:
    assert len(K.KEY_SEQUENCES) == 20 and [s.index for s in K.KEY_SEQUENCES] == list(range(1, 21))
    assert K.KEY_SEQUENCES[1].keys == "SJ" and 24 not in K.KEY_SEQUENCES[1].ground   # Input.json, not the AI copy
    assert max(r for s in K.KEY_SEQUENCES for r in s.ground + s.air) == 160
    assert K.row_weapons(59) == ("blade", "gun", "guillotines", "lance", "hammer")


@given(st.text("WASD", max_size=6))
def test_completes_is_a_subsequence_ending_on_the_last_key(prefix: str) -> None:
    keys = prefix + "J"
    for seq in K.KEY_SEQUENCES:
        it = iter(prefix)
        sub = all(c in it for c in seq.keys[:-1])
        assert completes(seq.keys, keys) == sub
    assert completes("J", keys)


@st.composite
def _random_table(draw):
    """A table of random groups (ids 600+, disjoint) and links among their poses."""
    n = draw(st.integers(1, 8))
    starts, first, groups = [], 600, []
    for _ in range(n):
        span = draw(st.integers(0, 3))
        groups.append((first, first + span))
        starts.append(first)
        first += span + 1 + draw(st.integers(0, 2))
    poses = [p for a, b in groups for p in range(a, b + 1)]
    links = draw(st.lists(st.tuples(st.sampled_from(poses), st.lists(st.sampled_from(poses), max_size=5)),
                          max_size=8))
    text = "".join(f"group({a}-{b})\n" for a, b in groups) + "".join(
        f"{s}({','.join(map(str, ts))})\n" for s, ts in links)
    return ca.parse(text.encode()), groups, links


@given(_random_table(), st.text("WASD", max_size=4), st.booleans(), st.sampled_from([None, "blade", "knife"]))
def test_select_picks_only_a_link_in_a_row_the_keys_name(case, prefix, ground, weapon) -> None:
    table, groups, links = case
    g = ComboGraph(table)
    assert not g.problems
    keys = prefix + "J"
    for pose in [0, 144] + [a for a, _ in groups]:
        c = select(g, pose, keys, on_ground=ground, weapon=weapon)
        if not c:
            continue
        assert c.pose in g.targets(pose) and g.allows(pose, c.pose)
        assert c.pose in g.row_poses(c.row) and g.row_of(c.pose) == c.row
        seq = next(s for s in K.KEY_SEQUENCES if s.keys == c.keys)
        assert completes(seq.keys, keys) and c.row in (seq.ground if ground else seq.air)
        if weapon is not None:
            assert c.row in K.WEAPON_ROWS[weapon]
    # idle leads to every group's first pose, and a link line's targets follow its pose
    assert g.targets(0) == tuple(a for a, _ in groups)
    for s, ts in links:
        assert set(ts) <= set(g.targets(s))
