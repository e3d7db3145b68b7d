"""The combo table reader/writer (formats/characteract) on the game's two versions and on
generated tables: byte-identical round trips, the records as the remake reads them, errors
with the line."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import List, Tuple

import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.formats import characteract as ca
from meteor_anim.errors import FormatError
from meteor_anim.model.folder import GameFolder
from tests.conftest import real_file

MIRROR = Path("/work/.mirror/365082218+meteor_original_ios/repo")
V907 = "Assets/Resource/Version/Resources/9.07/characteract.bytes"


def _v907() -> bytes:
    """The 9.07 table from a local mirror of the remake (never committed here); skips without it."""
    git = shutil.which("git")
    if git is None or not MIRROR.exists():
        pytest.skip(f"the 9.07 characteract comes from a mirror of the remake at {MIRROR}, not present")
    r = subprocess.run([git, "-C", str(MIRROR), "show", f"HEAD:{V907}"], capture_output=True, timeout=60)
    if r.returncode:
        pytest.skip(f"{V907} not in the mirror")
    return r.stdout


@pytest.fixture(scope="module", params=["1.07", "9.07"])
def game_table(request) -> Tuple[str, bytes]:
    if request.param == "1.07":
        return "1.07", real_file("characteract").read_bytes()
    return "9.07", _v907()


def test_game_tables_round_trip_byte_identical(game_table) -> None:
    version, data = game_table
    t = ca.parse(data, f"characteract-{version}")
    assert ca.serialize(t) == data
    # both versions have 160 groups (the key map's rows go up to 160)
    assert len(t.groups) == 160 and [g.row for g in t.groups] == list(range(1, 161))
    crlf = data.replace(b"\n", b"\r\n")
    t2 = ca.parse(crlf)
    assert t2.newline == "\r\n" and ca.serialize(t2) == crlf
    assert [(g.first, g.last) for g in t2.groups] == [(g.first, g.last) for g in t.groups]
    assert [(k.source, k.targets) for k in t2.links] == [(k.source, k.targets) for k in t.links]


def test_the_107_table_read_by_hand() -> None:
    """Records checked against the file as read in a text editor."""
    t = formats.read(real_file("characteract"))
    assert isinstance(t, ca.CharacterAct)
    g = {x.row: x for x in t.groups}
    assert (g[1].first, g[1].last, g[1].line) == (200, 200, 1)
    assert (g[61].first, g[61].last) == (295, 297)          # the blade's J row
    assert (g[160].first, g[160].last) == (568, 569)
    links = {k.source: k for k in t.links}
    assert links[295].targets == [296, 303] and links[295].line == 267
    assert links[296].targets == [297, 301, 303, 572, 565]
    assert links[542].targets == [542]
    # 412's record runs over lines 342-354, 109 targets
    assert links[412].line == 342 and len(links[412].targets) == 109 and links[412].targets[-1] == 568
    assert t.counts() == {"groups": 160, "grouped_poses": 225, "links": 158, "link_targets": 985,
                          "comment_lines": 11}
    # the weapon headings are Big5: 刀 before the blade's links, 匕首 before the knife's
    texts = [s for c in t.records if isinstance(c, ca.Comment) for s in c.texts]
    assert "刀" in texts and "匕首 & 558" in texts and "~~" in texts


def test_the_907_table_read_by_hand() -> None:
    t = ca.parse(_v907())
    g = {x.row: x for x in t.groups}
    assert (g[4].first, g[4].last) == (203, 204)             # 1.07 has group(203) there
    links = {k.source: k for k in t.links}
    assert links[250].targets.count(259) == 2               # a repeat, kept as written
    assert links[543].targets == [467, 474, 541]
    # lines 205-207 are commented-out links: comments, not links
    assert 206 not in links and 207 not in links


def test_read_and_write_by_name(tmp_path) -> None:
    data = real_file("characteract").read_bytes()
    t = formats.read(real_file("characteract"))
    out = formats.write(t, tmp_path / "CharacterAct")
    assert out.read_bytes() == data
    assert formats.read(tmp_path / "CharacterAct") == t
    (tmp_path / "character.act").write_bytes(b"group(1)\n")
    assert isinstance(formats.read(tmp_path / "character.act"), ca.CharacterAct)
    with pytest.raises(FormatError, match="characteract"):
        formats.read(tmp_path / "nothing.txt")


def test_folder_finds_the_table(chars_dir, tmp_path) -> None:
    gf = GameFolder(chars_dir.parent)
    assert gf.characteract is not None and gf.characteract.name.lower() == "characteract"
    sub = tmp_path / "Data" / "Act"
    sub.mkdir(parents=True)
    (sub / "CharacterAct").write_bytes(b"group(1)\n")
    assert GameFolder(tmp_path).characteract == sub / "CharacterAct"


def test_an_edited_record_is_written_canonically_keeping_its_comment() -> None:
    data = b"group( 200 )  # first\r\n# heading\r\n\r\n295(296,\r\n  303)\r\n"
    t = ca.parse(data)
    assert ca.serialize(t) == data
    t.groups[0].last = 202
    t.links[0].targets.append(310)
    out = ca.serialize(t)
    assert out == b"group(200-202) # first\r\n# heading\r\n\r\n295(296,303,310)\r\n"
    back = ca.parse(out)
    assert (back.groups[0].first, back.groups[0].last) == (200, 202) and back.links[0].targets == [296, 303, 310]
    made = ca.CharacterAct(records=[ca.Group(1, 3), ca.Link(1, [2])])
    made.renumber()
    assert ca.serialize(made) == b"group(1-3)\n1(2)\n" and made.groups[0].row == 1


@pytest.mark.parametrize("data, line, words", [
    (b"group(200)\nfoo(1)\n", 2, "expected group"),
    (b"group(200)\n\n12(1,2,\n# c\n", 3, "ends with ','"),
    (b"group(5-3)\n", 1, "ends before it starts"),
    (b"1(2)\ngroup(1-5000)\n", 2, "spans 5000"),
    (b"1(1234567)\n", 1, "beyond the largest pose id"),
    (b"1(2,,3)\n", 1, "empty target"),
    (b"1(2)\n2(3)\x00\n", 2, "NUL"),
    (b"\xa4\x4d(1)\n", 1, "expected group"),
    (b"1(2)x\n", 1, "expected group"),
    (b"group(1)\n25(2\r5)\n", 2, "expected group"),        # found by the fuzzer (int() took '2\r5')
    (b"group(1\x0b)\n", 1, "expected group"),
])
def test_errors_name_the_line(data: bytes, line: int, words: str) -> None:
    with pytest.raises(FormatError) as e:
        ca.parse(data, "characteract")
    assert e.value.line == line and words in str(e.value) and "characteract:" in str(e.value)


def test_limits_are_checked_before_the_memory_is_spent() -> None:
    with pytest.raises(FormatError, match="more than 10000 records"):
        ca.parse(b"1()\n" * (ca.MAX_RECORDS + 1))
    with pytest.raises(FormatError, match="more than 10000 lines"):
        ca.parse(b"1(" + b"2,\n" * ca.MAX_RECORD_LINES + b"3)\n")
    with pytest.raises(FormatError, match="targets"):
        ca.parse(b"1(" + (b"2," * 20_000 + b"\n") * 6 + b"3)\n")          # one link, 120 001 targets
    with pytest.raises(FormatError, match="targets in all"):
        ca.parse((b"1(" + b"2," * 20_000 + b"3)\n") * 6)                  # six links, 120 006 in all
    with pytest.raises(FormatError, match="bytes long"):
        ca.parse(b"#" * (1 << 17))


# ------------------------------------------------------------------------ property tests
_blank = st.sampled_from(["", " ", "\t", "  "])
_id = st.integers(0, ca.MAX_POSE_ID)
_comment = st.sampled_from(["", "# 刀", "#~~", "# 匕首 & 558", "#x"])


@st.composite
def _tables(draw) -> Tuple[bytes, List[Tuple[str, int, List[int]]]]:
    """A table's text with random spacing, case, comments and line breaks, and its records."""
    nl = draw(st.sampled_from(["\n", "\r\n"]))
    lines, recs = [], []
    for _ in range(draw(st.integers(0, 12))):
        kind = draw(st.sampled_from(["group", "link", "comment"]))
        pad, tail = draw(_blank), draw(_comment)
        if kind == "comment":
            lines.append(pad + tail)
            continue
        if kind == "group":
            a = draw(st.integers(0, 1000))
            b = a + draw(st.integers(0, 5))
            word = draw(st.sampled_from(["group", "GROUP", "Group"]))
            body = f"{word}({a})" if a == b and draw(st.booleans()) else f"{word}({a}{draw(_blank)}-{b})"
            recs.append(("group", a, [b]))
            lines.append(pad + body + (" " + tail if tail else ""))
            continue
        src = draw(_id)
        targets = draw(st.lists(_id, max_size=8))
        if len(targets) > 2 and draw(st.booleans()):      # over two lines, a comment between
            cut = draw(st.integers(1, len(targets) - 1))
            first = f"{src}(" + ",".join(map(str, targets[:cut])) + ","
            rest = "  " + ",".join(map(str, targets[cut:])) + ")"
            lines += [pad + first, "# between", rest]
        else:
            lines.append(pad + f"{src}({','.join(map(str, targets))})" + (" " + tail if tail else ""))
        recs.append(("link", src, targets))
    text = nl.join(lines) + (nl if lines and draw(st.booleans()) else "")
    return text.encode("cp950"), recs


@settings(max_examples=200, deadline=None)
@given(_tables())
def test_generated_tables_round_trip_and_read_as_written(case) -> None:
    data, recs = case
    t = ca.parse(data)
    assert ca.serialize(t) == data
    got = [("group", r.first, [r.last]) if isinstance(r, ca.Group) else ("link", r.source, r.targets)
           for r in t.records if not isinstance(r, ca.Comment)]
    assert got == recs
    assert [g.row for g in t.groups] == list(range(1, len(t.groups) + 1))
    # a changed table writes canonically and reads back as changed
    for k in t.links:
        k.targets = k.targets[::-1]
    assert [k.targets for k in ca.parse(ca.serialize(t)).links] == [k.targets for k in t.links]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200) | st.text("group()0123456789,-# \n\r\tx", max_size=80).map(str.encode))
def test_any_bytes_read_or_raise_format_error(data: bytes) -> None:
    try:
        t = ca.parse(data)
    except FormatError as e:
        assert e.line is None or e.line >= 1
        return
    assert ca.serialize(t) == data
