"""``pos.parse`` against the parser before issue 16, run from its revision in a child
process (tests/formats/_baseline.py; the baseline of ``pos_parse_vs_previous`` in bench_formats.py): the same objects, every
field and type, the same layout handles (so the same bytes are written back), and the same
errors, on the real files, the sample character, random valid files and random byte
mutations.  Guards the name-decoding changes made since and keeps the baseline honest."""
from __future__ import annotations

import random
from pathlib import Path
from typing import Callable

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from meteor_anim.formats import pos
from meteor_anim.errors import FormatError
from tests.conftest import real_file
from tests.formats._mutate import mutate
from tests.formats.test_pos import SMALL, pos_files

from tests.formats._baseline import previous_outcome

_PREVIOUS = """
from meteor_anim.formats import pos
def call(data, path):
    return pos.parse(data, path)
"""

_POSE_FIELDS = ("id", "name", "name_raw", "name_codec", "source", "start", "end", "loop_start",
                "loop_end", "effect_type", "effect_id", "link", "extra", "_name_read")


def _same_obj(u, v, where: str) -> None:
    assert type(u) is type(v), where
    for f in u.__slots__:
        if f in ("_keys", "_order"):       # only recorded for the writer's re-read
            continue
        x, y = getattr(u, f), getattr(v, f)
        assert x == y and type(x) is type(y), f"{where}.{f}: {x!r} != {y!r}"


def assert_same(a: pos.PosFile, b: pos.PosFile) -> None:
    assert (a.newline, a.header, a._header_raw) == (b.newline, b.header, b._header_raw)
    assert len(a.poses) == len(b.poses)
    for x, y in zip(a.poses, b.poses):
        for f in _POSE_FIELDS:
            assert getattr(x, f) == getattr(y, f) and type(getattr(x, f)) is type(getattr(y, f)), (x.id, f)
        assert (x._raw, x._trail) == (y._raw, y._trail), x.id
        for name in ("segments", "attacks", "drags", "next_poses"):
            lx, ly = getattr(x, name), getattr(y, name)
            assert len(lx) == len(ly), (x.id, name)
            for i, (u, v) in enumerate(zip(lx, ly)):
                _same_obj(u, v, f"pose {x.id} {name}[{i}]")
    assert a == b


def outcome(parse: Callable[..., pos.PosFile], data: bytes):
    try:
        return ("ok", parse(data, "x.pos"))
    except FormatError as e:
        return ("error", str(e), getattr(e, "line", None))


def assert_same_outcome(data: bytes):
    new = outcome(pos.parse, data)
    old = previous_outcome(_PREVIOUS, data, "x.pos")
    assert new[0] == old[0], (new, old)
    if new[0] == "ok":
        assert_same(new[1], old[1])
        return new[1]
    assert new == old
    return None


@pytest.mark.parametrize("name", ["P0.pos", "P1.pos"])
def test_real_tables_read_exactly_as_before(name: str) -> None:
    data = real_file(name).read_bytes()
    for d in (data, data.replace(b"\n", b"\r\n")):
        f = assert_same_outcome(d)
        assert f is not None and pos.serialize(f) == d


def test_sample_table_reads_exactly_as_before(sample_folder: Path) -> None:
    data = (sample_folder / "P0.pos").read_bytes()
    f = assert_same_outcome(data)
    assert f is not None and pos.serialize(f) == data


_EDITS = [
    (b"Pose 1\n{}", b"Pose 1\n{ }"), (b"Pose 1\n{}", b"Pose 1 {}"), (b"Pose 1\n{}", b"Pose 1\n{\n}"),
    (b"Pose 1\n{}", b"Pose 1\n\n  # note\n{}"), (b"Pose 1\n{}", b"Pose 1\n{}\nPose 1\n{}"),
    (b"Pose 1\n{}", b"Pose 1\n"), (b"Pose 1\n{}", b"Pose 1\n{"), (b"Pose 1\n{}", b"pose 1\n{}"),
    (b"Pose 1\n{}", b"POSE 01\n{}"), (b"Pose 1\n{}", b"Pose +1\n{}"), (b"Pose 1\n{}", b"Pose 1.0\n{}"),
    (b"Pose 1\n{}", b"Pose 2147483648\n{}"), (b"Pose 1\n{}", b"Pose 1 2\n{}"), (b"Pose 1\n{}", b"Pose 1#x\n{}"),
    (b"Pose 1\n{}", b"Pose 1 #x {y} \"z\r\n{}"), (b"Pose 1\n{}", b"Pose\n{}"), (b"Pose 1\n{}", b"Pose 1\n{}\n}"),
    (b"Pose 1\n{}", b"Pose 1\n{}\nStart 5"), (b"Pose 1\n{}", b"Pose 1\n{}\n\x01"),
    (b"source     1", b"source     1 # one"), (b"source     1", b"source 1\n  source 2"),
    (b"source     1", b"source 1.5"), (b"source     1", b"source 1e3"), (b"source     1", b"source 1_0"),
    (b"source     1", b"source -1"), (b"source     1", b"source 99999999999"), (b"source     1", b"Source 1"),
    (b"source     1", b"source"), (b"source     1", b"source 1 2"), (b"source     1", b"sour\x01ce 1"),
    (b"source     1", b"Foo 1"), (b"source     1", b"Foo"), (b"source     1", b"Foo\n  {\n  }"),
    (b"source     1", b"source\t\x0b1\x0c"), (b"source     1", b"source \xa01"), (b"source     1", b"{ source 1"),
    (b"Speed 0", b"Speed 0.5"), (b"Speed 0", b"Speed 1e-1"), (b"Speed 0", b"Speed -.5"), (b"Speed 0", b"Speed nan"),
    (b"Speed 0", b"Speed 1e13"), (b"Speed 0", b"Speed 12345678901234567"), (b"Speed 0", b"Speed 5."),
    (b"Start 1\n    End   2", b"Start 1"), (b"Start 1\n    End   2", b"End 2"),
    (b"  Blend\n  {", b"  Blend {"), (b"  Blend\n  {", b"  Blend\n  {}\n  {"), (b"  Blend\n  {", b"  blend\n\n  {"),
    (b"  Blend\n  {", b"  Blend\n  Blend\n  {"), (b"  Blend\n  {", b"  Blend 1\n  {"),
    (b"    Start 1\n    End   2", b"    Start 1\n    End   2\n    Blend\n    {\n    }"),
    (b"EffectID   Pos000", b"EffectID   Pos{000"), (b"EffectID   Pos000", b"EffectID   \"Pos\""),
    (b"EffectID   Pos000", b"EffectID Pos000\n  EffectID Pos001"),
    (b"Color  255,255,198", b"Color  256,255,198"), (b"Color  255,255,198", b"Color  255,255"),
    (b"Color  255,255,198", b"Color  1,2,3"), (b"Color  255,255,198", b"Color 255, 255, 198"),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone = "weapon"'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'Bones= "a","b"\n  "c"'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone = "a",\n    Start 1\n    "b"'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone = "a"\n    bone = "b"'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone = "a",,"b"'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone "a", "b"'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone = "a#b"'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone = "a\n'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone = ""'),
    (b'bone = "bau R Hand", "bad L Foot",\n           "weapon",', b'bone = "a"\n\n   # c\n   "b"'),
    (b"TargetPose  096", b'TargetPose  "096"'), (b"TargetPose  096", b"TargetPose  096\n    TargetPose  097"),
    (b"NextPose\n", b"NextPose\n\n"), (b"NextPose\n", b"Next\n"), (b"\n}\nPose 1", b"\n}}\nPose 1"),
    (b"\n}\nPose 1", b"\n} x\nPose 1"), (b"\n}\nPose 1", b"\nPose 1"), (b"# a comment", b"junk"),
    (b"# a comment", b"\x00"), (b"# a comment", b"{"),
]


@pytest.mark.parametrize("old,new", _EDITS)
def test_unusual_and_broken_poses_behave_as_before(old: bytes, new: bytes) -> None:
    assert old in SMALL
    assert_same_outcome(SMALL.replace(old, new, 1))


def test_odd_files_behave_as_before() -> None:
    for data in (b"", b"\n", b"   \n\t\n", b"# only a comment\n", b"Pose 1\n{}", b"Pose 1\r\n{}\r\n",
                 b"\n" * 100 + b"Pose 1\n{}\n", b"Pose 1\n{}\n" * 3, b"}" * 9, b"Pose 1\n{\n" + b"a 1\n" * 50 + b"}\n"):
        assert_same_outcome(data)


def test_long_lines_and_big_files_behave_as_before() -> None:
    assert_same_outcome(b"Pose 1\n{\n  EffectID " + b"x" * (1 << 16) + b"\n}\n")
    big = SMALL * ((1 << 20) // len(SMALL) + 1)
    assert_same_outcome(big.replace(b"Pose 1\n{}", b"Pose 9\n{}"))    # duplicate ids: an error


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pos_files())
def test_random_valid_files_read_as_before(f: pos.PosFile) -> None:
    data = pos.serialize(f)
    g = assert_same_outcome(data)
    assert g == f and pos.serialize(g) == data


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.randoms(use_true_random=False), st.integers(1, 6))
def test_random_mutations_fail_or_read_as_before(rng: random.Random, edits: int) -> None:
    """Bytes flipped, inserted or deleted: the same object or the same FormatError (line and
    message) as the previous parser, never another exception."""
    data = mutate(SMALL, rng, edits, b"0123456789.+-eE_ \t\r\n#{}\",=PpoSsBbAa\xa0\x85\x01", move_lines=True)
    assert_same_outcome(data)
