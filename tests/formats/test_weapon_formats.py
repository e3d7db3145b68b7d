"""The weapon / scene-object formats .gmb, .gmc and .des: every shared game file round
trips byte for byte, bad bytes give a FormatError naming the file and where, and
generated files survive write -> read unchanged (hypothesis)."""
from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import meteor_anim
from meteor_anim.formats import FormatError, des, gmb, gmc
from meteor_anim.formats._geometry import GeoObject, Shader
from tests.conftest import DATA, _need


def _files(*exts):
    out = []
    for sub in ("weapons", "objects"):
        d = DATA / sub
        if d.is_dir():
            out += sorted(p for p in d.iterdir() if p.suffix.lower() in exts)
    return out


def _params(*exts):
    files = _files(*exts)
    return [pytest.param(p, id=p.name) for p in files] or [pytest.param(None, id="no-data")]


@pytest.mark.parametrize("path", _params(".gmb", ".gmc", ".des"))
def test_every_shared_file_round_trips_byte_for_byte(path):
    if path is None:
        _need(DATA / "weapons")
    data = path.read_bytes()
    obj = meteor_anim.read(path)
    mod = {".gmb": gmb, ".gmc": gmc, ".des": des}[path.suffix.lower()]
    assert mod.serialize(obj) == data
    assert mod.parse(mod.serialize(obj)) == obj


def test_shared_sample_counts(data_dir):
    """Numbers read from the files themselves (see the data README): 46 weapon files, the
    header totals agree with the objects except where the game's files do not."""
    weapons = _need(data_dir / "weapons")
    assert len(list(weapons.iterdir())) == 46
    w = meteor_anim.read(weapons / "w7_15.GMC")
    assert [o.name for o in w.objects] == ["Line02", "hgat"]
    assert (w.num_vertices, w.num_faces) == (87, 136) == (w.declared["vertices"], w.declared["faces"])
    assert w.objects[0].face_normals is None and w.objects[1].face_normals is not None
    short = meteor_anim.read(weapons / "w10_4l.GMC")
    assert short.declared["objects"] == 2 and len(short.objects) == 1 and short.unclosed
    d = meteor_anim.read(weapons / "w7_15.des")
    assert [i.name for i in d.items] == ["Line02", "hgat", "d_wpnRS", "d_wpnRE"]
    assert [i.visible for i in d.items] == [True, False, True, True]
    assert d.items[2].position == (-0.003, -20.317, 0.0)
    b = meteor_anim.read(weapons / "W10_0l.gmb")
    assert b.textures == ["W1000.JPG"] and b.declared == (2, 2, 88, 86)
    assert [(o.name, o.num_vertices, o.num_faces) for o in b.objects] == [("W10_0l", 80, 74), ("LatBox", 8, 12)]


def test_every_gmb_face_corner_is_inside_its_object(data_dir):
    for p in _files(".gmb"):
        for o in meteor_anim.read(p).objects:
            assert o.num_faces == 0 or o.faces.max() < o.num_vertices


# ---------------------------------------------------------------------- bad input

def _small_gmb() -> bytes:
    o = GeoObject("box", np.zeros((3, 3)), np.zeros((3, 3)), np.full((3, 4), 255), np.zeros((3, 2)),
                  [0], [[0, 1, 2]], np.zeros((1, 3)))
    return gmb.serialize(gmb.GmbFile.new(["t.jpg"], [Shader()], [o], dummies=0))


def test_gmb_truncated_everywhere_is_a_format_error_with_offset():
    data = _small_gmb()
    for cut in range(len(data)):
        with pytest.raises(FormatError) as e:
            gmb.parse(data[:cut], "x.gmb")
        assert e.value.offset is not None and e.value.path == "x.gmb"


def test_gmb_inflated_counts_are_refused_before_allocation():
    data = bytearray(_small_gmb())
    at = len(gmb.MAGIC)
    data[at:at + 4] = struct.pack("<i", 2 ** 31 - 1)          # textures
    with pytest.raises(FormatError, match="cannot fit") as e:
        gmb.parse(bytes(data), "x.gmb")
    assert e.value.offset == at
    good = _small_gmb()
    i = good.index(b"box") + 3                                 # vertex count of the object
    bad = good[:i] + struct.pack("<i", 10 ** 8) + good[i + 4:]
    with pytest.raises(FormatError, match="cannot fit"):
        gmb.parse(bad, "x.gmb")


def test_gmb_nan_vertex_and_bad_corner_and_trailing_bytes():
    good = _small_gmb()
    i = good.index(b"box") + 3 + 8                             # first vertex x
    with pytest.raises(FormatError, match="finite") as e:
        gmb.parse(good[:i] + struct.pack("<f", float("nan")) + good[i + 4:], "x.gmb")
    assert e.value.offset == i
    j = len(good) - 28 + 4                                     # first corner of the face
    with pytest.raises(FormatError, match="outside"):
        gmb.parse(good[:j] + struct.pack("<i", 7) + good[j + 4:])
    with pytest.raises(FormatError, match="trailing"):
        gmb.parse(good + b"\0")
    with pytest.raises(FormatError, match="magic"):
        gmb.parse(b"GMDL V2.00" + good[10:])


_GMC = b"""# GModel Geometry File V1.0
Textures 1
{
  a.bmp
}
Shaders 1
shader 0
{
  Texture 0 NORMAL
  TwoSide 0
  Blend   DISABLE 1 0
  Opaque  1.000
}
SceneObjects 1 DummeyObjects 0
Vertices 3 Faces 1
Object tri
{
  Vertices 3 Faces 1
v 0 0 0 n 0 0 1 c 255 255 255 255 vt 0 0
v 1 0 0 n 0 0 1 c 255 255 255 255 vt 1 0
v 0 1 0 n 0 0 1 c 255 255 255 255 vt 0 1
f 0 0 1 2
}
"""


@pytest.mark.parametrize("old,new,match", [
    (b"Vertices 3 Faces 1\nv", b"Vertices 3000000 Faces 1\nv", "only"),
    (b"v 0 1 0 n", b"v nan 1 0 n", "finite"),
    (b"v 0 1 0 n", b"v inf 1 0 n", "finite"),
    (b"f 0 0 1 2", b"f 0 0 1 9", "outside"),
    (b"c 255 255 255 255 vt 1 0", b"c 256 255 255 255 vt 1 0", "outside"),
    (b"Shaders 1", b"Shaders 99", "lines"),
    (b"Object tri", b"Object", "name"),
    (b"f 0 0 1 2\n}", b"f 0 0 1 2\n}\njunk", "junk"),
])
def test_gmc_bad_input_names_the_line(old, new, match):
    with pytest.raises(FormatError, match=match) as e:
        gmc.parse(_GMC.replace(old, new), "x.gmc")
    assert e.value.line is not None and e.value.path == "x.gmc"


def test_gmc_small_round_trip_and_edit_rewrites_one_line():
    g = gmc.parse(_GMC)
    assert gmc.serialize(g) == _GMC
    g.objects[0].positions[1, 0] = 2.5
    out = gmc.serialize(g)
    assert out.replace(b"v 2.5 0.0 0.0 n 0.0 0.0 1.0 c 255 255 255 255 vt 1.0 0.0",
                       b"v 1 0 0 n 0 0 1 c 255 255 255 255 vt 1 0") == _GMC
    assert gmc.parse(out).objects[0].positions[1, 0] == 2.5


_DES = b"""# GModel Description File V1.0
SceneObjects 1 DummeyObjects 1
Object w
{
  Position:  0.000  0.000  0.000
  Quaternion: -1.000 0.000 0.000 0.000
  TextureAnimation: 0 0.000 0.000
  Custom:
  {
    visible=0
  }
}
Object d_wpnRS
{
  Position: -0.003 -20.317  0.000
  Quaternion: -1.000 0.000 0.000 0.000
  TextureAnimation: 0 0.000 0.000
  Custom:
  {
  }
}
"""


@pytest.mark.parametrize("old,new,match", [
    (b"Position: -0.003 -20.317  0.000", b"Position: nan -20.317  0.000", "finite"),
    (b"Position: -0.003 -20.317  0.000", b"Position: -0.003 -20.317", "takes 3"),
    (b"SceneObjects 1 DummeyObjects 1", b"SceneObjects x DummeyObjects 1", "integer"),
    (b"  TextureAnimation: 0 0.000 0.000\n  Custom:\n  {\n  }\n}\n", b"", "ends"),
    (b"Quaternion: -1.000 0.000 0.000 0.000\n  TextureAnimation: 0 0.000 0.000\n  Custom:\n  {\n  }",
     b"Quaternion: -1.000 0.000 0.000 0.000\n  Quaternion: 1 0 0 0", "twice"),
    (b"Object d_wpnRS", b"Thing d_wpnRS", "Object"),
])
def test_des_bad_input_names_the_line(old, new, match):
    with pytest.raises(FormatError, match=match) as e:
        des.parse(_DES.replace(old, new), "x.des")
    assert e.value.line is not None


def test_des_items_and_custom_values():
    d = des.parse(_DES)
    assert des.serialize(d) == _DES
    assert [i.visible for i in d.items] == [False, True]
    assert d.find("D_WPNRS") is d.items[1] and d.items[0].value("visible") == "0"


# ---------------------------------------------------------------------- properties

_fin = st.floats(-1e4, 1e4, allow_nan=False, width=32)
_name = st.text(st.characters(min_codepoint=33, max_codepoint=126), min_size=1, max_size=12).filter(
    lambda s: s[0] not in "#{}")


@st.composite
def _objects(draw, f32: bool):
    nv = draw(st.integers(1, 6))
    nf = draw(st.integers(0, 5))
    arr = lambda *shape: np.array(draw(st.lists(_fin, min_size=int(np.prod(shape)),  # noqa: E731
                                                max_size=int(np.prod(shape))))).reshape(shape)
    faces = np.array(draw(st.lists(st.integers(0, nv - 1), min_size=3 * nf, max_size=3 * nf))).reshape(nf, 3)
    fn = arr(nf, 3) if (f32 or draw(st.booleans())) else None
    return GeoObject(draw(_name), arr(nv, 3), arr(nv, 3),
                     np.array(draw(st.lists(st.integers(0, 255), min_size=4 * nv, max_size=4 * nv))).reshape(nv, 4),
                     arr(nv, 2), draw(st.lists(st.integers(-1, 3), min_size=nf, max_size=nf)), faces, fn,
                     dtype=np.float32 if f32 else np.float64)


_shaders = st.builds(Shader, st.integers(-1, 3), st.sampled_from(["NORMAL", "COLORKEY"]), st.integers(0, 255),
                     st.sampled_from(["DISABLE 1 0", "ENABLE 2 3"]), _fin)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_name, max_size=3), st.lists(_shaders, max_size=3), st.lists(_objects(True), max_size=3),
       st.integers(0, 9))
def test_gmb_property_round_trip(textures, shaders, objects, dummies):
    f = gmb.GmbFile.new(textures, shaders, objects, dummies)
    data = gmb.serialize(f)
    assert gmb.parse(data) == f
    assert gmb.serialize(gmb.parse(data)) == data


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_name, max_size=3), st.lists(_shaders, max_size=3), st.lists(_objects(False), max_size=3))
def test_gmc_property_round_trip(textures, shaders, objects):
    f = gmc.GmcFile(textures, shaders, objects, uv_words=["t"] * len(objects))
    data = gmc.serialize(f)
    back = gmc.parse(data)
    assert back == f
    assert gmc.serialize(back) == data


_item = st.builds(des.DesItem, _name, st.tuples(_fin, _fin, _fin), st.tuples(_fin, _fin, _fin, _fin),
                  st.tuples(st.integers(0, 1), _fin, _fin),
                  st.lists(st.sampled_from(["visible=0", "visible=1", 'k = "v"']), max_size=2))


@settings(max_examples=60, deadline=None)
@given(st.lists(_item, max_size=4), st.integers(0, 4), st.integers(0, 4))
def test_des_property_round_trip(items, o, d):
    f = des.DesFile(items, (o, d))
    data = des.serialize(f)
    assert des.parse(data) == f
    assert des.serialize(des.parse(data)) == data


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_readers_never_raise_anything_but_format_error(blob):
    for mod in (gmb, gmc, des):
        for data in (blob, _GMC[:len(blob)] + blob, _DES[:len(blob)] + blob, _small_gmb()[:len(blob)] + blob):
            try:
                mod.parse(data, "f")
            except FormatError:
                pass


def test_lines_of_other_blanks_and_huge_words_found_by_the_atheris_port():
    """A line of \\x1c (a blank to str.split) is a blank line, kept; a colour beyond int64 in
    the bulk vertex path is a FormatError naming its line (both were Python errors)."""
    d = _DES.replace(b"Object d_wpnRS\n{", b"Object d_wpnRS\n\x1c\n{")
    assert des.serialize(des.parse(d)) == d
    with pytest.raises(FormatError, match="outside") as e:
        gmc.parse(_GMC.replace(b"c 255 255 255 255 vt 1 0", b"c 99999999999999999999999 255 255 255 vt 1 0"), "x.gmc")
    assert e.value.line == 20
