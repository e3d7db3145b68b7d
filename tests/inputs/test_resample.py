"""A file sampled at another rate than the .amb's is resampled, never a dropped frame:
a 90-frame pose (89/30 s) through a 24 fps scene ends at 71/24 s and comes back as 90
frames with a warning (it came back as 89 in silence)."""
from __future__ import annotations

from pathlib import Path

import pytest

import meteor_anim as ma
from meteor_anim.inputs import import_animation
from meteor_anim.inputs.source import _frame_count


def _bvh(path: Path, frames: int, frame_time: float) -> Path:
    lines = ["HIERARCHY", "ROOT d_base", "{", "  OFFSET 0 0 0", "  CHANNELS 6 Xposition Yposition Zposition "
             "Zrotation Xrotation Yrotation", "  JOINT b", "  {", "    OFFSET 0 1 0",
             "    CHANNELS 3 Zrotation Xrotation Yrotation", "    End Site", "    {", "      OFFSET 0 1 0", "    }",
             "  }", "}", "MOTION", f"Frames: {frames}", f"Frame Time: {frame_time:.8f}"]
    lines += [f"0 0 {k * 0.01:.4f} 0 0 0 {k:.1f} 0 0" for k in range(frames)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_the_24_fps_round_trip_keeps_every_frame(chars_dir, tmp_path):
    bvh = _bvh(tmp_path / "move.bvh", 72, 1 / 24)       # 0..71/24 s, as Blender writes 89/30 s
    imp = import_animation(chars_dir / "P0.bnc", bvh)
    assert imp.num_frames == 90
    assert any("between two frames at 30 fps" in w and "24 per second" in w for w in imp.warnings)


def test_a_file_on_the_grid_gets_no_extra_frame(chars_dir, tmp_path):
    bvh = _bvh(tmp_path / "move.bvh", 90, 1 / 30)
    imp = import_animation(chars_dir / "P0.bnc", bvh)
    assert imp.num_frames == 90 and not any("between two frames" in w for w in imp.warnings)


@pytest.mark.parametrize("n30", [1, 2, 7, 65, 89, 90, 91, 300])
def test_no_rate_drops_a_frame(n30):
    """Any 30 fps pose through any scene rate keeps at least its frames' time span."""
    for rate in (12, 24, 25, 50, 60):
        src_frames = int(round((n30 - 1) * rate / 30))       # the scene's last frame
        n = _frame_count(src_frames / rate, 30, True, "x", rate, [])
        assert (n - 1) / 30 >= src_frames / rate - 1e-9
        assert n - 1 <= src_frames / rate * 30 + 1
