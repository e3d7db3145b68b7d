"""Tests for the .skc skinned-mesh reader/writer: real files, round trips, failure modes."""
from __future__ import annotations

import re
from pathlib import Path
from typing import List

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from meteor_anim import formats
from meteor_anim.formats import skc
from meteor_anim.errors import FormatError
from tests.conftest import real_file

REAL = ["p0.skc", "p0_800.skc", "p0_300.skc", "p1.skc", "p1_800.skc", "p1_300.skc"]
#: Measured on the shipped files (highest "Bones k" of any vertex line).
MAX_INFL = {"p0.skc": 3, "p0_800.skc": 3, "p0_300.skc": 3,
            "p1.skc": 4, "p1_800.skc": 4, "p1_300.skc": 4}


def _read(name: str) -> bytes:
    return real_file(name).read_bytes()


def _header_count(data: bytes, key: bytes) -> int:
    m = re.search(rb"^\s*" + key + rb":\s*(\d+)", data, re.M)
    assert m is not None
    return int(m.group(1))


# --------------------------------------------------------------------------- real files


@pytest.mark.parametrize("name", REAL)
def test_real_file_counts_match_headers(name: str) -> None:
    data = _read(name)
    f = skc.parse(data, name)
    assert (f.static_count, f.dynamic_count) == (1, 0)
    assert len(f.skins) == 1 and f.static_skins == f.skins and f.dynamic_skins == []
    s = f.skins[0]
    assert s.name.upper() == "S_01"
    assert s.num_vertices == _header_count(data, b"Vertices")
    assert s.num_triangles == _header_count(data, b"Triangles")
    assert len(s.materials) == _header_count(data, b"Materials") == 5
    assert s.vertices.shape == (s.num_vertices, 3) and s.vertices.dtype == np.float64
    assert s.uvs.shape == (s.num_vertices, 2)
    assert s.influence_bones.shape == (s.num_vertices, s.max_influences)
    assert s.influence_bones.dtype == np.int32 and s.influence_counts.dtype == np.int32
    assert s.triangles.dtype == np.int32 and s.triangles.max() < s.num_vertices
    assert s.triangle_materials.max() < len(s.materials)
    assert f.header[0].startswith("#") and f.newline == "\n"


@pytest.mark.parametrize("name", REAL)
def test_real_file_influences(name: str) -> None:
    data = _read(name)
    s = skc.parse(data).skins[0]
    assert s.max_influences == MAX_INFL[name]
    # histogram against an independent count of the "Bones k" fields in the text
    ks = [int(k) for k in re.findall(rb"Bones\s+(\d+)", data)]
    assert np.bincount(s.influence_counts).tolist() == np.bincount(ks).tolist()
    assert skc.influence_histogram([s]) == {k: ks.count(k) for k in sorted(set(ks))}
    # weights are 5-decimal roundings of a partition of unity
    np.testing.assert_allclose(s.influence_weights.sum(axis=1), 1.0, atol=1.1e-5)
    mask = np.arange(s.max_influences)[None, :] >= s.influence_counts[:, None]
    assert (s.influence_weights[mask] == 0).all() and (s.influence_bones[mask] == 0).all()
    # a standing character: feet near z=0, 30-40 units tall (Z up)
    assert -0.5 < s.vertices[:, 2].min() < 1 and 30 < s.vertices[:, 2].max() < 40


@pytest.mark.parametrize("name", REAL)
def test_real_file_vertex_lines_point_at_v_lines(name: str) -> None:
    data = _read(name)
    s = skc.parse(data).skins[0]
    text = data.split(b"\n")
    first, last = int(s.vertex_lines[0]), int(s.vertex_lines[-1])
    assert text[first - 1].split()[0] == b"v" and text[first - 2].split()[0] == b"Vertices:"
    assert text[last].split()[0] == b"Triangles:"
    assert np.array_equal(np.diff(s.vertex_lines), np.ones(s.num_vertices - 1))
    x = float(text[first - 1].split()[1])
    assert s.vertices[0, 0] == x


def test_p0_materials() -> None:
    s = skc.parse(_read("p0.skc")).skins[0]
    assert [m.texture for m in s.materials] == ["nm001b01.tga", "nm001b01.tga", "nm001f01.JPG",
                                                "nm001f01.JPG", "nm001b01.tga"]
    assert [m.option for m in s.materials] == ["ALPHA", "ALPHA", "NONE", "NONE", "ALPHA"]
    assert [m.two_side for m in s.materials] == [False, False, False, True, True]
    for m in s.materials:
        assert m.has_texture and m.extra == {}
        assert m.color_key == (0, 0, 0, 0) and m.opacity == 1.0
        assert m.ambient == m.diffuse == m.specular == (1.0, 1.0, 1.0)
        assert m.emissive == (0.0, 0.0, 0.0)


def test_texture_names_differ_in_case_between_lods(data_dir: Path) -> None:
    """The LOD names the face texture .jpg, the full mesh .JPG; only a case-insensitive
    match finds the file on disk."""
    full = {m.texture for m in skc.parse(_read("p0.skc")).skins[0].materials}
    lod = {m.texture for m in skc.parse(_read("p0_800.skc")).skins[0].materials}
    assert "nm001f01.JPG" in full and "nm001f01.jpg" in lod
    on_disk = {p.name.lower() for p in (data_dir / "textures").iterdir()}
    for name in REAL:
        for m in skc.parse(_read(name)).skins[0].materials:
            assert m.texture.lower() in on_disk


def test_p1_800_positions_use_three_decimals() -> None:
    """One LOD was exported with %.3f positions; the writer keeps that per skin."""
    data = _read("p1_800.skc")
    s = skc.parse(data).skins[0]
    assert s._layout.position_decimals == 3
    assert skc.parse(_read("p1.skc")).skins[0]._layout.position_decimals == 5


@pytest.mark.parametrize("name", REAL)
def test_real_file_round_trip_is_byte_identical(name: str) -> None:
    data = _read(name)
    f = skc.parse(data)
    out = skc.serialize(f)
    assert out == data
    assert skc.parse(out) == f


def test_read_write_dispatch(tmp_path: Path) -> None:
    f = formats.read(real_file("p0_300.skc"))
    assert isinstance(f, skc.FILE_TYPE)
    out = formats.write(f, tmp_path / "copy.skc")
    assert out.read_bytes() == _read("p0_300.skc")


def test_check_bones_on_real_file() -> None:
    bnc = real_file("P0.bnc").read_bytes()
    nbones = int(re.search(rb"Bones:\s*(\d+)", bnc).group(1))
    data = _read("p0.skc")
    f = skc.parse(data, "p0.skc", num_bones=nbones)       # every index fits the skeleton
    skc.check_bones(f, nbones)
    s = f.skins[0]
    with pytest.raises(FormatError) as e:
        skc.parse(data, "p0.skc", num_bones=s.influence_bones.max())
    r = int(np.argmax((s.influence_bones == s.influence_bones.max()).any(axis=1)))
    assert e.value.line == s.vertex_lines[r]
    assert e.value.path == "p0.skc" and "bone 29" in e.value.reason


# --------------------------------------------------------------------------- synthetic files


def _mini() -> List[str]:
    """A small valid file of our own: 2 materials, 4 vertices, 2 triangles."""
    return [
        "# made for the tests",                                         # 1
        "Static Skins: 1 Dynamic Skins: 0",                             # 2
        "Static Skin body",                                             # 3
        "{",                                                            # 4
        "  Materials: 2",                                               # 5
        "  Material",                                                   # 6
        "    Texture   skin.tga",                                       # 7
        "    ColorKey  0 0 0 0",                                        # 8
        "    Ambient   1.000 1.000 1.000",                              # 9
        "    Diffuse   1.000 1.000 1.000",                              # 10
        "    Specular  1.000 1.000 1.000",                              # 11
        "    Emissive  0.000 0.000 0.000",                              # 12
        "    Opacity   1.000",                                          # 13
        "    Option    NONE",                                           # 14
        "    TwoSide   FALSE",                                          # 15
        "  Material",                                                   # 16
        "    Texture   NULL",                                           # 17
        "    ColorKey  1 2 3 4",                                        # 18
        "    Ambient   0.500 0.500 0.500",                              # 19
        "    Diffuse   1.000 1.000 1.000",                              # 20
        "    Specular  0.000 0.000 0.000",                              # 21
        "    Emissive  0.000 0.000 0.000",                              # 22
        "    Opacity   0.250",                                          # 23
        "    Option    ALPHA",                                          # 24
        "    TwoSide   TRUE",                                           # 25
        "  Vertices: 4",                                                # 26
        "    v   0.00000   0.00000   0.00000 vt 0.000 0.000 Bones 1  0 1.00000",                # 27
        "    v   1.00000   0.00000   0.00000 vt 1.000 0.000 Bones 2  0 0.50000  1 0.50000",     # 28
        "    v   0.00000   1.00000   0.00000 vt 0.000 1.000 Bones 5  0 0.20000  1 0.20000  2 "
        "0.20000  3 0.20000  4 0.20000",                                                        # 29
        "    v   1.00000   1.00000   2.00000 vt 1.000 1.000 Bones 1  3 1.00000",                # 30
        "  Triangles: 2",                                               # 31
        "    f 3  0   0   1   2",                                       # 32
        "    f 3  1   1   3   2",                                       # 33
        "}",                                                            # 34
    ]


def _bytes(lines: List[str]) -> bytes:
    return ("\n".join(lines) + "\n").encode("latin-1")


def test_mini_parses_and_round_trips() -> None:
    data = _bytes(_mini())
    f = skc.parse(data, "mini.skc")
    s = f.skins[0]
    assert s.name == "body" and s.max_influences == 5
    assert s.influence_counts.tolist() == [1, 2, 5, 1]
    assert s.influence_bones[2].tolist() == [0, 1, 2, 3, 4]
    assert s.influence_bones[0].tolist() == [0, 0, 0, 0, 0]
    assert s.vertex_lines.tolist() == [27, 28, 29, 30]
    assert s.triangles.tolist() == [[0, 1, 2], [1, 3, 2]]
    assert s.triangle_materials.tolist() == [0, 1]
    m = s.materials[1]
    assert not m.has_texture and m.color_key == (1, 2, 3, 4) and m.opacity == 0.25
    assert m.option == "ALPHA" and m.two_side and m.ambient == (0.5, 0.5, 0.5)
    assert skc.serialize(f) == data


def test_crlf_inline_brace_extra_keys_and_dynamic_skin() -> None:
    lines = _mini()
    lines[1] = "Static Skins: 1 Dynamic Skins: 1"
    lines[2] = "Static Skin body {"
    del lines[3]
    lines.insert(14, "    Shininess 12 extra words")
    dyn = _mini()[2:]
    dyn[0] = "Dynamic Skin cape"
    lines += dyn
    data = ("\r\n".join(lines) + "\r\n").encode()
    f = skc.parse(data)
    assert f.newline == "\r\n" and (f.static_count, f.dynamic_count) == (1, 1)
    assert [s.name for s in f.skins] == ["body", "cape"] and f.is_dynamic(1) and not f.is_dynamic(0)
    assert f.skins[0].materials[0].extra == {"Shininess": "12 extra words"}
    assert f.skins[1].vertex_lines[0] == 27 + 32
    out = skc.serialize(f)
    assert out == data
    assert skc.parse(out) == f


def test_lowercase_keywords_and_comments_accepted() -> None:
    lines = _mini()
    lines[6] = "    texture   skin.tga   # comment"
    lines[14] = "    twoside   false"
    lines[27] = lines[27].replace("Bones", "bones") + "  # trailing comment"
    f = skc.parse(_bytes(lines))
    assert f.skins[0].materials[0].texture == "skin.tga"
    assert skc.parse(skc.serialize(f)) == f


def test_names_keep_their_bytes() -> None:
    """Big5 texture names contain 0xA0, which Python's str.split treats as a space."""
    lines = _mini()
    raw = _bytes(lines).replace(b"skin.tga", b"\xa4\xa0\xaa\xba.tga")
    f = skc.parse(raw)
    assert f.skins[0].materials[0].texture.encode("latin-1") == b"\xa4\xa0\xaa\xba.tga"
    assert skc.serialize(f) == raw


def _mut(index: int, text: str):
    def f(lines: List[str]) -> List[str]:
        lines[index - 1] = text
        return lines
    return f


def _ins(index: int, text: str):
    def f(lines: List[str]) -> List[str]:
        lines.insert(index - 1, text)
        return lines
    return f


def _del(index: int):
    def f(lines: List[str]) -> List[str]:
        del lines[index - 1]
        return lines
    return f


V1 = "    v   0.00000   0.00000   0.00000 vt 0.000 0.000 Bones 1  0 1.00000"

BAD = {
    # counts that disagree with the lines present
    "vertices count beyond file": (_mut(26, "  Vertices: 999999999"), 26, "only"),
    "vertices count too big": (_mut(26, "  Vertices: 5"), 31, "only 4 'v' lines"),
    "vertices count too small": (_mut(26, "  Vertices: 3"), 30, "more 'v' lines"),
    "triangles count too big": (_mut(31, "  Triangles: 3"), 34, "only 2 'f' lines"),
    "triangles count too small": (_mut(31, "  Triangles: 1"), 33, "more 'f' lines"),
    "materials count too big": (_mut(5, "  Materials: 3"), 26, "found 2 Material blocks"),
    "materials count too small": (_mut(5, "  Materials: 1"), 16, "more Material blocks"),
    "skin count too big": (_mut(2, "Static Skins: 2 Dynamic Skins: 0"), 34, "end of file"),
    "skin count huge": (_mut(2, "Static Skins: 2000000000 Dynamic Skins: 0"), 2, "only"),
    "negative count": (_mut(26, "  Vertices: -1"), 26, "out of range"),
    # malformed numbers, nan/inf
    "bad float": (_mut(28, V1.replace("0.00000   0.00000", "1.2.3   0.00000", 1)), 28, "'1.2.3'"),
    "nan position": (_mut(28, V1.replace("0.00000", "nan", 1)), 28, "finite"),
    "inf uv": (_mut(29, V1.replace("vt 0.000", "vt inf")), 29, "finite"),
    "nan weight": (_mut(30, V1.replace("1.00000", "nan")), 30, "finite"),
    "huge position": (_mut(27, V1.replace("0.00000", "1e300", 1)), 27, "finite"),
    "bad count word": (_mut(26, "  Vertices: four"), 26, "'four'"),
    "bad bone index": (_mut(27, V1.replace(" 0 1.00000", " x 1.00000")), 27, "'x'"),
    # Python's float()/int() read "1_0" as 10; no exporter writes digit separators
    "underscore in position": (_mut(28, V1.replace("0.00000", "1_0.0", 1)), 28, "'1_0.0'"),
    "underscore in weight": (_mut(28, V1.replace("1.00000", "1.0_0")), 28, "'1.0_0'"),
    "underscore in bone": (_mut(28, V1.replace(" 0 1.00000", " 1_0 1.00000")), 28, "'1_0'"),
    "underscore in triangle": (_mut(33, "    f 3  1   1_0   3   2"), 33, "'1_0'"),
    # influences
    "zero influences": (_mut(27, "    v 0 0 0 vt 0 0 Bones 0"), 27, "at least 1"),
    "negative influences": (_mut(27, "    v 0 0 0 vt 0 0 Bones -2 0 1 0 1"), 27, "at least 1"),
    "too many influences": (_mut(27, "    v 0 0 0 vt 0 0 Bones 99" + " 0 0.01" * 99), 27, "limit"),
    "Bones k beyond tokens": (_mut(27, V1.replace("Bones 1", "Bones 2")), 27, "needs 4 values"),
    "extra tokens": (_mut(27, V1 + " 3"), 27, "extra"),
    "negative bone": (_mut(28, V1.replace(" 0 1.00000", " -1 1.00000")), 28, "negative"),
    "giant bone": (_mut(28, V1.replace(" 0 1.00000", " 99999999999999999999 1.00000")), 28,
                   "out of range"),
    "negative weight": (_mut(30, V1.replace("1.00000", "-0.50000")), 30, "negative"),
    "missing vt": (_mut(27, V1.replace("vt", "uv")), 27, "expected 'v x y z"),
    # triangles
    "vertex index too big": (_mut(33, "    f 3  1   1   4   2"), 33, "vertex index 4"),
    "negative vertex index": (_mut(32, "    f 3  0  -1   1   2"), 32, "vertex index -1"),
    "material index too big": (_mut(33, "    f 3  2   1   3   2"), 33, "material index 2"),
    "quad": (_mut(33, "    f 4  1   1   3   2"), 33, "only triangles"),
    "short triangle": (_mut(33, "    f 3  1   1   3"), 33, "6 fields"),
    "bad triangle int": (_mut(33, "    f 3  1   1   3.5   2"), 33, "'3.5'"),
    # structure and materials
    "bad skins line": (_mut(2, "Skins: 1"), 2, "Static Skins"),
    "no brace": (_del(4), 4, "expected '{'"),
    "no closing brace": (_del(34), 33, "end of file"),
    "trailing data": (_ins(35, "junk"), 35, "after the last"),
    "wrong skin keyword": (_mut(3, "Dynamic Skin body"), 3, "Static Skin"),
    "material lacks key": (_del(13), 6, "lacks opacity"),
    "duplicate key": (_ins(8, "    Texture   other.tga"), 8, "duplicate"),
    "bad TwoSide": (_mut(15, "    TwoSide   MAYBE"), 15, "TRUE or FALSE"),
    "bad colour count": (_mut(9, "    Ambient   1.000 1.000"), 9, "needs 3"),
    "bad ColorKey": (_mut(8, "    ColorKey  0 0 0 0.5"), 8, "'0.5'"),
    "empty texture": (_mut(7, "    Texture"), 7, "needs a value"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_failure_modes_name_the_line(case: str) -> None:
    edit, line, fragment = BAD[case]
    data = _bytes(edit(_mini()))
    with pytest.raises(FormatError) as e:
        skc.parse(data, "bad.skc")
    assert e.value.path == "bad.skc"
    assert e.value.line == line, str(e.value)
    assert fragment in e.value.reason, str(e.value)


def test_header_lines_limited() -> None:
    data = b"#\n" * (skc.MAX_HEADER_LINES - 1) + _bytes(_mini())   # _mini has 1 header line
    assert len(skc.parse(data).header) == skc.MAX_HEADER_LINES
    with pytest.raises(FormatError) as e:
        skc.parse(b"\n" + data)
    assert e.value.line == skc.MAX_HEADER_LINES + 2 and "before the counts line" in e.value.reason


def test_empty_and_comment_only_files() -> None:
    for data in (b"", b"# only a comment\n\n"):
        with pytest.raises(FormatError) as e:
            skc.parse(data)
        assert "empty" in e.value.reason


def test_garbage_is_a_format_error() -> None:
    rng = np.random.default_rng(1)
    base = _bytes(_mini())
    for _ in range(300):
        b = bytearray(base)
        for i in rng.integers(0, len(b), 3):
            b[i] = int(rng.integers(0, 256))
        try:
            skc.parse(bytes(b))
        except FormatError:
            pass


def test_check_bones_too_small() -> None:
    f = skc.parse(_bytes(_mini()), "mini.skc")
    skc.check_bones(f, 5)
    with pytest.raises(FormatError) as e:
        skc.check_bones(f, 4, "mini.skc")
    assert e.value.line == 29 and "bone 4" in e.value.reason and e.value.path == "mini.skc"
    with pytest.raises(FormatError) as e:
        skc.parse(_bytes(_mini()), num_bones=3)
    assert e.value.line == 29  # vertex 2 on line 29 is the first to use bone 3
    # padding beyond a vertex's count is never checked
    f.skins[0].influence_bones[0, 1:] = 1000
    skc.check_bones(f, 5)


def test_serialize_rejects_inconsistent_objects() -> None:
    f = skc.parse(_bytes(_mini()))
    s = f.skins[0]
    bad_cases = [
        lambda: setattr(f, "static_count", 2),
        lambda: s.triangles.__setitem__((0, 0), 4),
        lambda: s.triangle_materials.__setitem__(0, 2),
        lambda: s.influence_counts.__setitem__(0, 0),
        lambda: s.vertices.__setitem__((0, 0), np.nan),
        lambda: setattr(s.materials[0], "texture", "two words "),
        lambda: setattr(s.materials[0], "texture", ""),
        lambda: s.materials[0].extra.__setitem__("Texture", "x"),
        lambda: s.materials[0].extra.update({"Gloss": "1", "GLOSS": "2"}),
        lambda: setattr(f, "header", ["not a comment"]),
        lambda: setattr(s, "name", "名"),
    ]
    for make_bad in bad_cases:
        f = skc.parse(_bytes(_mini()))
        s = f.skins[0]
        make_bad()
        with pytest.raises(ValueError):
            skc.serialize(f)


def test_equality_ignores_padding_and_layout() -> None:
    a = skc.parse(_bytes(_mini()))
    b = skc.parse(_bytes(_mini()))
    assert a == b
    b.skins[0].influence_weights[0, 3] = 7.0           # padding
    b.skins[0]._layout.position_decimals = 3
    b.skins[0].vertex_lines[:] = 0
    assert a == b
    b.skins[0].influence_weights[2, 4] = 0.3
    assert a != b
    c = skc.parse(_bytes(_mini()))
    c.skins[0].materials[1].two_side = False
    assert a != c
    assert a != "not a file"


def test_writer_never_merges_tokens() -> None:
    """%10.5f of -1234.5 fills the field; the writer still separates the values."""
    f = skc.parse(_bytes(_mini()))
    f.skins[0].vertices[0] = [-1234.5, 123456.25, 1.2345678e-9]
    out = skc.serialize(f)
    assert b"v -1234.50000 123456.25000 1.2345678e-09 vt" in out
    assert skc.parse(out) == f


# --------------------------------------------------------------------------- hypothesis

_LETTERS = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
_word = st.builds(lambda a, b: a + b, st.sampled_from(_LETTERS),
                  st.text(_LETTERS + "0123456789_.-", max_size=10))
_fl = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
_col = st.tuples(_fl, _fl, _fl)


def _not_keyword(w: str) -> bool:
    lw = w.lower()
    return lw not in skc._KNOWN_KEYS and lw not in skc._RESERVED and not lw.startswith("vertices")


@st.composite
def materials(draw) -> skc.Material:
    return skc.Material(
        texture=draw(st.one_of(st.just("NULL"), st.just("null"), _word.map(lambda w: w + ".TGA"))),
        color_key=draw(st.tuples(*[st.integers(0, 255)] * 4)),
        ambient=draw(_col), diffuse=draw(_col), specular=draw(_col), emissive=draw(_col),
        opacity=draw(st.floats(0, 1)),
        option=draw(st.one_of(st.sampled_from(["ALPHA", "NONE"]), _word)),
        two_side=draw(st.booleans()),
        extra=draw(st.dictionaries(_word.filter(_not_keyword), st.lists(_word, max_size=3)
                                   .map(" ".join), max_size=2)
                   .filter(lambda d: len({k.lower() for k in d}) == len(d))),
    )


@st.composite
def skins(draw) -> skc.Skin:
    mats = draw(st.lists(materials(), min_size=1, max_size=3))
    n = draw(st.integers(0, 12))
    counts = draw(st.lists(st.integers(1, 8), min_size=n, max_size=n))
    k = (max(counts) if counts else 0) + draw(st.integers(0, 2))     # extra padding columns
    arr = lambda elems, shape: np.array(draw(st.lists(elems, min_size=int(np.prod(shape)),  # noqa: E731
                                                      max_size=int(np.prod(shape)))),
                                        dtype=float).reshape(shape)
    weights = arr(st.one_of(st.floats(0, 1e3), st.sampled_from([0.5, 0.33333, 1.0])), (n, k))
    t = draw(st.integers(0, 10)) if n else 0
    s = skc.Skin(
        name=draw(_word), materials=mats,
        vertices=arr(st.one_of(_fl, st.sampled_from([1.5, -0.0, 2.87744])), (n, 3)),
        uvs=arr(st.floats(-10, 10), (n, 2)),
        influence_counts=np.array(counts, dtype=np.int32),
        influence_bones=arr(st.integers(0, 300), (n, k)).astype(np.int32),
        influence_weights=weights,
        triangles=arr(st.integers(0, max(n - 1, 0)), (t, 3)).astype(np.int32),
        triangle_materials=arr(st.integers(0, len(mats) - 1), (t,)).astype(np.int32),
    )
    s._layout.position_decimals = draw(st.sampled_from([3, 5]))
    s._layout.brace_inline = draw(st.booleans())
    return s


@st.composite
def skc_files(draw) -> skc.SkcFile:
    sk = draw(st.lists(skins(), min_size=0, max_size=3))
    nd = draw(st.integers(0, len(sk)))
    header = draw(st.lists(st.one_of(st.just(""), _word.map(lambda w: "# " + w),
                                     st.just("#\t\ttabs")), max_size=3))
    return skc.SkcFile(skins=sk, header=header, newline=draw(st.sampled_from(["\n", "\r\n"])),
                       static_count=len(sk) - nd, dynamic_count=nd,
                       _final_newline=draw(st.booleans()))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(skc_files())
def test_hypothesis_round_trip(f: skc.SkcFile) -> None:
    out = skc.serialize(f)
    if b"\n" not in out:       # a one-line file without final newline shows no line ending
        f.newline = "\n"
    g = skc.parse(out)
    assert g == f
    # Decimals are re-detected from the text; when no value of a skin fits the layout's
    # decimals the detection sees more digits, so bytes settle after at most one trip.
    again = skc.serialize(g)
    assert skc.parse(again) == f
    assert skc.serialize(skc.parse(again)) == again
    for s in g.skins:
        assert s.influence_bones.shape[1] == s.max_influences
