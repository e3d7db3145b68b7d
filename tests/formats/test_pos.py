"""Tests for the .pos action-table reader/writer (meteor_anim.formats.pos)."""
from __future__ import annotations


import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.formats import pos
from meteor_anim.formats.pos import grammar, writer
from meteor_anim.formats.pos import names as pos_names
from meteor_anim.formats.pos import parser as pos_parser
from meteor_anim.errors import FormatError
from meteor_anim.formats.pos import Attack, Drag, NextPose, Pose, PosFile, Segment, decode_name
from tests.conftest import real_file


@pytest.fixture(scope="module")
def p0() -> PosFile:
    return pos.parse(real_file("P0.pos").read_bytes(), "P0.pos")


@pytest.fixture(scope="module")
def p1() -> PosFile:
    return pos.parse(real_file("P1.pos").read_bytes(), "P1.pos")


def _err(text: bytes) -> FormatError:
    with pytest.raises(FormatError) as ei:
        pos.parse(text, "t.pos")
    return ei.value


# --------------------------------------------------------------------------------------
# the real files
# --------------------------------------------------------------------------------------

def test_p0_counts(p0):
    assert len(p0) == 574
    assert [p.id for p in p0] == list(range(574))
    # Measured: 94 placeholder poses in P0.pos (95 in P1.pos).
    assert sum(p.empty for p in p0) == 94
    assert all((p.source is None) == p.empty for p in p0)
    assert p0.newline == "\n" and p0.header == []


def test_p1_counts(p1):
    assert len(p1) == 574
    assert [p.id for p in p1] == list(range(574))
    assert sum(p.empty for p in p1) == 95


def test_empty_poses_are_braces_only(p0):
    for p in p0:
        if p.empty:
            assert p._raw.split(b"\n")[1].strip() == b"{}"
            assert (p.start, p.end, p.segments, p.attacks, p.extra) == (None, None, [], [], {})


def test_pose_24_blend_action_blend(p0):
    p = p0.get(24)
    assert [(s.kind, s.start, s.end, s.speed) for s in p.segments] == [
        ("blend", 1661, 1665, 2.0), ("action", 1666, 1676, 2.0), ("blend", 1677, 1691, 2.0)]
    assert (p.source, p.start, p.end, p.loop_start, p.loop_end) == (0, 1661, 1691, 1673, 1673)
    assert p.effect_id == "Pos024"


def test_pose_201_quarter_speed_action_and_attack(p0):
    p = p0.get(201)
    assert any(s.kind == "action" and s.speed == 0.25 for s in p.segments)
    assert p.segments[1].effective_speed == 0.25
    a = p.attacks[0]
    assert a.bones == ["effect"] and a.bones_raw == ["effect"]
    assert a.target_pose == 96 and a.target_pose_back == 99      # written "096", "099"
    assert a.defense_value == pytest.approx(0.1) and a.defense_move == 6
    assert p.next_poses[0].start == 12252 and p.next_poses[0].time == pytest.approx(0.1)


def test_missing_speed_is_none_and_counts_as_one(p0):
    seg = p0.get(23).segments[0]
    assert (seg.kind, seg.start, seg.end, seg.speed) == ("action", 1630, 1655, None)
    assert seg.effective_speed == 1.0


def test_attack_bones_map_to_bnc_names(p0):
    raw = [b for p in p0 for a in p.attacks for b in a.bones_raw]
    mapped = [b for p in p0 for a in p.attacks for b in a.bones]
    assert "bau R Hand" in raw and "bau_R_Hand" in mapped
    assert all(" " not in b for b in mapped)
    assert {"weapon", "effect", "weaponL"} <= set(mapped)
    for p in p0:
        for a in p.attacks:
            assert a.bones == [b.replace(" ", "_") for b in a.bones_raw]


def test_multiline_bone_lists(p0):
    # a list spread over three lines with a blank line after it, and one that ends
    # with a trailing comma right before the Start key
    lists = [a.bones_raw for p in p0 for a in p.attacks]
    assert ["weapon", "bau R Forearm", "bau R Hand", "bau L Forearm", "bau L Hand"] in lists
    assert ["weapon", "bau R Forearm", "bau R Hand", "weaponL", "bau L Forearm", "bau L Hand"] in lists
    assert max(len(x) for x in lists) >= 5
    assert sum(1 for p in p0 for a in p.attacks if not a.bones) == 10   # Attacks without bone list
    assert {a.check_friend for p in p0 for a in p.attacks} == {0}
    assert {a.attack_type for p in p0 for a in p.attacks} == {0, 1}


def test_drag_colour_and_nextpose_at_column_0(p0):
    drags = [d for p in p0 for d in p.drags]
    assert len(drags) == 144
    assert (255, 255, 198) in {d.color for d in drags}
    p = p0.get(200)                               # its NextPose keyword is at column 0
    assert len(p.next_poses) == 1 and p.next_poses[0].time == pytest.approx(0.1)


def test_keyword_case_tabs_and_brace_with_key(p0):
    links = {p.id: p.link for p in p0 if p.link is not None}
    assert len(links) == 121                        # "link" 118 times, "Link" 3 times
    assert links[22] == 34                          # written "034"
    sources = [p for p in p0 if p.source is not None]
    assert len(sources) == 574 - 94                 # "source" and "Source"
    assert p0.get(446).source == 0                  # "{  source     0" on the brace line
    assert {p.effect_id for p in p0} >= {"0", "Pos095", "pos022"}


def test_fractional_move_values(p0):
    moves = [a.defense_move for p in p0 for a in p.attacks] + \
            [a.target_move for p in p0 for a in p.attacks]
    assert any(m is not None and m != int(m) for m in moves)   # e.g. TargetMove 1.25


def test_names(p0, p1):
    assert p0.get(295).name == "刀輕右揮" and p0.get(295).name_codec == "big5"
    assert p0.get(20).name == "異常狀態" and p0.get(20).name_codec == "gbk"
    assert p0.get(295).name_raw.endswith(b"  ")       # raw bytes kept, blanks and all
    named = [p for p in p0 if p.name is not None]
    assert len(named) == 286
    # P1.pos holds the same names, all in Big5: an independent check of every GBK choice
    for p in named:
        q = p1.get(p.id)
        if p.id in (209, 211):
            continue
        assert p.name == q.name, p.id
    assert sum(p.name_codec == "gbk" for p in named) == 33
    assert all(q.name_codec == "big5" for q in p1 if q.name is not None)


def test_names_mixing_both_codecs(p0, p1):
    # P0 pose 209 is GBK "暗器重" followed by a Big5 "重" (P1 has just "暗器重")
    assert p0.get(209).name == "暗器重重" and p0.get(209).name_codec == "mixed"
    assert p0.get(211).name == "暗器落地地" and p1.get(211).name == "暗器落地"


@pytest.mark.parametrize("name", ["P0.pos", "P1.pos"])
def test_real_file_round_trips_byte_identical(name):
    data = real_file(name).read_bytes()
    f = pos.parse(data)
    out = pos.serialize(f)
    assert out == data
    assert pos.parse(out) == f
    assert all(writer._layout(p) == p for p in f)      # every pose written from its own bytes


@pytest.mark.parametrize("name", ["P0.pos", "P1.pos"])
def test_real_file_same_with_general_path(name, monkeypatch):
    data = real_file(name).read_bytes()
    fast = pos.parse(data)
    monkeypatch.setattr(pos_parser, "_FAST", False)
    assert pos.parse(data) == fast


def test_real_file_with_crlf(p0):
    data = real_file("P0.pos").read_bytes().replace(b"\n", b"\r\n")
    f = pos.parse(data)
    assert f.newline == "\r\n" and f == p0
    assert f.get(295).name == "刀輕右揮"
    assert pos.serialize(f) == data
    f.get(1).start = 7243                           # an edited pose uses the file's line end
    out = pos.serialize(f)
    assert b"\n" not in out.replace(b"\r\n", b"")


def test_edit_one_pose_changes_only_that_pose(p0):
    data = real_file("P0.pos").read_bytes()
    f = pos.parse(data)
    p = f.get(200)
    p.start = 3500
    p.segments[1].speed = 1.5
    p.attacks[0].extra["Sound"] = "hit01"
    out = pos.serialize(f)
    g = pos.parse(out)
    assert g.get(200).start == 3500 and g.get(200).segments[1].speed == 1.5
    assert g.get(200).attacks[0].extra == {"Sound": "hit01"}
    assert [q for q in g if q.id != 200] == [q for q in p0 if q.id != 200]
    # the other poses are byte-identical, the edited one keeps its keyword spellings
    assert out.replace(g.get(200)._raw, b"") == data.replace(p0.get(200)._raw, b"")
    text = g.get(200)._raw.decode("latin-1")
    assert "    Start 3511" in text and "    start 3514" in text and "NextPose" in text
    assert "Start      3500" in text


def test_rename_pose(p0):
    f = pos.parse(real_file("P0.pos").read_bytes())
    f.get(20).name = "新招式"
    f.get(295).name = "刀輕右揮"                     # unchanged text keeps its raw bytes
    g = pos.parse(pos.serialize(f))
    assert g.get(20).name == "新招式"
    assert g.get(20).name_raw == "新招式".encode("gbk")  # keeps the pose's codec
    assert g.get(295).name_raw == p0.get(295).name_raw


def test_write_through_package(tmp_path, p0):
    out = tmp_path / "x.pos"
    formats.write(p0, out)
    assert out.read_bytes() == real_file("P0.pos").read_bytes()
    assert formats.read(out) == p0


# --------------------------------------------------------------------------------------
# grammar and layout on small files
# --------------------------------------------------------------------------------------

SMALL = b"""# a comment before the first pose

Pose 0      #abc
{
  source     1
  Start      1
  End        65
  LoopStart  0
  LoopEnd    65
  EffectType 0
  EffectID   Pos000
  Link\t     003
  Blend
  {
    Start 1
    End   2
    Speed 0
  }
  Attack
  {
    bone = "bau R Hand", "bad L Foot",
           "weapon",
    Start       5
    End         9
    TargetPose  096
  }
  Drag
  {
    Start  5
    End    9
    Time   0.05
    Color  255,255,198
  }
NextPose
  {
    start 3
    end   60
    Time  0.1
  }
}
Pose 1
{}
"""


def test_small_file():
    f = pos.parse(SMALL)
    assert f.header == [b"# a comment before the first pose", b""]
    p = f.get(0)
    assert p.name == "abc" and p.name_codec == "ascii"
    assert p.loop_start == 0 and p.start == 1          # raw value kept; the model clamps
    assert p.link == 3 and p.effect_id == "Pos000"
    assert p.segments == [Segment("blend", 1, 2, 0.0)]
    assert p.segments[0].effective_speed == 1.0
    a = p.attacks[0]
    assert a.bones_raw == ["bau R Hand", "bad L Foot", "weapon"]
    assert a.bones == ["bau_R_Hand", "bad_L_Foot", "weapon"]
    assert (a.start, a.end, a.target_pose, a.attack_type) == (5, 9, 96, None)
    assert p.drags == [Drag(5, 9, 0.05, (255, 255, 198))]
    assert p.next_poses == [NextPose(3, 60, 0.1)]
    assert f.get(1).empty
    assert pos.serialize(f) == SMALL


def test_unknown_keys_and_blocks_are_kept():
    text = b"""Pose 3
{
  source 0
  Sound   hit 02   loud
  Flag
  Mystery
  {
    a 1
    inner { b 2 }
  }
  Sound   again
  Action
  {
    start 1
    end 2
    weight 0.5
    Curve { 0 1 }
  }
  Attack
  {
    Start 1
    Extra x
  }
}
"""
    f = pos.parse(text)
    p = f.get(3)
    assert p.extra == {"Sound": "hit 02   loud", "Flag": "",
                       "Mystery": "{\n    a 1\n    inner { b 2 }\n  }", "Sound#2": "again"}
    assert p.segments[0].extra == {"weight": "0.5", "Curve": "{ 0 1 }"}
    assert p.attacks[0].extra == {"Extra": "x"}
    assert pos.serialize(f) == text
    p.source = 1                                     # force regeneration of the pose
    g = pos.parse(pos.serialize(f))
    assert g.get(3) == p


def test_braces_on_other_lines_and_comments():
    text = (b"Pose 1 #n\r\n{ source 1 # comment\r\n  Start 2 } \r\nPose 2 { }\r\n"
            b"Pose 3 {\r\n  Blend { start 1\r\n end 3 speed 2 } }\r\n")
    with pytest.raises(FormatError):                  # "speed 2" shares a line with "end 3"
        pos.parse(text)
    text = (b"Pose 1 #n\r\n{ source 1 # comment\r\n  Start 2 } \r\nPose 2 { }\r\n"
            b"Pose 3 {\r\n  Blend { start 1\r\n end 3 } }\r\n")
    f = pos.parse(text)
    assert f.newline == "\r\n"
    assert (f.get(1).source, f.get(1).start, f.get(1).name) == (1, 2, "n")
    assert f.get(2).empty
    assert f.get(3).segments == [Segment("blend", 1, 3)]
    assert pos.serialize(f) == text


def test_bone_list_variants():
    text = b"""Pose 1
{
  Attack
  {
    bone="a" ,"b c",
    , "d"
    "e"
    start 1
  }
}
"""
    a = pos.parse(text).get(1).attacks[0]
    assert a.bones_raw == ["a", "b c", "d", "e"] and a.start == 1


def test_from_scratch_canonical_layout():
    f = PosFile([
        Pose(0, "刀輕右揮", source=1, start=1, end=65, loop_start=1, loop_end=65,
             effect_type=0, effect_id="0", link=34,
             segments=[Segment("blend", 1, 5, 2.0), Segment("action", 6, 60)],
             attacks=[Attack(bones=["bau_R_Hand", "weapon", "bau_L_Hand", "effect"], start=10,
                             end=20, attack_type=0, check_friend=0, defense_value=0.1,
                             defense_move=2, target_value=0, target_move=1.25, target_pose=90)],
             drags=[Drag(10, 20, 0.05, (255, 255, 198))], next_poses=[NextPose(30, 60, 0.1)]),
        Pose(1),
    ])
    out = pos.serialize(f).decode("cp950")
    assert out == """Pose 0       #刀輕右揮
{
  source     1
  Start      1
  End        65
  LoopStart  1
  LoopEnd    65
  EffectType 0
  EffectID   0
  link       034
  Blend
  {
    Start 1
    End   5
    Speed 2
  }
  Action
  {
    start 6
    end   60
  }
  Attack
  {
    bone = "bau R Hand","weapon","bau L Hand",
           "effect"
    Start       10
    End         20
    AttackType  0
    CheckFriend 0
    DefenseValue     0.1
    DefenseMove      2
    TargetValue      0
    TargetMove       1.25
    TargetPose       090
  }
  Drag
  {
    Start  10
    End    20
    Time   0.05
    Color  255,255,198
  }
  NextPose
  {
    start 30
    end   60
    Time  0.1
  }
}
Pose 1
{}
"""
    assert pos.parse(out.encode("cp950")) == f


def test_serialize_refuses_bad_objects():
    with pytest.raises(ValueError):
        pos.serialize(PosFile([Pose(1), Pose(1)]))
    with pytest.raises(ValueError):
        pos.serialize(PosFile([Pose(1, start="x")]))
    with pytest.raises(ValueError):
        pos.serialize(PosFile([Pose(1, effect_id="a b")]))
    with pytest.raises(ValueError):
        pos.serialize(PosFile([Pose(1, segments=[Segment("loop", 1, 2)])]))
    with pytest.raises(ValueError):
        pos.serialize(PosFile([Pose(1, name="\u0e01")]))          # neither Big5 nor GBK
    with pytest.raises(ValueError):
        pos.serialize(PosFile([Pose(1, drags=[Drag(color=(1, 2, 300))])]))
    with pytest.raises(ValueError):
        pos.serialize(PosFile([Pose(1, extra={"a b": "1"})]))
    with pytest.raises(TypeError):
        pos.serialize([Pose(1)])


def test_ambiguous_name_resolved_by_file_context():
    raw = "刺道".encode("gbk")                 # alone this reads as Big5 "棧耋"
    assert decode_name(raw)[1] == "big5" and pos_names._decode(raw)[2]
    text = (b"Pose 1 #" + "刺空輕1".encode("cp950") + b"\n{}\nPose 2 #" + "道具".encode("cp950")
            + b"\n{}\nPose 3 #" + raw + b"\n{}\n")
    f = pos.parse(text)
    assert (f.get(3).name, f.get(3).name_codec, f.get(3).name_raw) == ("刺道", "gbk", raw)
    assert pos.serialize(f) == text
    f.get(3).name_codec = None                   # not part of equality, keeps the bytes
    assert pos.serialize(f) == text


def test_writer_avoids_ambiguous_bytes():
    f = PosFile([Pose(1, "刺道", name_codec="gbk")])   # GBK bytes would read as Big5
    out = pos.serialize(f)
    assert "刺道".encode("cp950") in out
    assert pos.parse(out) == f


def test_decode_name_basics():
    assert decode_name("刀輕右揮".encode("cp950")) == ("刀輕右揮", "big5")
    assert decode_name("異常狀態".encode("gbk")) == ("異常狀態", "gbk")
    assert decode_name(b"  abc ") == ("abc", "ascii")
    assert decode_name("暗器".encode("gbk") + "重".encode("cp950")) == ("暗器重", "mixed")
    text, codec = decode_name(b"\xff\xff")
    assert codec is None and "\ufffd" in text


# --------------------------------------------------------------------------------------
# errors: one per failure mode, each naming the line
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, line, words", [
    (b"Pose 1\n{\n  Start 12a\n}\n", 3, "integer"),                   # malformed integer
    (b"Pose 1\n{\n  Blend\n  {\n start 1\n end 2\n speed 1.2.3\n }\n}\n", 7, "number"),
    (b"Pose 1\n{\n  Start 1_0\n}\n", 3, "integer"),
    (b"Pose 1\n{\n  Drag\n  {\n    Color 255,255\n  }\n}\n", 5, "colour"),
    (b"Pose 1\n{\n}\n}\n", 4, "matching"),                            # unbalanced braces
    (b"Pose 1\n{\n  Blend\n  {\n    start 1\n    end 2\n  }\n  }\n}\n", 9, "matching"),
    (b"Pose 1\n{\n  {\n  }\n}\n", 3, "'{'"),
    (b"Pose\n{\n}\n", 1, "without an id"),                            # no id
    (b"Pose #name\n{\n}\n", 1, "without an id"),
    (b"Pose x1\n{\n}\n", 1, "integer"),
    (b"Pose 1\n{}\nPose 2\n{}\nPose 1\n{}\n", 5, "duplicate pose id 1"),
    (b"Pose 1\n{\n  source 0\n", 3, "end of file"),                   # unexpected EOF
    (b"Pose 1\n", 1, "end of file"),
    (b"Pose 1\n{\n  Attack\n", 3, "end of file"),
    (b"Pose 1\n{\n  Attack\n  {\n  Start 1\n", 5, "end of file"),
    (b"Pose 1\n{\n  Foo\n  {\n  a 1\n\n", 5, "end of file"),
    (b"Pose 1\n{\n  Blend\n  {\n start 1\n end 2\n speed nan\n }\n}\n", 7, "number"),
    (b"Pose 1\n{\n  Blend\n  {\n start 1\n end 2\n speed inf\n }\n}\n", 7, "number"),
    (b"Pose 1\n{\n  NextPose\n  {\n    Time 1e40\n  }\n}\n", 5, "finite"),   # absurd numbers
    (b"Pose 1\n{\n  Start 99999999999\n}\n", 3, "range"),
    (b"Pose 1\n{\n  Start -99999999999\n}\n", 3, "range"),
    (b"Pose 1\n{\n  Start " + b"9" * 5000 + b"\n}\n", 3, "range"),
    (b"Pose 99999999999\n{}\n", 1, "range"),
    (b"Pose 1\n{\n  Start 1\n  start 2\n}\n", 4, "twice"),            # duplicate key
    (b"Pose 1\n{\n  Start\n}\n", 3, "needs a value"),
    (b"Pose 1\n{\n  Start 1 2\n}\n", 3, "one value"),
    (b"Pose 1\n{\n  Blend 3\n}\n", 3, "no value"),
    (b"Pose 1\n{\n  Blend\n  start 1\n}\n", 4, "expected '{'"),
    (b"Pose 1\n{\n  Blend\n  {\n    start 1\n  }\n}\n", 6, "start and end"),
    (b"Pose 1\n{\n  source 0\nPose 2\n{}\n", 4, "missing"),            # forgotten '}'
    (b"Pose 1\n{\n} Pose 2\n", 3, "after"),
    (b"Pose 1\n{\n  Attack\n  {\n    bone = \"a\" \"b\"\n  }\n}\n", 5, "','"),
    (b"Pose 1\n{\n  Attack\n  {\n    bone = \"a\",,\"b\"\n  }\n}\n", 5, "commas"),
    (b"Pose 1\n{\n  Attack\n  {\n    bone = a\n  }\n}\n", 5, "quoted"),
    (b"Pose 1\n{\n  Attack\n  {\n    bone = \"a\n  }\n}\n", 5, "unterminated"),
    (b"Pose 1\n{\n  \"x\"\n}\n", 3, "unexpected"),
    (b"Start 1\n", 1, "expected 'Pose N'"),                           # not a .pos at all
    (b"BANIM\x00\x01\x02\x03", 1, "expected 'Pose N'"),
    (b"}\n", 1, "matching"),
    (b"Pose 1\nStart 1\n", 2, "expected '{'"),
])
def test_errors_name_the_line(text, line, words):
    e = _err(text)
    assert e.line == line, str(e)
    assert words in e.reason, str(e)
    assert e.path == "t.pos" and str(e).startswith(f"t.pos:{line}:")


def test_error_same_on_general_path(monkeypatch):
    monkeypatch.setattr(pos_parser, "_FAST", False)
    assert _err(b"Pose 1\n{\n  Start 12a\n}\n").line == 3
    assert _err(b"Pose 1\n{\n  Start 1\n  start 2\n}\n").line == 4


def test_error_deep_nesting_does_not_recurse():
    depth = 200_000
    text = b"Pose 1\n{\n  Foo\n" + b"  {\n" * depth + b"  }\n" * depth + b"}\n"
    e = _err(text)
    assert e.line == 3 + pos.MAX_DEPTH and "deeper" in e.reason   # the brace at depth 65
    text = b"Pose 1\n{\n  Foo " + b"{" * 5000 + b"\n"                     # on one line
    assert "deeper" in _err(text).reason


def test_error_long_line():
    e = _err(b"Pose 1\n{\n  Foo " + b"x" * 70000 + b"\n}\n")
    assert e.line == 3 and "longer" in e.reason


def test_error_type():
    with pytest.raises(TypeError):
        pos.parse("Pose 1\n{}\n")


def test_max_depth_is_enforced_exactly():
    ok = b"Pose 1\n{\n  Foo\n" + b"{" * (pos.MAX_DEPTH - 1) + b"}" * (pos.MAX_DEPTH - 1) + b"\n}\n"
    assert "Foo" in pos.parse(ok).get(1).extra
    bad = b"Pose 1\n{\n  Foo\n" + b"{" * pos.MAX_DEPTH + b"}" * pos.MAX_DEPTH + b"\n}\n"
    assert "deeper" in _err(bad).reason


# --------------------------------------------------------------------------------------
# hypothesis
# --------------------------------------------------------------------------------------

# Traditional characters of the kind move names use (weapons, strengths, directions,
# motions).  Written out here, not taken from any game file.
MOVE_CHARS = ("刀劍槍錘刺匕首鎗輪暗器飛鏢指虎杖忍雙輕重殺怒空地左右上下前後中側揮斬踢擊衝旋風"
              "起手收招緩續連破防暴氣爆射瞄準就位插挑劈砍掃腿拳勾翻躍迴轉落墊步跳滾倒起身"
              "異常狀態調息道具一二三四第段大小絕")
INTS = st.integers(-(1 << 31), 1 << 31)
FRAMES = st.integers(0, 200_000)
FLOATS = st.floats(-1e12, 1e12, allow_nan=False, allow_infinity=False)
_LETTERS = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
_ALNUM = _LETTERS + "0123456789_"
WORD = st.builds(str.__add__, st.sampled_from(_LETTERS), st.text(_ALNUM, max_size=8))
VALUE = st.lists(st.text(_ALNUM + ".,=+-", min_size=1, max_size=6), min_size=1, max_size=3).map(" ".join)
_RESERVED = ({"pose", "bone", "bones"} | set(grammar._POSE_SPEC) | set(grammar._BLOCKS) | set(grammar._ATTACK_SPEC)
             | set(grammar._DRAG_SPEC) | set(grammar._NEXT_SPEC) | set(grammar._BLEND_SPEC))


def _extras():
    key = WORD.filter(lambda k: k.lower() not in _RESERVED)
    val = st.one_of(VALUE, st.just(""), st.just("{ a 1 }"), st.just("{\n    x y\n    z { 1 }\n  }"))
    return st.dictionaries(key, val, max_size=2).filter(
        lambda d: len({k.lower() for k in d}) == len(d))


def opt(s):
    return st.none() | s


EXTRAS = _extras()


def _attack(raw_bones, *rest):
    return Attack(raw_bones, [b.replace(" ", "_") for b in raw_bones], *rest)


_BONE = st.sampled_from(["bau R Hand", "bau Spine1", "bad L Foot", "weapon", "effect", "weaponL"])
SEGMENTS = st.lists(st.builds(Segment, st.sampled_from(["blend", "action"]), FRAMES, FRAMES,
                              opt(FLOATS), EXTRAS), max_size=3)
ATTACKS = st.lists(st.builds(_attack, st.lists(_BONE, max_size=7), opt(FRAMES), opt(FRAMES),
                             opt(INTS), opt(INTS), opt(FLOATS), opt(FLOATS), opt(FLOATS), opt(FLOATS),
                             opt(INTS), opt(INTS), opt(INTS), opt(INTS), opt(INTS), EXTRAS),
                   max_size=2)
DRAGS = st.lists(st.builds(Drag, opt(FRAMES), opt(FRAMES), opt(FLOATS),
                           opt(st.tuples(*[st.integers(0, 255)] * 3)), EXTRAS), max_size=1)
NEXTS = st.lists(st.builds(NextPose, opt(FRAMES), opt(FRAMES), opt(FLOATS), EXTRAS), max_size=1)
ASCII_NAME = st.text(_ALNUM + "~!@()*.?<>| #{}", min_size=1, max_size=10).map(str.strip)
CJK_NAME = st.tuples(st.text(st.sampled_from(MOVE_CHARS), min_size=1, max_size=8),
                     st.sampled_from(["", "", "1", "2", " 3", "~*_*b"])).map("".join)
EFFECT_ID = opt(st.text(_ALNUM, min_size=1, max_size=8))


@st.composite
def names(draw):
    kind = draw(st.sampled_from(["big5", "gbk", "ascii", "none"]))
    if kind == "none":
        return None, None
    if kind == "ascii":
        text = draw(ASCII_NAME)
        return text, text.encode("ascii")
    text = draw(CJK_NAME)
    raw = text.encode("cp950" if kind == "big5" else "gbk")
    # Bytes that read back only with the help of other names (short GBK names that are
    # also valid Big5) are covered by test_ambiguous_name_resolved_by_file_context.
    assume(pos_names._decode(raw)[0] == text and not pos_names._decode(raw)[2])
    return text, (raw if draw(st.booleans()) else None)


NAMES = names()


@st.composite
def poses(draw, pid):
    name, raw = draw(NAMES)
    if draw(st.integers(0, 5)) == 0:
        return Pose(pid, name, raw)
    return Pose(pid, name, raw, None, draw(opt(st.integers(0, 1))), draw(opt(FRAMES)),
                draw(opt(FRAMES)), draw(opt(FRAMES)), draw(opt(FRAMES)), draw(opt(INTS)),
                draw(EFFECT_ID), draw(opt(INTS)),
                draw(SEGMENTS), draw(ATTACKS), draw(DRAGS), draw(NEXTS), draw(EXTRAS))


@st.composite
def pos_files(draw):
    ids = draw(st.lists(st.integers(0, 5000), unique=True, max_size=4))
    header = draw(st.lists(st.sampled_from([b"", b"# exported", b"#\t\xa4M"]), max_size=2))
    return PosFile([draw(poses(i)) for i in ids], draw(st.sampled_from(["\n", "\r\n"])), header)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pos_files())
def test_hypothesis_round_trip(f):
    data = pos.serialize(f)
    g = pos.parse(data)
    assert g == f
    assert pos.serialize(g) == data
    assert data.count(b"\r\n") == (data.count(b"\n") if f.newline == "\r\n" else 0)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pos_files(), st.data())
def test_hypothesis_edit_then_round_trip(f, data):
    g = pos.parse(pos.serialize(f))
    assume(len(g))
    p = data.draw(st.sampled_from(g.poses))
    p.start = data.draw(opt(FRAMES))
    p.extra["Edited"] = "yes"
    h = pos.parse(pos.serialize(g))
    assert h == g


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pos_files())
def test_hypothesis_general_path_agrees(f):
    data = pos.serialize(f)
    fast = pos.parse(data)
    old = pos_parser._FAST
    pos_parser._FAST = False
    try:
        slow = pos.parse(data)
    finally:
        pos_parser._FAST = old
    assert fast == slow


@settings(max_examples=100, deadline=None)
@given(st.text(st.sampled_from(MOVE_CHARS), min_size=1, max_size=10))
def test_hypothesis_decode_big5_names(text):
    """Big5 move names always read right, even alone (ties go to Big5)."""
    assert decode_name(text.encode("cp950")) == (text, "big5")


@settings(max_examples=100, deadline=None)
@given(st.text(st.sampled_from(MOVE_CHARS), min_size=1, max_size=10))
def test_hypothesis_decode_gbk_names(text):
    """GBK move names read right alone unless their bytes are also plausible Big5; then
    the name is flagged for file context, and the file's characters settle it."""
    raw = text.encode("gbk")
    got, codec, ambiguous = pos_names._decode(raw)
    assert (got == text and codec == "gbk") or ambiguous
    assert decode_name(raw, frozenset(MOVE_CHARS)) == (text, "gbk")


@settings(max_examples=60, deadline=None)
@given(st.text(st.sampled_from(MOVE_CHARS), min_size=1, max_size=6), st.sampled_from(["big5", "gbk"]))
def test_hypothesis_writer_picks_bytes_that_read_back(text, codec):
    f = PosFile([Pose(1, text, name_codec=codec)])
    assert pos.parse(pos.serialize(f)).get(1).name == text


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(["big5", "gbk"]), st.data())
def test_hypothesis_decode_is_lossless(codec, data):
    """Any text the codec can write decodes to a text that re-encodes to the same bytes."""
    enc = "cp950" if codec == "big5" else "gbk"
    ch = st.characters(min_codepoint=0x20, max_codepoint=0xFFFF).filter(
        lambda c: _encodable(c, enc) and not c.isspace())
    text = data.draw(st.text(ch, min_size=1, max_size=8))
    raw = text.encode(enc)
    got, picked = decode_name(raw)
    if picked == "mixed":
        return
    assert got.encode({"big5": "cp950", "gbk": "gbk", "ascii": "ascii"}[picked]) == raw


def _encodable(c: str, enc: str) -> bool:
    try:
        c.encode(enc)
        return True
    except UnicodeEncodeError:
        return False


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=300))
def test_hypothesis_garbage_raises_only_format_error(data):
    try:
        f = pos.parse(data)
    except FormatError as e:
        assert e.line is not None and e.line >= 1
        return
    assert pos.serialize(f) == data


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_hypothesis_mutated_text_raises_only_format_error(data):
    lines = SMALL.split(b"\n")
    for _ in range(data.draw(st.integers(1, 4))):
        k = data.draw(st.integers(0, len(lines) - 1))
        op = data.draw(st.sampled_from(["drop", "dup", "junk", "swap"]))
        if op == "drop":
            del lines[k]
        elif op == "dup":
            lines.insert(k, lines[k])
        elif op == "junk":
            lines[k] = lines[k] + data.draw(st.sampled_from([b" {", b" }", b" 1", b"#", b'"', b",",
                                                              b"x", b"\xa4", b" nan"]))
        else:
            j = data.draw(st.integers(0, len(lines) - 1))
            lines[k], lines[j] = lines[j], lines[k]
        if not lines:
            lines = [b""]
    text = b"\n".join(lines)
    try:
        f = pos.parse(text)
    except FormatError as e:
        assert e.line is not None and 1 <= e.line <= text.count(b"\n") + 1
        old = pos_parser._FAST
        pos_parser._FAST = False
        try:
            with pytest.raises(FormatError) as ei:
                pos.parse(text)
        finally:
            pos_parser._FAST = old
        assert ei.value.line == e.line                 # both paths blame the same line
        return
    assert pos.serialize(f) == text
    assert pos.parse(pos.serialize(f)) == f


@pytest.fixture(scope="module")
def p0_head() -> list:
    return real_file("P0.pos").read_bytes().split(b"\n")[:600]


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_hypothesis_mutated_real_text(p0_head, data):
    """Edits of the real file's first 600 lines: FormatError on both paths at the same
    line, or a file that round-trips."""
    lines = list(p0_head)
    for _ in range(data.draw(st.integers(1, 3))):
        k = data.draw(st.integers(0, len(lines) - 1))
        op = data.draw(st.sampled_from(["drop", "dup", "junk"]))
        if op == "drop":
            del lines[k]
        elif op == "dup":
            lines.insert(k, lines[k])
        else:
            lines[k] = lines[k] + data.draw(st.sampled_from([b" {", b" }", b" 7", b"#x", b'"', b"{}"]))
    text = b"\n".join(lines)
    try:
        f = pos.parse(text)
    except FormatError as e:
        old = pos_parser._FAST
        pos_parser._FAST = False
        try:
            with pytest.raises(FormatError) as ei:
                pos.parse(text)
        finally:
            pos_parser._FAST = old
        assert ei.value.line == e.line
        return
    assert pos.serialize(f) == text
    assert pos.parse(pos.serialize(f)) == f
