"""CPU previews: the skinned, textured character lands in the picture as it should."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from meteor_anim.cli.main import main
from meteor_anim.model import load_character
from meteor_anim.outputs.preview import BACKGROUND, PreviewOptions, contact_sheet, render


def _mask(img: np.ndarray) -> np.ndarray:
    return np.any(img != np.array(BACKGROUND, np.uint8), axis=-1)


def _box(mask: np.ndarray):
    ys, xs = np.nonzero(mask)
    return xs.min(), xs.max(), ys.min(), ys.max()


@pytest.fixture(scope="module")
def p0(data_dir: Path):
    return load_character(data_dir, 0)


def test_rest_pose_fills_the_frame_and_is_textured(p0):
    img = render(p0, rest=True, options=PreviewOptions(size=256))
    m = _mask(img)
    x0, x1, y0, y1 = _box(m)
    assert 0.15 < m.mean() < 0.6
    assert max(x1 - x0, y1 - y0) > 0.8 * 256          # framed with a small margin
    grey = render(p0, rest=True, options=PreviewOptions(size=256, textured=False))
    colours = img[m][:, :3].astype(float)
    assert colours.std(axis=0).mean() > 15             # texture detail, not one flat colour
    assert np.abs(colours.mean(axis=0) - grey[_mask(grey)][:, :3].mean(axis=0)).max() > 10


def test_side_view_of_t_pose_is_narrow(p0):
    front = _box(_mask(render(p0, rest=True, options=PreviewOptions(size=256))))
    side = _box(_mask(render(p0, rest=True, options=PreviewOptions(size=256, yaw=90))))
    assert (side[1] - side[0]) < 0.5 * (front[1] - front[0])


def test_head_is_at_the_top(p0):
    img = render(p0, rest=True, options=PreviewOptions(size=256))
    m = _mask(img)
    rows = np.nonzero(m.any(axis=1))[0]
    top_row = m[rows[0] + 5]
    assert top_row.sum() < 0.15 * 256                  # a head, not two outstretched arms


def test_sheet_shows_root_motion(synth_folder: Path):
    ch = load_character(synth_folder, 0)
    sheet = contact_sheet(ch, 23, 4, columns=4, options=PreviewOptions(size=128))
    assert sheet.shape == (128, 512, 4)
    centres = []
    for i in range(4):
        m = _mask(sheet[:, i * 128:(i + 1) * 128])
        centres.append(np.nonzero(m)[1].mean())
    assert centres[-1] > centres[0] + 5                # the synthetic d_base walks along +X


def test_cli_render(tmp_path: Path, data_dir: Path, capsys):
    out = tmp_path / "p1.png"
    assert main(["render", str(data_dir), "-c", "1", "--pose", "20", "--time", "0.3", "--size", "96",
                 "-o", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["width"] == 96 and Image.open(out).size == (96, 96)
    assert main(["render", str(data_dir), "-c", "1", "-o", str(out)]) == 2       # no overwrite
    assert "exists" in capsys.readouterr().err
    assert main(["render", str(data_dir), "-c", "1", "--sheet", "3", "-o", str(tmp_path / "s.png")]) == 2
