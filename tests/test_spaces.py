"""Space conversions: exact formulas, round trips, and agreement with forward kinematics."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim import spaces
from meteor_anim.runtime import jobs, quat

SETTINGS = settings(max_examples=50, deadline=None)
OTHER = ("gltf", "unity")
scales = st.one_of(st.none(), st.floats(0.01, 10.0, allow_nan=False))


def rand_quats(rng: np.random.Generator, shape, dtype=np.float64) -> np.ndarray:
    q = rng.normal(size=tuple(shape) + (4,))
    return (q / np.linalg.norm(q, axis=-1, keepdims=True)).astype(dtype)


def test_documented_formulas():
    p = np.array([1.0, 2.0, 3.0])
    assert np.allclose(spaces.convert_positions(p, "native", "gltf", 1.0), [1, 3, -2])
    assert np.allclose(spaces.convert_positions(p, "native", "gltf"), np.array([1, 3, -2]) * 0.05)
    assert np.allclose(spaces.convert_positions(p, "native", "unity"), [1, 3, 2])
    q = np.array([0.1, 0.2, 0.3, 0.4])
    assert np.allclose(spaces.convert_rotations(q, "native", "unity"), [0.1, -0.2, -0.4, -0.3])
    # glTF is -90 degrees about X: a proper rotation, no mirror
    rx = quat.to_matrix(quat.from_axis_angle(np.array([1.0, 0, 0]), -np.pi / 2))
    assert np.allclose(spaces.basis("native", "gltf"), rx)
    assert not spaces.flips_handedness("native", "gltf")
    assert spaces.flips_handedness("native", "unity") and spaces.flips_handedness("gltf", "unity")
    assert spaces.DEFAULT_GLTF_SCALE == 0.05
    # a 37-unit character is ~1.85 m tall in glTF, standing along +Y
    top = spaces.convert_positions(np.array([0.0, 0.0, 37.0]), "native", "gltf")
    assert np.allclose(top, [0, 1.85, 0])


def test_unknown_space_names_the_valid_ones():
    with pytest.raises(ValueError, match="native, gltf, unity, blender"):
        spaces.convert_positions(np.zeros(3), "native", "maya")
    with pytest.raises(ValueError, match="valid"):
        spaces.basis("maya", "native")


def test_scale_arguments():
    p = np.array([[1.0, 2.0, 3.0]])
    g = spaces.convert_positions(p, "native", "gltf", 0.1)
    assert np.allclose(spaces.convert_positions(g, "gltf", "native", 0.1), p)
    u = spaces.convert_positions(g, "gltf", "unity", (0.1, 2.0))
    assert np.allclose(u, spaces.convert_positions(p, "native", "unity", 2.0))
    with pytest.raises(ValueError, match="ambiguous"):
        spaces.convert_positions(p, "gltf", "unity", 0.5)
    with pytest.raises(ValueError, match="> 0"):
        spaces.convert_positions(p, "native", "gltf", -1.0)
    with pytest.raises(ValueError, match="pair"):
        spaces.convert_positions(p, "native", "gltf", (1.0, 2.0, 3.0))
    assert spaces.length_factor("gltf", "native") == pytest.approx(20.0)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_dtypes_are_kept(dtype):
    p = np.ones((2, 3), dtype)
    q = np.ones((2, 4), dtype)
    m = np.tile(np.eye(4, dtype=dtype), (2, 1, 1))
    assert spaces.convert_positions(p, "native", "gltf").dtype == dtype
    assert spaces.convert_rotations(q, "native", "unity").dtype == dtype
    assert spaces.convert_matrices(m, "native", "gltf").dtype == dtype
    assert spaces.convert_positions(np.ones(3, int), "native", "gltf").dtype == np.float64


@pytest.mark.parametrize("dst", OTHER)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), scale=scales)
def test_round_trip_is_identity(dst, seed, scale):
    rng = np.random.default_rng(seed)
    p = rng.normal(scale=20, size=(6, 3))
    q = rand_quats(rng, (6,))
    m = np.zeros((6, 4, 4))
    m[:, :3, :3] = quat.to_matrix(q)
    m[:, :3, 3] = p
    m[:, 3, 3] = 1
    tri = rng.integers(0, 6, (4, 3))
    assert np.allclose(spaces.convert_positions(spaces.convert_positions(p, "native", dst, scale), dst, "native",
                                                scale), p)
    assert np.allclose(spaces.convert_rotations(spaces.convert_rotations(q, "native", dst), dst, "native"), q)
    assert np.allclose(spaces.convert_matrices(spaces.convert_matrices(m, "native", dst, scale), dst, "native",
                                               scale), m)
    assert np.array_equal(spaces.convert_triangles(spaces.convert_triangles(tri, "native", dst), dst, "native"), tri)


@pytest.mark.parametrize("dst", OTHER)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_quaternion_rule_equals_conjugating_the_matrix(dst, seed):
    rng = np.random.default_rng(seed)
    q = rand_quats(rng, (8,))
    b = spaces.basis("native", dst)
    r = quat.to_matrix(q)
    want = b @ r @ b.T                                   # the mirror/rotation applied on both sides
    got = quat.to_matrix(spaces.convert_rotations(q, "native", dst))
    assert np.allclose(got, want, atol=1e-12)
    # and rotating a converted vector by the converted quaternion = converting the rotated vector
    v = rng.normal(size=(8, 3))
    lhs = quat.rotate(spaces.convert_rotations(q, "native", dst), spaces.convert_directions(v, "native", dst))
    assert np.allclose(lhs, spaces.convert_directions(quat.rotate(q, v), "native", dst), atol=1e-12)


@pytest.mark.parametrize("dst", OTHER)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), scale=scales)
def test_convert_then_fk_equals_fk_then_convert(dst, seed, scale):
    rng = np.random.default_rng(seed)
    c, n = 3, 12
    parents = np.array([-1] + [int(rng.integers(0, i)) for i in range(1, n)], np.int32)
    lr = rand_quats(rng, (c, n), np.float32)
    lt = rng.normal(scale=5, size=(c, n, 3)).astype(np.float32)
    world = jobs.local_to_model(parents, lr, lt, want_matrices=True)
    # convert the world pose ...
    wr, wp = spaces.convert_pose(world.rot, world.pos, "native", dst, scale)
    wm = spaces.convert_matrices(world.mat, "native", dst, scale)
    # ... or convert the local pose and run forward kinematics in the new space
    cr, ct = spaces.convert_pose(lr, lt, "native", dst, scale)
    conv = jobs.local_to_model(parents, cr.astype(np.float32), ct.astype(np.float32), want_matrices=True)
    tol = 1e-4 * max(1.0, float(np.abs(wp).max()))
    assert np.abs(conv.pos - wp).max() < tol
    assert np.abs(conv.rot - wr).max() < 1e-5
    assert np.abs(conv.mat - wm).max() < tol


@pytest.mark.parametrize("dst", OTHER)
def test_mesh_conversion_keeps_faces_front_facing(dst):
    # a counter-clockwise triangle seen from +Z (native up), its normal +Z
    pos = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    tri = np.array([[0, 1, 2]])
    nrm = np.array([[0.0, 0, 1]] * 3)
    p, n, t = spaces.convert_mesh(pos, nrm, tri, "native", dst, 2.0)
    assert np.allclose(p, spaces.convert_positions(pos, "native", dst, 2.0))
    assert np.allclose(np.linalg.norm(n, axis=1), 1)
    a, b, c = p[t[0]]
    face = np.cross(b - a, c - a)
    # glTF (right-handed) wants counter-clockwise front faces, Unity (left-handed) clockwise
    # ones; either way the cross product of the converted edges must point along the
    # converted normal (Unity's own normals use the same formula), which for the mirror
    # only holds because the winding was reversed
    assert face @ n[0] > 0
    assert t.tolist() == ([[0, 1, 2]] if dst == "gltf" else [[0, 2, 1]])
    p2, n2, t2 = spaces.convert_mesh(pos, None, None, "native", dst)
    assert n2 is None and t2 is None


def test_matrix_conversion_handles_general_affine():
    rng = np.random.default_rng(3)
    m = rng.normal(size=(4, 4))
    pts = np.c_[rng.normal(size=(5, 3)), np.ones(5)]
    for dst in OTHER:
        mc = spaces.convert_matrices(m, "native", dst, 0.5)
        s = np.eye(4)
        s[:3, :3] = 0.5 * spaces.basis("native", dst)
        assert np.allclose(mc, s @ m @ np.linalg.inv(s))
        # transforming converted points = converting transformed points (homogeneous)
        conv_pts = np.c_[spaces.convert_positions(pts[:, :3], "native", dst, 0.5), np.ones(5)]
        assert np.allclose(conv_pts @ mc.T, (pts @ m.T) @ s.T)


def test_blender_space_is_blenders_gltf_import_of_an_export():
    """The add-on's space: the files' axes in metres; Blender's glTF importer turns glTF's
    (x, y, z) into (x, -z, y), which is what native -> gltf -> blender gives."""
    p = np.array([[1.0, 2.0, 3.0]])
    assert np.allclose(spaces.convert_positions(p, "native", "blender"), p * 0.05)
    g = spaces.convert_positions(p, "native", "gltf")
    assert np.allclose(spaces.convert_positions(g, "gltf", "blender", (0.05, 0.05)), g[:, [0, 2, 1]] * [1, -1, 1])
    assert not spaces.flips_handedness("native", "blender")
