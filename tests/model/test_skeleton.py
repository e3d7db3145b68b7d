"""Skeleton: parents-first order, file-order mapping, rest pose inside the mesh."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.formats.bnc import BncFile
from meteor_anim.model import Skeleton, load_character


@pytest.mark.parametrize("name", ["P0.bnc", "P1.bnc"])
def test_parents_first_and_mapping(chars_dir: Path, name: str):
    bnc = formats.read(chars_dir / name)
    sk = Skeleton.from_bnc(bnc)
    assert sk.num_nodes == 36 and sk.num_bones == 30 and sk.num_dummies == 6
    assert all(sk.parents[i] < i for i in range(sk.num_nodes))
    assert sk.names[0] == "d_base" and sk.parents[0] == -1
    for node, f in enumerate(sk.file_index):
        assert bnc.names[f] == sk.names[node]
        fp = bnc.parents[f]
        assert (sk.parents[node] == -1) if fp < 0 else (sk.names[sk.parents[node]] == bnc.names[fp])
    assert [sk.names[i] for i in sk.bone_nodes] == bnc.bone_names
    assert sk.index("bau R Hand") == sk.index("bau_R_Hand")
    assert sk.names[sk.root_motion_node] == "d_base"


@settings(max_examples=50, deadline=None)
@given(st.data())
def test_any_tree_is_ordered_parents_first(data):
    nb = data.draw(st.integers(1, 12))
    nd = data.draw(st.integers(0, 6))
    n = nb + nd
    perm = data.draw(st.permutations(range(n)))   # a random tree: each node's parent comes earlier in perm
    parents = [-1] * n
    for k in range(1, n):
        parents[perm[k]] = perm[data.draw(st.integers(0, k - 1))]
    bnc = BncFile.build([f"b{i}x" for i in range(nb)], [f"d{i}x" for i in range(nd)], parents,
                        np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)))
    sk = Skeleton.from_bnc(bnc)
    assert all(sk.parents[i] < i for i in range(n))
    assert sorted(sk.file_index.tolist()) == list(range(n))


def _bone_distances(ch, world_pos):
    """Per bone with >= 5 vertices bound mainly to it: distance from their centroid to
    the joint, and to the bone (the segment from the joint to its nearest child joint)."""
    sk, mesh = ch.skeleton, ch.mesh
    main = mesh.joints[np.arange(mesh.num_vertices), np.argmax(mesh.weights, axis=1)]
    to_joint, to_bone = [], []
    for node in np.unique(main):
        verts = mesh.positions[main == node]
        if len(verts) < 5:
            continue
        c, a = verts.mean(axis=0), world_pos[node]
        d_joint = float(np.linalg.norm(c - a))
        d_bone = d_joint
        for k in np.nonzero(sk.parents == node)[0]:
            if sk.kinds[k] != "bone":
                continue
            b = world_pos[k]
            t = np.clip(np.dot(c - a, b - a) / max(float(np.dot(b - a, b - a)), 1e-12), 0, 1)
            d_bone = min(d_bone, float(np.linalg.norm(c - (a + t * (b - a)))))
        to_joint.append(d_joint)
        to_bone.append(d_bone)
    return np.array(to_joint), np.array(to_bone)


@pytest.mark.parametrize("number", [0, 1])
def test_rest_joints_sit_inside_the_mesh(data_dir: Path, number: int):
    # A thigh's vertices spread along its 9.5-unit length, so their centroid is ~4 units from
    # the hip joint itself: the per-bone bound is checked against the bone segment, the
    # median against the joint point (P0 1.7, P1 1.2 units).
    ch = load_character(data_dir, number)
    world = ch.skeleton.bind_world_matrices()[:, :3, 3]
    to_joint, to_bone = _bone_distances(ch, world)
    assert len(to_joint) >= 15
    assert to_bone.max() < 3.0 and np.median(to_bone) < 2.0
    assert np.median(to_joint) < 2.0


def test_conjugated_quaternions_put_joints_outside(data_dir: Path):
    """Negative control for the composition rule: conjugated rotations miss the mesh."""
    from meteor_anim.runtime import jobs, quat
    ch = load_character(data_dir, 0)
    sk = ch.skeleton
    wrong = jobs.local_to_model(sk.parents, quat.conj(sk.rest_rotations), sk.rest_translations)
    to_joint, _ = _bone_distances(ch, wrong.pos)
    assert np.median(to_joint) > 5.0


def test_inverse_bind_is_inverse(data_dir: Path):
    sk = load_character(data_dir, 0, with_mesh=False).skeleton
    prod = sk.bind_world_matrices() @ sk.inverse_bind_matrices()
    assert np.allclose(prod, np.eye(4), atol=1e-4)
