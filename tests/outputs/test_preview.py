"""CPU previews: the skinned, textured character lands in the picture as it should; ground,
shadow, anti-aliasing, bilinear filtering, alpha modes, animated renders and their files."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from meteor_anim.cli.main import main
from meteor_anim.errors import MeteorError
from meteor_anim.model import load_character
from meteor_anim.outputs.preview import BACKGROUND, PreviewOptions, contact_sheet, move_times, render, render_frames

#: a plain front view on the background: silhouettes can be measured
FLAT = dict(ground=False, pitch=0.0, supersample=1)


def _mask(img: np.ndarray) -> np.ndarray:
    return np.any(img != np.array(BACKGROUND, np.uint8), axis=-1)


def _box(mask: np.ndarray):
    ys, xs = np.nonzero(mask)
    return xs.min(), xs.max(), ys.min(), ys.max()


@pytest.fixture(scope="module")
def p0(data_dir: Path):
    return load_character(data_dir, 0)


def test_rest_pose_fills_the_frame_and_is_textured(p0):
    img = render(p0, rest=True, options=PreviewOptions(size=256, **FLAT))
    m = _mask(img)
    x0, x1, y0, y1 = _box(m)
    assert 0.15 < m.mean() < 0.6
    assert max(x1 - x0, y1 - y0) > 0.8 * 256          # framed with a small margin
    grey = render(p0, rest=True, options=PreviewOptions(size=256, textured=False, **FLAT))
    colours = img[m][:, :3].astype(float)
    assert colours.std(axis=0).mean() > 15             # texture detail, not one flat colour
    assert np.abs(colours.mean(axis=0) - grey[_mask(grey)][:, :3].mean(axis=0)).max() > 10


def test_side_view_of_t_pose_is_narrow(p0):
    front = _box(_mask(render(p0, rest=True, options=PreviewOptions(size=256, **FLAT))))
    side = _box(_mask(render(p0, rest=True, options=PreviewOptions(size=256, yaw=90, **FLAT))))
    assert (side[1] - side[0]) < 0.5 * (front[1] - front[0])


def test_head_is_at_the_top(p0):
    img = render(p0, rest=True, options=PreviewOptions(size=256, **FLAT))
    m = _mask(img)
    rows = np.nonzero(m.any(axis=1))[0]
    top_row = m[rows[0] + 5]
    assert top_row.sum() < 0.15 * 256                  # a head, not two outstretched arms


def test_sheet_shows_root_motion(synth_folder: Path):
    ch = load_character(synth_folder, 0)
    sheet = contact_sheet(ch, 23, 4, columns=4, options=PreviewOptions(size=128, **FLAT), labels=False)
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
    assert "--sheet needs --pose" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------
# drawing quality
# ---------------------------------------------------------------------------------------
def test_supersampling_is_the_average_of_a_larger_render(p0):
    big = render(p0, rest=True, options=PreviewOptions(size=240, **FLAT)).astype(float)
    ss = render(p0, rest=True, options=PreviewOptions(size=80, ground=False, pitch=0.0, supersample=3))
    down = big[..., :3].reshape(80, 3, 80, 3, 3).mean(axis=(1, 3))
    assert np.abs(down - ss[..., :3]).max() <= 1.0
    m = _mask(ss)
    edge = m & ~np.all(np.abs(ss[..., :3].astype(int) - np.array(BACKGROUND[:3])) > 20, axis=-1)
    assert edge.sum() > 50                                  # partly covered pixels: anti-aliased edges


def test_textures_are_filtered_bilinearly():
    from meteor_anim.outputs.raster import _texel, pack_textures
    tex = np.zeros((2, 2, 4), np.uint8)
    tex[:, 1] = 200                                          # right column bright
    flat, meta = pack_textures([tex])
    out = np.zeros(4)
    _texel(flat, 0, 2, 2, 0.5, 0.5, out)                     # between the columns: their average
    assert np.allclose(out, 100.0)
    _texel(flat, 0, 2, 2, 0.75, 0.25, out)                   # a texel centre: that texel
    assert np.allclose(out, 200.0)
    _texel(flat, 0, 2, 2, 1.0, 0.5, out)                     # wraps around
    assert np.allclose(out, 100.0)


def test_alpha_mask_cuts_out_and_blend_blends(p0):
    assert any(m.alpha_blend for m in p0.mesh.materials)
    mask = render(p0, rest=True, options=PreviewOptions(size=200, **FLAT)).astype(int)
    blend = render(p0, rest=True, options=PreviewOptions(size=200, alpha="blend", **FLAT)).astype(int)
    differ = np.abs(mask - blend).sum(-1) > 6
    assert 0 < differ.sum() < 0.1 * _mask(mask).sum()        # the cut-out edges, not the whole body
    with pytest.raises(Exception, match="alpha mode"):
        PreviewOptions(alpha="fade")


def test_ground_grid_and_soft_shadow(p0, monkeypatch):
    from meteor_anim.outputs import preview
    opt = PreviewOptions(size=256, supersample=2)
    img = render(p0, rest=True, options=opt).astype(float)
    flat = render(p0, rest=True, options=PreviewOptions(size=256, ground=False, supersample=2))
    assert _mask(img.astype(np.uint8)).sum() > _mask(flat).sum() + 0.2 * 256 * 256   # a floor around him
    monkeypatch.setattr(preview._Scene, "shadow", lambda self, p: np.zeros((self.h, self.w), np.float32))
    no_shadow = render(p0, rest=True, options=opt).astype(float)
    dark = no_shadow.mean(-1) - img.mean(-1)
    assert dark.min() > -0.6 and dark.max() > 8                   # the shadow only darkens
    ys, xs = np.nonzero(dark > 1)
    body_ys = np.nonzero(_mask(flat))[0]
    assert ys.mean() > np.percentile(body_ys, 60)                 # on the floor, at his feet
    assert len(np.unique(np.round(dark[dark > 0.5]))) > 10        # soft: a gradient, not a hard edge
    row = img.mean(-1)[-6]
    assert row.max() - row.min() > 10                             # grid lines on the floor


def test_frames_of_a_move_share_one_framing_and_change(synth_folder: Path):
    ch = load_character(synth_folder, 0)
    times = move_times(ch.clip(23).duration, 10)
    assert len(times) == max(1, round(ch.clip(23).duration * 10)) and times[1] == pytest.approx(0.1)
    frames = render_frames(ch, 23, times[:4], options=PreviewOptions(size=96, **FLAT))
    assert len(frames) == 4 and all(f.shape == (96, 96, 4) for f in frames)
    cx = [np.nonzero(_mask(f))[1].mean() for f in frames]
    assert cx[3] > cx[0] + 2                                 # root motion shows: same framing
    assert np.abs(frames[0].astype(int) - frames[3].astype(int)).sum() > 0


def test_frames_drawn_in_threads_are_the_frames_drawn_one_by_one(synth_folder: Path):
    """Frames are drawn in threads (the kernels release the GIL); the pictures are the same,
    in order, and progress is reported once per frame, in order."""
    ch = load_character(synth_folder, 0)
    times = move_times(ch.clip(23).duration, 10)[:5]
    opt = PreviewOptions(size=64, supersample=2)           # with ground and shadow
    seen: list = []
    one = render_frames(ch, 23, times, options=opt, threads=1)
    many = render_frames(ch, 23, times, options=opt, threads=3, progress=lambda d, t: seen.append((d, t)))
    assert len(one) == len(many) == 5
    assert all(np.array_equal(a, b) for a, b in zip(one, many))
    assert seen == [(i, 5) for i in range(1, 6)]
    with pytest.raises(MeteorError, match="threads must be at least 1"):
        render_frames(ch, 23, times, options=opt, threads=0)


def test_render_threads_option_is_checked_and_animated_only(synth_folder: Path, tmp_path: Path, capsys):
    out = tmp_path / "m.gif"
    assert main(["render", str(synth_folder), "--character", "0", "--pose", "23", "--frames", "3",
                 "--size", "48", "--threads", "2", "-q", "-o", str(out)]) == 0
    assert Image.open(out).n_frames == 3
    for bad in ("0", "65", "x"):
        with pytest.raises(SystemExit):
            main(["render", str(synth_folder), "--character", "0", "--pose", "23", "--threads", bad,
                  "-o", str(tmp_path / "b.gif")])
        assert "--threads" in capsys.readouterr().err
    assert main(["render", str(synth_folder), "--character", "0", "--threads", "2",
                 "-o", str(tmp_path / "still.png")]) == 2
    assert "--threads needs --pose" in capsys.readouterr().err


def test_render_says_which_textures_it_could_not_find(sample_folder: Path, tmp_path: Path, capsys):
    """A folder without its textures (e.g. the characters/ subfolder given instead of the
    game folder) renders grey: the command says so, once per texture, and not with
    --no-texture."""
    import shutil
    bare = tmp_path / "bare"
    shutil.copytree(sample_folder, bare)
    shutil.rmtree(bare / "textures")
    args = ["render", str(bare), "--character", "0", "--size", "48", "--force"]
    assert main(args + ["-o", str(tmp_path / "grey.png")]) == 0
    err = capsys.readouterr().err
    assert err.count("texture sample01.tga not found; drawn without it") == 1, err
    assert main(args + ["--no-texture", "-o", str(tmp_path / "flat.png")]) == 0
    assert "not found" not in capsys.readouterr().err
    assert main(["render", str(sample_folder), "--character", "0", "--size", "48", "-o",
                 str(tmp_path / "textured.png")]) == 0
    assert "not found" not in capsys.readouterr().err


def test_sheet_tiles_carry_their_time(p0):
    opt = PreviewOptions(size=128, **FLAT)
    plain = contact_sheet(p0, 20, 4, options=opt, labels=False)
    labelled = contact_sheet(p0, 20, 4, options=opt)
    diff = np.any(plain != labelled, axis=-1)
    for i in range(4):
        tile = diff[:, i * 128:(i + 1) * 128]
        ys, xs = np.nonzero(tile)
        assert len(ys) and ys.max() < 40 and xs.max() < 100   # a label in the top-left corner only


def test_sheet_tiles_carry_the_pose_id_and_name(p0):
    """Issue 26: each tile says which pose it is (id and name), above its time; the Chinese
    name is drawn with the shipped Noto Sans SC, so its characters are glyphs, not boxes."""
    from PIL import Image

    from meteor_anim.outputs.labels import draw_label, text_runs
    name = p0.pose(20).name
    assert name and any(ord(c) > 0x2E80 for c in name)
    opt = PreviewOptions(size=256, **FLAT)
    plain = contact_sheet(p0, 20, 2, options=opt, labels=False)
    labelled = contact_sheet(p0, 20, 2, options=opt)
    size = 256 // 20
    for i in range(2):
        tile_plain, tile = plain[:, i * 256:(i + 1) * 256], labelled[:, i * 256:(i + 1) * 256]
        # the tile's label is exactly the pose line over the time line
        want = Image.fromarray(np.ascontiguousarray(tile_plain), "RGBA")
        draw_label(want, [f"pose 20 {name}", f"{i * p0.clip(20).duration / 2:.3f} s"], size, 256)
        assert np.array_equal(np.asarray(want), tile)
    runs = text_runs(f"pose 20 {name}", 20)
    assert runs[0][0] == "pose 20 " and "".join(r for r, _ in runs) == f"pose 20 {name}"
    cjk = [f for run, f in runs if any(ord(c) > 0x2E80 for c in run)]
    assert cjk and all(f.getname()[0].startswith("Noto Sans SC") for f in cjk)
    masks = [np.asarray(f.getmask(c)) for run, f in runs for c in run if ord(c) > 0x2E80]
    assert all(m.any() for m in masks)
    assert len({m.tobytes() for m in masks}) == len(set(c for c in name if ord(c) > 0x2E80))   # no two alike


# ---------------------------------------------------------------------------------------
# files: GIF, MP4, WebP, PNG by extension
# ---------------------------------------------------------------------------------------
def test_gif_and_mp4_have_the_requested_frames_and_size(tmp_path: Path, data_dir: Path, capsys):
    import imageio_ffmpeg
    for name in ("walk.gif", "walk.mp4", "walk.webp"):
        out = tmp_path / name
        assert main(["render", str(data_dir), "-c", "0", "--pose", "20", "--size", "160x120", "--fps", "12",
                     "--frames", "9", "--supersample", "1", "-o", str(out), "--json"]) == 0
        info = json.loads(capsys.readouterr().out)
        assert info["frames"] == 9 and info["width"] == 160 and info["height"] == 120
        assert info["format"] == name.rsplit(".", 1)[1]
        if name.endswith(".mp4"):
            gen = imageio_ffmpeg.read_frames(str(out))
            meta = next(gen)
            frames = [np.frombuffer(f, np.uint8).reshape(120, 160, 3) for f in gen]
            assert tuple(meta["size"]) == (160, 120) and len(frames) == 9
            assert meta["fps"] == pytest.approx(12)
        else:
            im = Image.open(out)
            assert im.format == ("GIF" if name.endswith(".gif") else "WEBP")
            assert im.size == (160, 120) and im.n_frames == 9
            frames = []
            for k in (0, 8):
                im.seek(k)
                frames.append(np.asarray(im.convert("RGB")))
            if name.endswith(".gif"):
                assert im.info["loop"] == 0 and abs(im.info["duration"] - 1000 / 12) <= 10   # GIF: 1/100 s
        assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum(-1).astype(bool).sum() > 100


def test_default_frame_count_is_one_pass(tmp_path: Path, data_dir: Path, capsys):
    out = tmp_path / "p.gif"
    assert main(["render", str(data_dir), "-c", "0", "--pose", "20", "--size", "64", "--fps", "10",
                 "--supersample", "1", "--no-ground", "-o", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    ch = load_character(data_dir, 0, with_mesh=False)
    assert info["frames"] == round(ch.clip(20).duration * 10) == Image.open(out).n_frames


@pytest.mark.parametrize("argv, message", [
    (["-o", "x.jpg"], "unknown output extension '.jpg'"),
    (["-o", "x"], "unknown output extension '(none)'"),
    (["--fps", "nan", "-o", "x.gif"], "--fps must be in 1..120"),
    (["--fps", "0", "-o", "x.gif"], "--fps must be in 1..120"),
    (["--fps", "121", "-o", "x.gif"], "--fps must be in 1..120"),
    (["--size", "10x10", "-o", "x.gif"], "16..4096"),
    (["--size", "axb", "-o", "x.gif"], "WxH"),
    (["--pitch", "90", "-o", "x.gif"], "--pitch must be in -89..89"),
    (["--yaw", "inf", "-o", "x.gif"], "--yaw must be in -360..360"),
    (["--time", "-1", "-o", "x.png"], "--time must be in 0..3600"),
    (["--frames", "0", "-o", "x.gif"], "--frames must be in 1..5000"),
    (["--supersample", "9", "-o", "x.gif"], "--supersample must be in 1..8"),
    (["--sheet", "300", "-o", "x.png"], "--sheet must be in 1..256"),
])
def test_bad_options_are_refused_at_parse(tmp_path: Path, data_dir: Path, capsys, argv, message):
    with pytest.raises(SystemExit) as e:
        main(["render", str(data_dir), "-c", "0", "--pose", "20", *argv])
    assert e.value.code == 2 and message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_writers_refuse_what_they_cannot_hold(tmp_path: Path):
    from meteor_anim.errors import MeteorError
    from meteor_anim.outputs.movie import encode, write_render
    f = np.zeros((20, 30, 4), np.uint8)
    with pytest.raises(MeteorError, match="a PNG holds one picture"):
        encode([f, f], "png")
    with pytest.raises(MeteorError, match="even width and height"):
        encode([np.zeros((21, 30, 3), np.uint8)], "mp4")
    with pytest.raises(MeteorError, match="unknown output extension"):
        write_render(tmp_path / "a.bmp", [f])
    p = write_render(tmp_path / "a.png", [f])
    assert Image.open(p).size == (30, 20)
    with pytest.raises(MeteorError, match="exists"):
        write_render(tmp_path / "a.png", [f])
