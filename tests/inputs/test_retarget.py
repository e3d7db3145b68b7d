"""The transfer math (hypothesis): names, the rest-relative transfer on the skeleton's own
rig, and its independence from the source's joint frames (what Blender changes)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.inputs.retarget import JointMap, normalize_name, retarget
from meteor_anim.inputs.source import SourceMotion
from meteor_anim.model.skeleton import Skeleton
from meteor_anim.runtime import quat
from meteor_anim.spaces import DEFAULT_GLTF_SCALE, convert_positions, convert_rotations

seps = st.sampled_from(["_", " ", "-", ".", ":", "__", " - "])


@given(st.lists(st.text("abcXYZ019", min_size=1, max_size=5), min_size=1, max_size=4), seps)
def test_names_match_across_case_and_separators(parts, sep) -> None:
    a = "_".join(parts)
    b = sep.join(parts).swapcase()
    assert normalize_name(a) == normalize_name(b) == "".join(parts).casefold()


@pytest.fixture(scope="module")
def sk(data_dir) -> Skeleton:
    return Skeleton.from_bnc(formats.read(data_dir / "characters" / "P0.bnc"))


def _unit(rng: np.random.Generator, shape) -> np.ndarray:
    q = rng.normal(size=tuple(shape) + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _source(sk: Skeleton, rot: np.ndarray, pos: np.ndarray, rest_rot: np.ndarray, rest_pos: np.ndarray
            ) -> SourceMotion:
    """A glTF-like source (Y-up metres) with the skeleton's names and tree."""
    f, n = rot.shape[:2]
    return SourceMotion("gen.glb", "gltf", "gen", list(sk.names), np.asarray(sk.parents, np.int64),
                        rest_rot, rest_pos, np.ones(n), np.arange(f) / 30.0, rot, pos, np.ones((f, n)),
                        np.ones(n, bool), np.ones(n, bool), False, unit_scale=DEFAULT_GLTF_SCALE)


def _gltf_pose(sk: Skeleton, rot_native: np.ndarray, pos_native: np.ndarray):
    return (np.asarray(convert_rotations(rot_native, "native", "gltf"), float),
            np.asarray(convert_positions(pos_native, "native", "gltf", DEFAULT_GLTF_SCALE), float))


def _moving(sk: Skeleton, seed: int, frames: int = 3):
    """Random native local poses: any rotation, positions moved for the nodes the .amb
    stores a position of (bone 0 and the dummies), rest translations elsewhere."""
    rng = np.random.default_rng(seed)
    n = sk.num_nodes
    rot = _unit(rng, (frames, n))
    pos = np.broadcast_to(sk.rest_translations.astype(float), (frames, n, 3)).copy()
    carriers = [int(sk.bone_nodes[0])] + [int(d) for d in sk.dummy_nodes]
    pos[:, carriers] += rng.normal(scale=2.0, size=(frames, len(carriers), 3))
    return rot, pos, carriers


def _same(a, b) -> float:
    return float(np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)).max())


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_own_rig_comes_back_unchanged(sk, seed) -> None:
    """Rest-relative transfer from a rig that is the skeleton (its rest, its joint frames)
    gives back the local poses the file holds."""
    rot, pos, carriers = _moving(sk, seed)
    r, p = _gltf_pose(sk, rot, pos)
    r0, p0 = _gltf_pose(sk, sk.rest_rotations.astype(float), sk.rest_translations.astype(float))
    src = _source(sk, r, p, r0, p0)
    out = retarget(sk, src, JointMap(np.arange(sk.num_nodes), [], []))
    assert out.mode == "rest" and _same(out.rotations, rot) < 1e-6
    assert np.abs(out.translations[:, carriers] - pos[:, carriers]).max() < 1e-5


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_rest_relative_transfer_ignores_the_sources_joint_frames(sk, seed) -> None:
    """Turning every source joint's frame by its own rotation c_j (as Blender's importer does
    to bone orientations), with the same world motion, transfers the same pose:
    local r'_j = c_p^-1 r_j c_j, t'_j = c_p^-1 t_j."""
    rot, pos, carriers = _moving(sk, seed)
    rng = np.random.default_rng(seed + 1)
    c = _unit(rng, (sk.num_nodes,))
    par = np.asarray(sk.parents)
    cp = np.where((par >= 0)[:, None], c[np.maximum(par, 0)], np.array([1.0, 0, 0, 0]))
    ci = quat.conj(cp)

    def turned(r, t):
        return quat.mul(ci, quat.mul(r, c)), quat.rotate(ci, t)
    rr, pp = turned(rot, pos)
    r0, p0 = turned(sk.rest_rotations.astype(float), sk.rest_translations.astype(float))
    src = _source(sk, *_gltf_pose(sk, rr, pp), *_gltf_pose(sk, r0, p0))
    out = retarget(sk, src, JointMap(np.arange(sk.num_nodes), [], []))
    assert _same(out.rotations, rot) < 1e-6
    assert np.abs(out.translations[:, carriers] - pos[:, carriers]).max() < 1e-5
