"""Clips built from real poses: frames looked up by number, timing, node layout."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from meteor_anim.model import load_character
from meteor_anim.model.clip import ClipError, build_clip


def test_own_pose_clip_matches_frames(data_dir: Path):
    ch = load_character(data_dir, 0, with_mesh=False)
    pose = ch.pose(0)
    clip = ch.clip(0)
    amb = ch.sources[1]
    assert clip.num_keys == pose.end - pose.start + 1
    sk = ch.skeleton
    i = amb.frame_indices(pose.start)
    # bone rotations are the file's, remapped to node order; non-root bones keep rest translation
    assert np.allclose(clip.rotations[0, sk.bone_nodes], amb.rotations[i] / np.linalg.norm(amb.rotations[i], axis=-1,
                                                                                             keepdims=True), atol=1e-6)
    assert np.allclose(clip.translations[0, sk.bone_nodes[0]], amb.root_positions[i])
    assert np.allclose(clip.translations[:, sk.bone_nodes[1:]], sk.rest_translations[sk.bone_nodes[1:]])
    assert np.allclose(clip.translations[0, sk.dummy_nodes], amb.dummy_positions[i])
    assert clip.duration == pytest.approx((clip.num_keys - 1) / 30)   # End is not held


def test_frames_out_of_range_is_a_clip_error(data_dir: Path):
    ch = load_character(data_dir, 0, with_mesh=False)
    pose = ch.pose(0)
    pose_bad = dataclasses.replace(pose, start=10_000, end=10_010)
    with pytest.raises(ClipError, match="not all in"):
        build_clip(ch.skeleton, pose_bad, ch.sources)


def test_clip_reuses_the_characters_clock_and_frame_check(data_dir: Path):
    """One clock and one frame check per pose: the clip takes the PoseTiming the pose table
    reads (Character.timing) and the record indices the playability check found, and the
    clip equals one built from scratch."""
    ch = load_character(data_dir, 0, with_mesh=False)
    for p in ch.playable_poses()[:5]:
        clip = ch.clip(p.id)
        assert clip.timing is ch.timing(p)
        fresh = build_clip(ch.skeleton, p, ch.sources)
        assert np.array_equal(fresh.timing.key_times, clip.timing.key_times)
        assert (fresh.timing.loop, fresh.timing.entry_frame) == (clip.timing.loop, clip.timing.entry_frame)
        assert np.array_equal(fresh.frame_numbers, clip.frame_numbers)
        assert fresh.rotations.tobytes() == clip.rotations.tobytes()
        assert fresh.translations.tobytes() == clip.translations.tobytes()
    # a pose the check refused: the character's clip still says why, as build_clip does
    ch = load_character(data_dir, 0, with_mesh=False)
    assert ch.poses is not None
    ch.poses.poses[0] = dataclasses.replace(ch.poses.poses[0], start=10_000, end=10_010)
    assert not ch.is_playable(ch.poses.poses[0].id)
    with pytest.raises(ClipError, match="not all in"):
        ch.clip(ch.poses.poses[0].id)
