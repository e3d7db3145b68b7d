"""The weapon and its trail in the CPU previews."""
from __future__ import annotations

import numpy as np
import pytest

from meteor_anim.model.weapon import load_weapon
from meteor_anim.outputs.preview import PreviewOptions, render, render_frames
from meteor_anim.play.trails import ribbon, trail_spec

OPT = PreviewOptions(size=160, supersample=1, ground=False, yaw=30)


def _trail_pixels(img: np.ndarray) -> int:
    """Pixels tinted toward the sample's trail colour (255, 200, 80) at alpha 0.5."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return int(((r > 140) & (g > 110) & (b < 110) & (r - b > 70)).sum())


def test_weapon_draws_in_the_hand_and_the_trail_only_in_its_window(sample_character, sample_folder):
    ch = sample_character
    w = load_weapon(sample_folder, "w0_90")
    bare = render(ch, options=OPT, pose=295, time=0.05)
    armed = render(ch, options=OPT, pose=295, time=0.05, weapon=w)
    assert (np.abs(bare.astype(int) - armed.astype(int)).sum(axis=2) > 30).sum() > 40   # the sword shows
    t0, t1 = ch.timing(ch.pose(295)).drag_seconds
    before, during = render_frames(ch, 295, [max(t0 - 0.05, 0.0), (t0 + t1) / 2], options=OPT, weapon=w)
    assert _trail_pixels(before) < 10 and _trail_pixels(during) > 100   # (the gold guard is a few)


def test_ribbon_joins_consecutive_points_like_weapontrail():
    pts = np.arange(3 * 2 * 3, dtype=float).reshape(3, 2, 3)
    v, t = ribbon(pts)
    assert v.shape == (6, 3) and t.tolist() == [[0, 1, 2], [3, 2, 1], [2, 3, 4], [5, 4, 3]]
    assert ribbon(pts[:1])[1].shape == (0, 3)


def test_trail_spec_reads_the_last_drag(sample_character):
    p = sample_character.pose(295)
    s = trail_spec(p, sample_character.timing(p))
    assert s.color == (255, 200, 80) and s.life == pytest.approx(0.2) and s.t0 < s.t1
    assert trail_spec(sample_character.pose(0), sample_character.timing(sample_character.pose(0))) is None
