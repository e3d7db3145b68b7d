"""The BVH reader: property tests against the tests' own BVH writer, the exporter's files,
and the errors a broken file must give (FormatError with the line)."""
from __future__ import annotations

import math
from typing import List, Tuple

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from meteor_anim.errors import FormatError
from meteor_anim.inputs import bvh

from tests.outputs.helpers import Bvh, _axis_matrix

CHANNELS = ["Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"]
finite = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False)


@st.composite
def rigs(draw) -> dict:
    """A random hierarchy in depth-first order (each joint hangs from the previous joint
    or one of its ancestors, or starts a new root), random channel lists and motion."""
    n = draw(st.integers(1, 10))
    parents: List[int] = [-1]
    for j in range(1, n):
        chain = []
        k = j - 1
        while k >= 0:
            chain.append(k)
            k = parents[k]
        parents.append(draw(st.sampled_from(chain + [-1])))
    chans = [tuple(draw(st.permutations(CHANNELS))[:draw(st.sampled_from([0, 3, 3, 6, 2]))]) for _ in range(n)]
    offsets = [tuple(draw(finite) for _ in range(3)) for _ in range(n)]
    frames = draw(st.integers(0, 4))
    width = sum(len(c) for c in chans)
    motion = [[draw(st.floats(-720, 720, allow_nan=False)) for _ in range(width)] for _ in range(frames)]
    ft = draw(st.floats(1e-3, 1.0))
    return {"parents": parents, "channels": chans, "offsets": offsets, "motion": motion, "frame_time": ft,
            "eol": draw(st.sampled_from(["\n", "\r\n"])), "indent": draw(st.sampled_from(["", "  ", "\t"]))}


def write_bvh(rig: dict) -> bytes:
    """The tests' own BVH writer (nested blocks from the parent list)."""
    parents, chans, offs = rig["parents"], rig["channels"], rig["offsets"]
    n = len(parents)
    kids: List[List[int]] = [[] for _ in range(n)]
    for j, p in enumerate(parents):
        if p >= 0:
            kids[p].append(j)
    ind = rig.get("indent", "  ")
    lines = ["HIERARCHY"]

    def block(j: int, depth: int) -> None:
        pad = ind * depth
        lines.append(f"{pad}{'ROOT' if parents[j] < 0 else 'JOINT'} J{j}")
        lines.append(pad + "{")
        lines.append(f"{pad}{ind}OFFSET " + " ".join(repr(float(v)) for v in offs[j]))
        lines.append(f"{pad}{ind}CHANNELS {len(chans[j])} " + " ".join(chans[j]))
        for c in kids[j]:
            block(c, depth + 1)
        if not kids[j]:
            lines.extend([f"{pad}{ind}End Site", f"{pad}{ind}{{", f"{pad}{ind}{ind}OFFSET 0 1 0", f"{pad}{ind}}}"])
        lines.append(pad + "}")
    for j in range(n):
        if parents[j] < 0:
            block(j, 0)
    lines += ["MOTION", f"Frames: {len(rig['motion'])}", f"Frame Time: {rig['frame_time']!r}"]
    lines += [" ".join(repr(float(v)) for v in row) for row in rig["motion"]]
    return (rig.get("eol", "\n").join(lines) + rig.get("eol", "\n")).encode("ascii")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rigs())
def test_parse_reads_what_was_written(rig: dict) -> None:
    b = bvh.parse(write_bvh(rig), "gen.bvh")
    n = len(rig["parents"])
    assert b.names == [f"J{j}" for j in range(n)]
    assert b.parents.tolist() == rig["parents"]
    assert np.array_equal(b.offsets, np.array(rig["offsets"], float).reshape(-1, 3))
    assert [tuple(c) for c in b.channels] == [tuple(c) for c in rig["channels"]]
    assert b.frame_time == rig["frame_time"]
    width = sum(len(c) for c in rig["channels"])
    want = np.array(rig["motion"], float).reshape(len(rig["motion"]), width)
    assert b.motion.shape == (len(rig["motion"]), width)
    assert np.array_equal(b.motion, want)


@settings(max_examples=100, deadline=None)
@given(rigs())
def test_channels_compose_in_listed_order(rig: dict) -> None:
    """Rotations are the product of the axis rotations in the order the file lists them;
    position channels replace OFFSET."""
    b = bvh.parse(write_bvh(rig), "gen.bvh")
    rot, pos = b.local_transforms()
    from meteor_anim.runtime import quat
    for f in range(b.num_frames):
        col = 0
        for j, chans in enumerate(rig["channels"]):
            m = np.eye(3)
            t = np.array(rig["offsets"][j], float)
            for c in chans:
                v = rig["motion"][f][col]
                col += 1
                if c.endswith("position"):
                    t["XYZ".index(c[0])] = v
                else:
                    m = m @ _axis_matrix(c[0], math.radians(v))
            assert np.allclose(quat.to_matrix(rot[f, j]), m, atol=1e-9)
            assert np.array_equal(pos[f, j], t)


@settings(max_examples=300, deadline=None)
@given(rigs(), st.data())
def test_damaged_files_raise_format_error_only(rig: dict, data) -> None:
    """Cutting, inserting or overwriting bytes anywhere gives a result or a FormatError
    (with a line number), never another exception."""
    raw = bytearray(write_bvh(rig))
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, len(raw)))
        kind = data.draw(st.sampled_from(["cut", "insert", "set"]))
        junk = data.draw(st.sampled_from([b"{", b"}", b"nan", b"inf", b"-", b"1e999", b"\x00", b"\xff", b" ",
                                          b"\n", b"JOINT", b"End Site", b"MOTION", b"CHANNELS 7", b"Frames: 9",
                                          b"99999999999999"]))
        if kind == "cut":
            del raw[at:at + data.draw(st.integers(1, 50))]
        elif kind == "insert":
            raw[at:at] = junk
        else:
            raw[at:at + len(junk)] = junk
    try:
        b = bvh.parse(bytes(raw), "bad.bvh")
    except FormatError as e:
        assert e.line is not None and e.line >= 1 and "bad.bvh" in str(e)
        return
    assert np.all(np.isfinite(b.motion)) and np.all(np.isfinite(b.offsets))


def _small() -> str:
    return ("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation "
            "Xrotation Yrotation\n  JOINT Spine\n  {\n    OFFSET 0 1 0\n    CHANNELS 3 Zrotation Xrotation "
            "Yrotation\n    End Site\n    {\n      OFFSET 0 1 0\n    }\n  }\n}\nMOTION\nFrames: 2\n"
            "Frame Time: 0.0333333\n0 1 0 0 0 0 0 0 0\n0 1 0 0 0 0 10 20 30\n")


@pytest.mark.parametrize("edit, line, words", [
    (("10 20 30", "10 nan 30"), 20, "unexpected character"),
    (("10 20 30", "10 20"), 20, "expected 18 numbers"),
    (("Frames: 2", "Frames: 99999999"), 17, "more than"),
    (("Frame Time: 0.0333333", "Frame Time: 0"), 18, "Frame Time"),
    (("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"), 9, "unknown channel"),
    (("JOINT Spine", "JOINT Hips"), 6, "appears twice"),
    (("    }\n  }\n}\n", "    }\n  }\n"), 15, "'}' missing"),
    (("OFFSET 0 1 0\n    CHANNELS", "OFFSET 0 x 0\n    CHANNELS"), 8, "expected a number"),
    (("10 20 30", "10 20 1e99"), 20, "beyond"),
])
def test_errors_name_the_line(edit, line, words) -> None:
    text = _small().replace(*edit, 1)
    with pytest.raises(FormatError) as e:
        bvh.parse(text.encode(), "x.bvh")
    assert e.value.line == line and words in str(e.value), str(e.value)


def test_small_file() -> None:
    b = bvh.parse(_small().encode(), "x.bvh")
    assert b.names == ["Hips", "Spine"] and b.parents.tolist() == [-1, 0]
    assert b.end_sites[1] is not None and b.end_sites[0] is None
    assert b.num_frames == 2 and b.num_channels == 9 and b.lines == (16, 19)


def test_reads_the_exporters_bvh(data_dir, tmp_path) -> None:
    """The project's BVH export (real P0) reads with the same joints and numbers as the
    output tests' independent parser."""
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_character
    r = export_character(data_dir, 0, tmp_path, ExportOptions(format="bvh"))
    text = r.paths[0].read_text() if hasattr(r.paths[0], "read_text") else open(r.paths[0]).read()
    ref = Bvh(text)
    b = bvh.parse(text.encode(), "p0.bvh")
    assert b.names == ref.names and b.parents.tolist() == ref.parents
    assert np.array_equal(b.motion, ref.motion) and b.frame_time == ref.frame_time
    assert [list(c) for c in b.channels] == ref.channels


def test_cr_line_endings() -> None:
    b = bvh.parse(_small().replace("\n", "\r").encode(), "cr.bvh")
    assert b.names == ["Hips", "Spine"] and b.num_frames == 2


@pytest.mark.parametrize("junk", ["12 " * 350_000 + "1e99", "1e99 " + "12 " * 350_000, "12 " * 350_000 + "1e"])
def test_long_motion_lines_stay_within_the_memory_bound(junk) -> None:
    """Found by the fuzzer: locating the bad number on a 1 MB line split it into half a
    million objects (22 MB for 1.1 MB).  The bound is the fuzz harness's: 10x the input + 4 MB."""
    import tracemalloc
    data = _small().replace("0 1 0 0 0 0 10 20 30", "0 1 0 0 0 0 10 20 " + junk).encode()
    tracemalloc.start()
    try:
        with pytest.raises(FormatError):
            bvh.parse(data, "long.bvh")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= 10 * len(data) + (4 << 20), peak


def test_a_long_hierarchy_line_is_refused() -> None:
    data = _small().replace("JOINT Spine", "JOINT Spine " + "{ " * 40_000).encode()
    with pytest.raises(FormatError, match="line of .* bytes before MOTION") as e:
        bvh.parse(data, "x.bvh")
    assert e.value.line == 6


@pytest.mark.parametrize("edit, line", [
    (("Frames: 2", "Frames:" + "\t" * 1_000_000 + "x"), 17),
    (("Frame Time", " " * 1_000_000 + "Frame  Tim"), 17),
    (("OFFSET 0 1 0\n    CHANNELS", "OFFSET 0 " + "1" * 60_000 + "x 0\n    CHANNELS"), 8),
    (("10 20 30", "10 20 " + "1" * 1_000_000 + "e"), 20),
])
def test_runs_that_made_the_regexes_backtrack(edit, line) -> None:
    """Found by fuzzing (3 s of CPU for 1 MB): blanks and digits by the million are read in
    one pass (the header by a cursor, numbers by unambiguous patterns)."""
    with pytest.raises(FormatError) as e:
        bvh.parse(_small().replace(*edit, 1).encode(), "x.bvh")
    assert e.value.line == line, str(e.value)
