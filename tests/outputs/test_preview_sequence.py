"""Rendering a sequence of played poses with one framing, and the animated GIF writer."""
from __future__ import annotations

import io

import numpy as np
import pytest

from meteor_anim.outputs.preview import PreviewOptions, gif_bytes, render_sequence


def _poses(ch, pose_id: int, times):
    from meteor_anim.play.character import local_pose
    rot, trans = zip(*(local_pose(ch, pose=pose_id, time=float(t)) for t in times))
    return np.array(rot), np.array(trans)


def test_sequence_has_one_framing_so_travel_shows(sample_character):
    rot, trans = _poses(sample_character, 0, [0.0, 0.0])
    opt = PreviewOptions(size=64, ground=False)   # the floor would count as "not background"
    still = render_sequence(sample_character, rot, trans, options=opt)
    assert np.array_equal(still[0], still[1])
    moved = render_sequence(sample_character, rot, trans, positions=np.array([[0, 0, 0], [60.0, 0, 0]]),
                            options=opt)
    cols = [np.nonzero((m[..., :3] != still[0][0, 0, :3]).any(axis=(0, 2)))[0] for m in moved]
    assert cols[1].mean() > cols[0].mean() + 10          # +X is to the right seen from the front
    turned = render_sequence(sample_character, rot, trans, facing_deg=np.array([0.0, 90.0]), options=opt)
    assert not np.array_equal(turned[0], turned[1])


def test_sequence_rejects_bad_shapes_and_non_finite(sample_character):
    rot, trans = _poses(sample_character, 0, [0.0])
    with pytest.raises(ValueError, match="local poses"):
        render_sequence(sample_character, rot[0], trans[0])
    with pytest.raises(ValueError, match="finite"):
        render_sequence(sample_character, rot, trans, positions=np.array([[np.nan, 0, 0]]))


def test_gif_has_every_distinct_frame_and_loops(sample_character):
    from PIL import Image
    rot, trans = _poses(sample_character, 140, np.linspace(0, 1, 6))
    frames = render_sequence(sample_character, rot, trans, options=PreviewOptions(size=48))
    data = gif_bytes(frames, 12)
    with Image.open(io.BytesIO(data)) as im:
        assert im.format == "GIF" and im.n_frames == 6 and im.info["loop"] == 0
        total = 0
        for i in range(im.n_frames):
            im.seek(i)
            total += im.info["duration"]
    assert total == 500                                  # 6 frames at 12 fps, to the centisecond
    with pytest.raises(ValueError):
        gif_bytes([], 10)
    with pytest.raises(ValueError, match="fps"):
        gif_bytes(frames, float("nan"))
