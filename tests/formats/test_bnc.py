"""The .bnc skeleton reader and writer."""
from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import meteor_anim
from meteor_anim.formats import FormatError, bnc
from tests.conftest import real_file

REAL = ["P0.bnc", "P1.bnc"]

SMALL = """\
# test skeleton
Bones: 2 Dummey: 2
bone root
{
  parent d0
  pivot  0.000  0.000 20.000
  quaternion 1.00000 0.00000 0.00000 0.00000
  children 1
}
bone arm
{
  parent root
  pivot  1.000  2.000  3.000
  quaternion 0.70711 0.70711 0.00000 0.00000
  children 0
}
Dummey d_base
{
  parent NULL
  pivot   0.000  0.000  0.000
  quaternion 1.00000 0.00000 0.00000 0.00000
}
Dummey d_hand
{
  parent b1
  pivot   0.500  0.000  0.000
  quaternion 1.00000 0.00000 0.00000 0.00000
}
"""


def small(text: str = SMALL) -> bytes:
    return text.encode("latin-1")


def error_of(data: bytes) -> FormatError:
    with pytest.raises(FormatError) as ei:
        bnc.parse(data, "x.bnc")
    assert ei.value.path == "x.bnc"
    return ei.value


# --------------------------------------------------------------------------- real files

@pytest.mark.parametrize("name", REAL)
def test_real_file_reads_with_header_counts(name):
    path = real_file(name)
    sk = meteor_anim.read(path)
    assert isinstance(sk, bnc.BncFile)
    head = re.search(rb"Bones:\s*(\d+)\s+Dummey:\s*(\d+)", path.read_bytes())
    assert (sk.num_bones, sk.num_dummies) == (int(head.group(1)), int(head.group(2))) == (30, 6)
    assert sk.num_nodes == 36 and len(sk.names) == 36
    assert sk.parents.dtype == np.int32 and sk.parents.shape == (36,)
    assert sk.translations.shape == (36, 3) and sk.rotations.shape == (36, 4)
    assert sk.children.shape == (30,)
    assert sk.header == ["# Character Bone Export for Interserv", "#\t\tby Peter Pon"]
    assert sk.dummies_label == "Dummey:" and sk.dummy_keyword == "Dummey"


@pytest.mark.parametrize("name", REAL)
def test_real_parents_resolve_as_format_notes_say(name):
    sk = bnc.parse(real_file(name).read_bytes())
    par = {n: (sk.names[p] if p >= 0 else None) for n, p in zip(sk.names, sk.parents.tolist())}
    assert sk.bone_names[0] == "b"
    assert par["b"] == "d_base"
    assert par["d_base"] is None
    assert par["d_top"] == sk.bone_names[13] == "bau_Head"
    assert sk.parent_refs[sk.index("d_top")] == "b13"
    assert sk.parent_refs[sk.index("d_wpnL")] == "d3"
    assert par["d_wpnL"] == "d_wpnLP" == sk.dummy_names[3]
    assert par["d_wpnLP"] == sk.bone_names[17]


@pytest.mark.parametrize("name", REAL)
def test_real_children_count_bone_children(name):
    sk = bnc.parse(real_file(name).read_bytes())
    nb = sk.num_bones
    bone_parents = sk.parents[:nb]
    counted = np.bincount(bone_parents[bone_parents >= 0], minlength=sk.num_nodes)[:nb]
    assert np.array_equal(counted, sk.children)


@pytest.mark.parametrize("name", REAL)
def test_real_file_round_trips_byte_identical(name):
    data = real_file(name).read_bytes()
    sk = bnc.parse(data)
    assert bnc.serialize(sk) == data
    assert bnc.parse(bnc.serialize(sk)) == sk


def test_real_file_write_through_package(tmp_path):
    data = real_file("P0.bnc").read_bytes()
    out = meteor_anim.write(meteor_anim.read(real_file("P0.bnc")), tmp_path / "P0.bnc")
    assert out.read_bytes() == data


@pytest.mark.parametrize("name", REAL)
def test_real_file_with_crlf_keeps_line_endings(name):
    data = real_file(name).read_bytes().replace(b"\n", b"\r\n")
    sk = bnc.parse(data)
    assert sk.newline == "\r\n"
    assert bnc.serialize(sk) == data


# --------------------------------------------------------------------------- tolerance

def test_small_file_parses():
    sk = bnc.parse(small())
    assert sk.bone_names == ["root", "arm"] and sk.dummy_names == ["d_base", "d_hand"]
    assert sk.parents.tolist() == [2, 0, -1, 1]
    assert sk.parent_refs == ["d0", "root", "NULL", "b1"]
    assert sk.translations[0].tolist() == [0, 0, 20]
    assert sk.children.tolist() == [1, 0]
    assert bnc.serialize(sk) == small()


def test_tabs_odd_indentation_braces_on_name_line_and_keyword_case():
    text = ("#c\n\n  BONES:\t1   dummy: 1\n"
            "BONE r {\n\tPARENT   null\n PiVoT 1 2 3\n\t\tQuaternion 1 0 0 0\n  Children 0 }\n"
            "dummy d{parent B0\npivot 0 0 0 quaternion 1 0 0 0}\n")
    sk = bnc.parse(text.encode())
    assert sk.parents.tolist() == [-1, 0]
    assert sk.parent_refs == ["null", "B0"]
    assert sk.header == ["#c", ""]
    assert sk.bones_label == "BONES:" and sk.dummies_label == "dummy:"
    assert sk.bone_keyword == "BONE" and sk.dummy_keyword == "dummy"
    again = bnc.parse(bnc.serialize(sk))
    assert again == sk


def test_fields_in_any_order_and_comments_in_body():
    text = SMALL.replace("  parent root\n  pivot  1.000  2.000  3.000\n",
                         "  pivot  1.000  2.000  3.000 # where\n  parent root\n")
    sk = bnc.parse(small(text))
    assert sk == bnc.parse(small())


def test_name_takes_precedence_over_index_form():
    # Bone 0 is literally called "b1": a reference "b1" means that bone, not bone index 1.
    text = SMALL.replace("bone root", "bone b1").replace("parent root", "parent b1")
    sk = bnc.parse(small(text))
    assert sk.parents[1] == 0          # arm -> the bone named "b1" (bone 0)
    assert sk.parents[3] == 0          # d_hand "parent b1" -> the name wins over bone index 1
    assert bnc.serialize(sk) == small(text)


def test_no_final_newline_is_kept():
    data = small().rstrip(b"\n")
    sk = bnc.parse(data)
    assert not sk.final_newline
    assert bnc.serialize(sk) == data


def test_zero_nodes():
    sk = bnc.parse(b"Bones: 0 Dummey: 0\n")
    assert sk.num_nodes == 0 and sk.parents.shape == (0,) and sk.translations.shape == (0, 3)
    assert bnc.serialize(sk) == b"Bones: 0 Dummey: 0\n"


def test_negative_zero_survives():
    sk = bnc.parse(small(SMALL.replace("pivot  1.000  2.000  3.000", "pivot -0.000  2.000 -0.000")))
    assert np.signbit(sk.translations[1, 0]) and np.signbit(sk.translations[1, 2])
    assert b"pivot -0.000  2.000 -0.000" in bnc.serialize(sk)


def test_build_writes_game_style_references():
    sk = bnc.BncFile.build(["b", "arm"], ["d_base", "d_w"], [2, 0, -1, 1],
                   np.zeros((4, 3)), np.tile([1.0, 0, 0, 0], (4, 1)))
    assert sk.parent_refs == ["d_base", "b", "NULL", "b1"]
    assert sk.children.tolist() == [1, 0]
    assert bnc.parse(bnc.serialize(sk)) == sk


def test_serialize_refuses_stale_parent_refs():
    sk = bnc.parse(small())
    sk.parents[1] = 2
    with pytest.raises(ValueError, match="parent_refs"):
        bnc.serialize(sk)


# --------------------------------------------------------------------------- failure modes

def line_of(text: str, needle: str) -> int:
    return text[:text.index(needle)].count("\n") + 1


def test_error_empty_file():
    assert error_of(b"# only a comment\n").line == 1


def test_error_missing_counts_line():
    e = error_of(b"# c\nbone x\n{\n}\n")
    assert e.line == 2 and "Bones" in e.reason


def test_error_count_disagrees_with_blocks():
    text = SMALL.replace("Bones: 2", "Bones: 3")
    e = error_of(small(text))
    assert e.line == 2 and "3 bones" in e.reason


def test_error_too_few_count():
    text = SMALL.replace("Dummey: 2", "Dummey: 1")
    e = error_of(small(text))
    assert e.line == 2 and "1 dummies" in e.reason


def test_error_huge_count_is_refused_without_sizing_anything():
    e = error_of(b"Bones: 60000 Dummey: 60000\n")
    assert e.line == 1 and "0 bone blocks" in e.reason
    e = error_of(b"Bones: 99999999999 Dummey: 1\n")
    assert e.line == 1 and "out of range" in e.reason


def test_error_negative_count():
    e = error_of(b"Bones: -1 Dummey: 0\n")
    assert e.line == 1


def test_error_malformed_number():
    text = SMALL.replace("pivot  1.000  2.000  3.000", "pivot  1.000  2.0x0  3.000")
    e = error_of(small(text))
    assert e.line == line_of(text, "2.0x0") and "2.0x0" in e.reason


def test_error_non_finite_number():
    text = SMALL.replace("quaternion 0.70711 0.70711", "quaternion nan 0.70711")
    e = error_of(small(text))
    assert e.line == line_of(text, "quaternion nan")


def test_error_too_few_values():
    text = SMALL.replace("pivot  1.000  2.000  3.000", "pivot  1.000  2.000")
    e = error_of(small(text))
    assert "needs 3" in e.reason


def test_error_malformed_children():
    text = SMALL.replace("children 0", "children 0.5")
    e = error_of(small(text))
    assert e.line == line_of(text, "children 0.5")


def test_error_unknown_parent():
    text = SMALL.replace("parent root", "parent nobody")
    e = error_of(small(text))
    assert e.line == line_of(text, "parent nobody") and "nobody" in e.reason


@pytest.mark.parametrize("ref,kind", [("b2", "bone"), ("d7", "dummy")])
def test_error_index_out_of_range(ref, kind):
    text = SMALL.replace("parent b1", f"parent {ref}")
    e = error_of(small(text))
    assert e.line == line_of(text, f"parent {ref}") and kind in e.reason and "range" in e.reason


def test_error_cycle():
    text = SMALL.replace("parent NULL", "parent b0")   # root -> d_base -> root
    e = error_of(small(text))
    assert "cycle" in e.reason
    assert e.line == line_of(text, "parent d0")          # first node on the cycle: bone "root"


def test_error_self_parent():
    text = SMALL.replace("parent root", "parent arm")
    e = error_of(small(text))
    assert "cycle" in e.reason and e.line == line_of(text, "parent arm")


def test_error_duplicate_name():
    text = SMALL.replace("Dummey d_hand", "Dummey arm")
    e = error_of(small(text))
    assert e.line == line_of(text, "Dummey arm") and "duplicate" in e.reason


def test_error_node_named_null():
    text = SMALL.replace("bone arm", "bone NULL").replace("parent root", "parent root")
    e = error_of(small(text))
    assert e.line == line_of(text, "bone NULL")


def test_error_missing_field():
    text = SMALL.replace("  children 1\n", "")
    e = error_of(small(text))
    assert "children" in e.reason


def test_error_repeated_field():
    text = SMALL.replace("  children 1\n", "  children 1\n  children 1\n")
    e = error_of(small(text))
    assert "second" in e.reason and e.line == line_of(text, "  children 1\n  children") + 1


def test_error_children_in_dummy():
    text = SMALL.replace("  parent b1\n", "  parent b1\n  children 0\n")
    e = error_of(small(text))
    assert e.line == line_of(text, "  parent b1\n") + 1 and "not allowed" in e.reason


def test_error_unclosed_block():
    text = SMALL.rstrip("}\n") + "\n"
    e = error_of(small(text))
    assert "end of file" in e.reason


def test_error_bone_after_dummy():
    text = SMALL + "bone late\n{\n parent NULL\n pivot 0 0 0\n quaternion 1 0 0 0\n children 0\n}\n"
    text = text.replace("Bones: 2", "Bones: 3")
    e = error_of(small(text))
    assert e.line == line_of(text, "bone late")


def test_error_unknown_keyword():
    text = SMALL.replace("Dummey d_hand", "Dummee d_hand")
    e = error_of(small(text))
    assert e.line == line_of(text, "Dummee") and "Dummee" in e.reason


def test_error_trailing_garbage():
    e = error_of(small(SMALL + "junk\n"))
    assert "junk" in e.reason


def test_error_overlong_line():
    e = error_of(b"Bones: 0 Dummey: 0\n" + b"#" * 70000 + b"\n")
    assert e.line == 2


# --------------------------------------------------------------------------- hypothesis

# No name starts with b, d or n: such names could read as an index reference or NULL
# (name precedence over those forms has its own test above).
_first = st.sampled_from("acefghijklmopqrstuvwxyzACEFGHIJKLMOPQRSTUVWXYZ_")
_rest = st.text(alphabet="abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_", max_size=10)
_names = st.builds(lambda a, b: a + b, _first, _rest)
_floats = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
_game_floats = st.integers(-99999, 99999).map(lambda i: i / 1000.0)


@st.composite
def skeletons(draw):
    nb = draw(st.integers(0, 40))
    nd = draw(st.integers(0, 40))
    n = nb + nd
    names = draw(st.lists(_names, min_size=n, max_size=n, unique=True))
    order = draw(st.permutations(range(n)))           # a random topological order
    rank = {node: k for k, node in enumerate(order)}
    parents, refs = [], []
    for i in range(n):
        earlier = [j for j in range(n) if rank[j] < rank[i]]
        p = draw(st.sampled_from([-1] + earlier)) if earlier else -1
        parents.append(p)
        if p == -1:
            refs.append(draw(st.sampled_from(["NULL", "null", "Null"])))
        else:
            forms = [names[p], (f"b{p}" if p < nb else f"d{p - nb}")]
            forms.append(forms[1].upper())
            refs.append(draw(st.sampled_from(forms)))
    fl = draw(st.sampled_from([_floats, _game_floats]))
    tr = np.array(draw(st.lists(fl, min_size=3 * n, max_size=3 * n)), dtype=np.float64).reshape(n, 3)
    rot = np.array(draw(st.lists(fl, min_size=4 * n, max_size=4 * n)), dtype=np.float64).reshape(n, 4)
    children = draw(st.lists(st.integers(0, 1000), min_size=nb, max_size=nb))
    header = draw(st.lists(st.text(alphabet="abc \t#xyz", max_size=12).map(lambda s: "#" + s), max_size=3))
    return bnc.BncFile(names[:nb], names[nb:], refs, parents, tr, rot, children, header=header,
                       newline=draw(st.sampled_from(["\n", "\r\n"])),
                       # a keyword's spelling is only kept when a block uses it
                       bone_keyword=draw(st.sampled_from(["bone", "Bone", "BONE"])) if nb else "bone",
                       dummy_keyword=draw(st.sampled_from(["Dummey", "dummy"])) if nd else "Dummey",
                       bones_label=draw(st.sampled_from(["Bones:", "bones", "Bones :"])),
                       dummies_label=draw(st.sampled_from(["Dummey:", "Dummy:", "dummies"])))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(skeletons())
def test_hypothesis_round_trip(sk):
    data = bnc.serialize(sk)
    back = bnc.parse(data)
    assert back == sk
    assert bnc.serialize(back) == data
