"""The .amb frame reader and writer."""
from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import meteor_anim
from meteor_anim.formats import FormatError, MeteorError, amb, bnc
from tests.conftest import real_file

REAL = [("p0.amb", "P0.bnc", 650), ("p1.amb", "P1.bnc", 1058)]


def header(bones=30, dummies=6, frames=1, fps=30, magic=b"BANIM") -> bytes:
    return struct.pack("<5s4i", magic, bones, dummies, frames, fps)


def synthetic(frames=4, bones=3, dummies=2, first=1, fps=30, seed=0) -> amb.AmbFile:
    rng = np.random.default_rng(seed)
    return amb.AmbFile.from_arrays(
        fps=fps,
        frame_numbers=np.arange(first, first + frames),
        root_positions=rng.normal(size=(frames, 3)),
        rotations=rng.normal(size=(frames, bones, 4)),
        dummy_parents=(["NULL", "b1", "d0", "b2"] * 10)[:dummies],
        dummy_positions=rng.normal(size=(frames, dummies, 3)),
        dummy_rotations=rng.normal(size=(frames, dummies, 4)),
    )


def error_of(data: bytes) -> FormatError:
    with pytest.raises(FormatError) as ei:
        amb.parse(data, "x.amb")
    assert ei.value.path == "x.amb" and ei.value.line is None
    return ei.value


# --------------------------------------------------------------------------- real files

@pytest.mark.parametrize("name,_bnc,frames", REAL)
def test_real_file_reads_with_header_counts(name, _bnc, frames):
    path = real_file(name)
    a = meteor_anim.read(path)
    assert isinstance(a, amb.AmbFile)
    assert (a.num_bones, a.num_dummies, a.num_frames, a.fps) == (30, 6, frames, 30)
    assert path.stat().st_size == 21 + frames * 698 == 21 + a.num_frames * a.record_size
    assert a.frame_numbers.tolist() == list(range(frames))  # source 1 numbers from 0
    assert (a.first_frame, a.last_frame) == (0, frames - 1)
    assert np.all(a.flags == -1)
    assert a.rotations.shape == (frames, 30, 4) and a.rotations.dtype == np.float32
    assert a.root_positions.shape == (frames, 3)
    assert a.dummy_positions.shape == (frames, 6, 3) and a.dummy_rotations.shape == (frames, 6, 4)
    assert a.dummy_parents[0].tolist() == [b"NULL", b"b13", b"d3", b"b17", b"d5", b"b25"]


def test_p0_size_matches_brief():
    assert real_file("p0.amb").stat().st_size == 21 + 650 * 698 == 453721


@pytest.mark.parametrize("name,bnc_name,_f", REAL)
def test_frame0_is_the_bnc_rest_pose(name, bnc_name, _f):
    a = amb.parse(real_file(name).read_bytes())
    sk = bnc.parse(real_file(bnc_name).read_bytes())
    q = a.rotations[0].astype(np.float64)
    r = sk.rotations[:sk.num_bones]
    err = np.minimum(np.abs(q - r).max(axis=1), np.abs(q + r).max(axis=1))  # q ~ -q
    assert err.max() < 1e-5
    dq = a.dummy_rotations[0].astype(np.float64)
    dr = sk.rotations[sk.num_bones:]
    assert np.minimum(np.abs(dq - dr).max(axis=1), np.abs(dq + dr).max(axis=1)).max() < 1e-5
    # the tags name the same parents as the .bnc references
    assert [t.decode() for t in a.dummy_parents[0]] == sk.parent_refs[sk.num_bones:]


@pytest.mark.parametrize("name,_b,_f", REAL)
def test_real_round_trip_is_byte_identical(name, _b, _f):
    data = real_file(name).read_bytes()
    a = amb.parse(data)
    assert amb.serialize(a) == data
    assert amb.parse(amb.serialize(a)) == a


@pytest.mark.parametrize("name,_b,_f", REAL)
def test_real_mmap_equals_parse(name, _b, _f):
    path = real_file(name)
    m = amb.open_mmap(path)
    assert isinstance(m.records, np.memmap)
    assert m == amb.parse(path.read_bytes())
    assert amb.serialize(m) == path.read_bytes()


def test_parse_does_not_copy():
    data = real_file("p0.amb").read_bytes()
    a = amb.parse(data)
    buf = np.frombuffer(data, np.uint8)
    assert np.shares_memory(a.records, buf)
    assert np.shares_memory(a.rotations, buf)
    assert not a.records.flags.writeable


def test_write_through_package(tmp_path):
    src = real_file("p1.amb")
    out = meteor_anim.write(meteor_anim.read(src), tmp_path / "p1.amb")
    assert out.read_bytes() == src.read_bytes()


# --------------------------------------------------------------------------- layout / API

def test_record_dtype_is_packed_and_matches_layout():
    dt = amb.record_dtype(30, 6)
    assert dt.itemsize == amb.record_size(30, 6) == 698
    assert dt.fields["flag"][1] == 0 and dt.fields["frame"][1] == 4
    assert dt.fields["root_position"][1] == 8 and dt.fields["rotations"][1] == 20
    assert dt.fields["dummies"][1] == 20 + 16 * 30
    assert amb.record_dtype(0, 0).itemsize == 20


def test_views_match_struct_decoding():
    a = synthetic(frames=3, bones=2, dummies=2)
    data = amb.serialize(a)
    rs = a.record_size
    base = 21 + 2 * rs  # third record
    flag, fno, x, y, z = struct.unpack_from("<2i3f", data, base)
    assert (flag, fno) == (-1, 3)
    assert np.array_equal(a.root_positions[2], np.float32([x, y, z]))
    assert np.array_equal(a.rotations[2, 1], np.float32(struct.unpack_from("<4f", data, base + 20 + 16)))
    d1 = base + 20 + 16 * 2 + 33
    tag, = struct.unpack_from("5s", data, d1)
    assert tag == b"b1\0\0\0" and a.dummy_parents[2, 1] == b"b1"
    assert np.array_equal(a.dummy_positions[2, 1], np.float32(struct.unpack_from("<3f", data, d1 + 5)))
    assert np.array_equal(a.dummy_rotations[2, 1], np.float32(struct.unpack_from("<4f", data, d1 + 17)))


def test_frame_indices_consecutive_fast_path():
    a = synthetic(frames=10, first=1)
    assert a.frame_indices(1) == 0 and isinstance(a.frame_indices(1), int)
    assert a.frame_indices(np.array([10, 1, 5])).tolist() == [9, 0, 4]
    assert a.frame_indices(np.arange(1, 11).reshape(2, 5)).shape == (2, 5)
    assert a.frame_indices(np.array([], dtype=np.int64)).shape == (0,)


def test_frame_indices_missing_frame_is_meteor_error():
    a = synthetic(frames=10, first=1)
    with pytest.raises(amb.FrameNotFoundError) as ei:
        a.frame_indices(0)
    assert isinstance(ei.value, MeteorError) and isinstance(ei.value, KeyError)
    assert "0" in str(ei.value) and "1..10" in str(ei.value)
    with pytest.raises(amb.FrameNotFoundError, match="11"):
        a.frame_indices(np.array([3, 11]))
    with pytest.raises(TypeError):
        a.frame_indices(np.array([1.5]))


def test_frame_indices_non_consecutive_numbers():
    a = amb.AmbFile.from_arrays(
        fps=30, frame_numbers=[5, 3, 9, 3], root_positions=np.zeros((4, 3)),
        rotations=np.zeros((4, 1, 4)), dummy_parents=np.zeros((0,), "S5"),
        dummy_positions=np.zeros((4, 0, 3)), dummy_rotations=np.zeros((4, 0, 4)))
    assert a.frame_indices(np.array([9, 5, 3])).tolist() == [2, 0, 1]  # first record with 3
    with pytest.raises(amb.FrameNotFoundError):
        a.frame_indices(4)


def test_empty_file():
    data = header(bones=2, dummies=1, frames=0)
    a = amb.parse(data)
    assert a.num_frames == 0 and a.first_frame is None and a.rotations.shape == (0, 2, 4)
    assert amb.serialize(a) == data
    with pytest.raises(amb.FrameNotFoundError):
        a.frame_indices(0)


def test_from_arrays_checks_shapes():
    with pytest.raises(ValueError, match="dummy_rotations"):
        amb.AmbFile.from_arrays(fps=30, frame_numbers=[0], root_positions=np.zeros((1, 3)),
                                rotations=np.zeros((1, 2, 4)), dummy_parents=["NULL"],
                                dummy_positions=np.zeros((1, 1, 3)), dummy_rotations=np.zeros((1, 2, 4)))
    with pytest.raises(ValueError, match="at most 5"):
        amb.AmbFile.from_arrays(fps=30, frame_numbers=[0], root_positions=np.zeros((1, 3)),
                                rotations=np.zeros((1, 2, 4)), dummy_parents=["toolong"],
                                dummy_positions=np.zeros((1, 1, 3)), dummy_rotations=np.zeros((1, 1, 4)))


def test_synthetic_character_amb_numbers_from_one(tmp_path):
    a = synthetic(frames=100, bones=30, dummies=6, first=1)
    p = meteor_anim.write(a, tmp_path / "character.amb")
    back = meteor_anim.read(p)
    assert back == a and back.first_frame == 1 and back.frame_indices(100) == 99


# --------------------------------------------------------------------------- failure modes

def test_error_shorter_than_header():
    e = error_of(b"BANIM\x1e\0\0\0")
    assert e.offset == 9 and "21-byte header" in e.reason


def test_error_empty_input():
    assert error_of(b"").offset == 0


def test_error_wrong_magic():
    e = error_of(header(magic=b"BANIN", frames=0))
    assert e.offset == 0 and "BANIN" in e.reason


@pytest.mark.parametrize("field,kw,offset", [("bone", dict(bones=-1), 5), ("bone", dict(bones=10 ** 6), 5),
                                             ("dummy", dict(dummies=-3), 9), ("dummy", dict(dummies=5000), 9),
                                             ("frame", dict(frames=-1), 13),
                                             ("fps", dict(fps=0), 17), ("fps", dict(fps=-30), 17),
                                             ("fps", dict(fps=10 ** 6), 17)])
def test_error_bad_counts(field, kw, offset):
    args = dict(frames=0) | kw
    e = error_of(header(**args))
    assert e.offset == offset and field in e.reason


def test_error_truncated_records():
    data = amb.serialize(synthetic(frames=4, bones=3, dummies=2))
    rs = amb.record_size(3, 2)
    e = error_of(data[:-10])
    assert e.offset == len(data) - 10
    assert f"expected {len(data)} bytes" in e.reason and f"found {len(data) - 10}" in e.reason
    assert "3 whole records" in e.reason and f"{rs - 10} bytes" in e.reason


def test_error_trailing_bytes():
    data = amb.serialize(synthetic(frames=4))
    e = error_of(data + b"\0\0\0")
    assert e.offset == len(data) and "3 trailing bytes" in e.reason


def test_error_huge_frame_count_checked_before_allocating():
    e = error_of(header(frames=2 ** 31 - 1))
    assert e.offset == 21 and "expected" in e.reason


def test_mmap_errors(tmp_path):
    p = tmp_path / "bad.amb"
    p.write_bytes(header(frames=2))
    with pytest.raises(FormatError) as ei:
        amb.open_mmap(p)
    assert ei.value.offset == 21 and ei.value.path == str(p)
    with pytest.raises(FormatError, match="not found"):
        amb.open_mmap(tmp_path / "missing.amb")
    p.write_bytes(header(bones=1, dummies=0, frames=0))
    assert amb.open_mmap(p).num_frames == 0


# --------------------------------------------------------------------------- hypothesis

_tags = st.binary(min_size=0, max_size=5).map(lambda b: b.rstrip(b"\0"))


@st.composite
def amb_files(draw):
    nb = draw(st.integers(0, 40))
    nd = draw(st.integers(0, 40))
    nf = draw(st.integers(0, 6))
    f32 = st.floats(width=32, allow_nan=True, allow_infinity=True)

    def arr(*shape):
        n = int(np.prod(shape))
        return np.array(draw(st.lists(f32, min_size=n, max_size=n)), dtype=np.float32).reshape(shape)

    first = draw(st.integers(-(2 ** 31), 2 ** 31 - 1 - nf))
    tags = np.array(draw(st.lists(_tags, min_size=nf * nd, max_size=nf * nd)), dtype="S5").reshape(nf, nd)
    return amb.AmbFile.from_arrays(
        fps=draw(st.integers(1, amb.MAX_FPS)),
        frame_numbers=np.arange(first, first + nf, dtype=np.int64),
        root_positions=arr(nf, 3), rotations=arr(nf, nb, 4), dummy_parents=tags,
        dummy_positions=arr(nf, nd, 3), dummy_rotations=arr(nf, nd, 4),
        flags=draw(st.lists(st.integers(-(2 ** 31), 2 ** 31 - 1), min_size=nf, max_size=nf)))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                     HealthCheck.data_too_large])
@given(amb_files())
def test_hypothesis_round_trip_objects(a):
    data = amb.serialize(a)
    back = amb.parse(data)
    assert back == a
    assert amb.serialize(back) == data
    assert np.array_equal(back.rotations.view(np.uint32), a.rotations.view(np.uint32))  # NaN payloads too


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 40), st.integers(0, 40), st.integers(0, 4), st.data())
def test_hypothesis_round_trip_raw_bytes(nb, nd, nf, data):
    body = data.draw(st.binary(min_size=nf * amb.record_size(nb, nd), max_size=nf * amb.record_size(nb, nd)))
    raw = header(nb, nd, nf, 30) + body
    a = amb.parse(raw)
    assert amb.serialize(a) == raw
