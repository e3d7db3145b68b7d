"""The numpy ``.skc`` reader (issue 16) against the reader it replaced, run from its
revision in a child process (tests/formats/_baseline.py): the same objects, field by field, on the real meshes, on the
sample character's mesh and on random files; the same errors on broken ones; and the same
bytes written back."""
from __future__ import annotations

import random
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from meteor_anim.formats import skc
from tests.formats._mutate import mutate
from meteor_anim.errors import FormatError
from tests.conftest import real_file
from tests.formats.test_skc import REAL, _bytes, _mini, skc_files

from tests.formats._baseline import previous_outcome

_PREVIOUS = """
from meteor_anim.formats import skc
def call(data, path):
    return skc.parse(data, path)
"""

_ARRAYS = ("vertices", "uvs", "influence_counts", "influence_bones", "influence_weights",
           "triangles", "triangle_materials", "vertex_lines")


def assert_same(a: skc.SkcFile, b: skc.SkcFile) -> None:
    """Every field, the layout and the array dtypes, not just ``==`` (which ignores layout)."""
    assert (a.header, a.newline, a.static_count, a.dynamic_count, a._final_newline) == \
           (b.header, b.newline, b.static_count, b.dynamic_count, b._final_newline)
    assert len(a.skins) == len(b.skins)
    for sa, sb in zip(a.skins, b.skins):
        assert sa.name == sb.name and sa._layout == sb._layout
        assert [vars(m) for m in sa.materials] == [vars(m) for m in sb.materials]
        for f in _ARRAYS:
            x, y = getattr(sa, f), getattr(sb, f)
            assert x.dtype == y.dtype and x.shape == y.shape, f
            assert np.array_equal(x, y), f
            if x.dtype.kind == "f":    # -0.0 and 0.0 are different values to write
                assert np.array_equal(np.signbit(x), np.signbit(y)), f
    assert a == b


def outcome(parse: Callable[[bytes], skc.SkcFile], data: bytes):
    """("ok", file) or ("error", message, line); any other exception propagates."""
    try:
        return ("ok", parse(data))
    except FormatError as e:
        return ("error", str(e), getattr(e, "line", None))


def assert_same_outcome(data: bytes) -> Optional[skc.SkcFile]:
    new = outcome(lambda d: skc.parse(d, "x.skc"), data)
    old = previous_outcome(_PREVIOUS, data, "x.skc")
    assert new[0] == old[0], (new, old)
    if new[0] == "ok":
        assert_same(new[1], old[1])
        return new[1]
    assert new == old
    return None


@pytest.mark.parametrize("name", REAL)
def test_real_meshes_read_exactly_as_before(name: str) -> None:
    data = real_file(name).read_bytes()
    f = assert_same_outcome(data)
    assert f is not None and skc.serialize(f) == data
    crlf = data.replace(b"\n", b"\r\n")
    g = assert_same_outcome(crlf)
    assert g is not None and skc.serialize(g) == crlf


def test_sample_mesh_reads_exactly_as_before(sample_folder: Path) -> None:
    data = (sample_folder / "p0.skc").read_bytes()
    f = assert_same_outcome(data)
    assert f is not None and skc.serialize(f) == data and f.skins[0].num_vertices > 100


@pytest.mark.parametrize("edit", [
    lambda t: t.replace(" v ", " V ", 1),                     # upper-case keyword: the loop
    lambda t: t.replace("vt 1.000 0.000", "VT 1.000 0.000"),
    lambda t: t.replace("Bones 1  3", "bones 1  3"),
    lambda t: t.replace("1.00000   0.00000   0.00000", "1e0   0.00000   0.00000"),
    lambda t: t.replace("1.00000   0.00000   0.00000", "+1.   -.0   0"),
    lambda t: t.replace("Bones 1  3 1.00000", "Bones 1  3 1.00000  # comment"),
    lambda t: t.replace("  Triangles: 2", "\n  \t\n  Triangles: 2"),  # blank lines
    lambda t: t.replace("    f 3  1   1   3   2", "\n    f 3  1   1   3   2"),
    lambda t: t.replace("f 3  1", "F 3  1"),
    lambda t: t.replace("f 3  1", "f 03  1"),
    lambda t: t.replace("f 3  1   1   3   2", "f 3  1   1   3   2 7"),
    lambda t: t.replace("f 3  1   1   3   2", "f 3  1   1   3"),
    lambda t: t.replace("f 3  1   1   3   2", "f 3  1   1   3   +2"),
    lambda t: t.replace("f 3  1   1   3   2", "f 3  1   1   3   -2"),
    lambda t: t.replace("f 3  1   1   3   2", "f 3  1   1   3   1_0"),
    lambda t: t.replace("f 3  1   1   3   2", "f 3  1   1   3   99999999999999999999"),
    lambda t: t.replace("Bones 1  3", "Bones 1  -3"),
    lambda t: t.replace("Bones 1  3", "Bones 1.0  3"),
    lambda t: t.replace("Bones 1  3", "Bones 0  3"),
    lambda t: t.replace("Bones 1  3", "Bones 33  3"),
    lambda t: t.replace("Bones 1  3 1.00000", "Bones 2  3 1.00000"),
    lambda t: t.replace("Bones 1  3 1.00000", "Bones 1  3.0 1.00000"),
    lambda t: t.replace("Bones 1  3 1.00000", "Bones 1  3 -1.00000"),
    lambda t: t.replace("Bones 1  3 1.00000", "Bones 1  3 1.2.3"),
    lambda t: t.replace("Bones 1  3 1.00000", "Bones 1  3 1234567890123456.5"),
    lambda t: t.replace("Bones 1  3 1.00000", "Bones 1  3 1e13"),
    lambda t: t.replace("1.00000   1.00000   2.00000", "1.00000   1.00000   -"),
    lambda t: t.replace("1.00000   1.00000   2.00000", "1.00000   1.00000   ."),
    lambda t: t.replace("1.00000   1.00000   2.00000", "1.00000   1.00000   5-"),
    lambda t: t.replace("1.00000   1.00000   2.00000", "1.00000   1.00000   1_0.5"),
    lambda t: t.replace("1.00000   1.00000   2.00000", "1.00000   1.00000   \xa02.0"),
    lambda t: t.replace("1.00000   1.00000   2.00000", "1.00000\t1.00000\x0b2.00000"),
    lambda t: t.replace("1.00000   1.00000   2.00000", "123456789.123456 1.00000 2.00000"),
    lambda t: t.replace("1.00000   1.00000   2.00000", "-123456789.12345 1.00000 2.00000"),
    lambda t: t.replace("1.00000   1.00000   2.00000", "1.00000   1.00000"),
    lambda t: t.replace("Vertices: 4", "Vertices: 5"),
    lambda t: t.replace("Vertices: 4", "Vertices: 3"),
    lambda t: t.replace("Triangles: 2", "Triangles: 1"),
    lambda t: t.replace("Triangles: 2", "Triangles: 3"),
])
def test_unusual_and_broken_blocks_behave_as_before(edit) -> None:
    """Everything the numpy path does not take goes to the old loop: same result, same error."""
    text = "\n".join(_mini()) + "\n"
    data = edit(text).encode("latin-1")
    assert data != text.encode("latin-1")
    assert_same_outcome(data)


def test_numpy_chunks_join_up(monkeypatch: pytest.MonkeyPatch) -> None:
    """Blocks longer than one numpy pass (``_NP_LINES``) read as one."""
    data = real_file("p0_300.skc").read_bytes()
    monkeypatch.setattr(skc, "_NP_LINES", 7)
    f = assert_same_outcome(data)
    assert f is not None and skc.serialize(f) == data


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(skc_files())
def test_random_valid_files_read_as_before(f: skc.SkcFile) -> None:
    data = skc.serialize(f)
    g = assert_same_outcome(data)
    assert g is not None
    if b"\n" in data:
        assert g == f


_MINI = _bytes(_mini())


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.randoms(use_true_random=False), st.integers(1, 6))
def test_random_mutations_fail_or_read_as_before(rng: random.Random, edits: int) -> None:
    """Bytes flipped, inserted or deleted: the same object or the same FormatError (line
    and message) as the previous reader, never another exception."""
    assert_same_outcome(mutate(_MINI, rng, edits, b"0123456789.+-eE_ \t\r\n#vVtfF\xa0\x85\x1c{}"))


@pytest.mark.parametrize("name", REAL)
def test_real_meshes_take_the_numpy_path(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The shipped meshes never need the per-line loops (else the equality above would
    only compare the old code with itself)."""
    def refuse(*args, **kwargs):
        raise AssertionError("per-line loop used")
    monkeypatch.setattr(skc, "_vertex_block_loop", refuse)
    data = real_file(name).read_bytes()
    f = skc.parse(data)
    assert skc.serialize(f) == data
    lines = data.split(b"\n")
    f_lines = sum(1 for ln in lines if ln.split()[:1] == [b"f"])
    assert sum(s.num_triangles for s in f.skins) == f_lines
