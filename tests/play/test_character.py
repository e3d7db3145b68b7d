"""Runtime glue on real characters: skinning reproduces the mesh, sampling matches frames."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from meteor_anim.model import load_character
from meteor_anim.runtime import quat
from meteor_anim.play.character import local_pose, sample_world, skin_pose


@pytest.mark.parametrize("number", [0, 1])
def test_skinning_at_rest_reproduces_vertices(data_dir: Path, number: int):
    ch = load_character(data_dir, number)
    rot, trans = local_pose(ch, rest=True)
    pos, _ = skin_pose(ch, rot[None], trans[None])
    assert np.abs(pos[0] - ch.mesh.positions).max() < 1e-4


@pytest.mark.parametrize("number", [0, 1])
def test_skinning_at_frame0_reproduces_vertices(data_dir: Path, number: int):
    ch = load_character(data_dir, number)
    rot, trans = local_pose(ch, frame=0, source=1)
    pos, nrm = skin_pose(ch, rot[None], trans[None], with_normals=True)
    assert np.abs(pos[0] - ch.mesh.positions).max() < 1e-3
    assert np.allclose(np.linalg.norm(nrm[0], axis=1), 1, atol=1e-4)


def test_sampling_pose_at_frame_time_gives_that_frame(data_dir: Path):
    ch = load_character(data_dir, 0, with_mesh=False)
    clip = ch.clip(0)
    for frame in (clip.frame_numbers[0], clip.frame_numbers[7], clip.frame_numbers[-1]):
        r_pose, p_pose = sample_world(ch, pose=0, time=clip.key_time(int(frame)))
        r_frame, p_frame = sample_world(ch, frame=int(frame), source=1)
        assert np.allclose(p_pose, p_frame, atol=1e-4)
        assert np.all(quat.angle_between(r_pose, r_frame) < 1e-3)


def test_sampling_halfway_is_slerp_midpoint(data_dir: Path):
    ch = load_character(data_dir, 1, with_mesh=False)
    clip = ch.clip(ch.playable_poses()[0].id)
    t = 0.5 * (clip.key_times[3] + clip.key_times[4])
    rot, _ = local_pose(ch, pose=clip.pose_id, time=t)
    want = quat.slerp(clip.rotations[3], clip.rotations[4], 0.5)
    assert np.all(quat.angle_between(rot, want) < 1e-4)


def test_rest_and_spaces(data_dir: Path):
    ch = load_character(data_dir, 0, with_mesh=False)
    _, native = sample_world(ch, rest=True)
    _, gltf = sample_world(ch, rest=True, space="gltf", scale=1.0)
    assert np.allclose(gltf[:, 1], native[:, 2], atol=1e-5)   # Z up becomes Y up
    assert native[:, 2].max() > 30                              # head ~37 units up
