"""``meteor-anim demo``: runs without game data, every output is real and checked."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from meteor_anim.cli.main import main
from meteor_anim.synthetic import POSES

from ..outputs.helpers import validate


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "out"
    import io
    from contextlib import redirect_stdout
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["demo", "--out", str(out)])
    return rc, buf.getvalue(), out


def test_demo_exits_0_with_a_progress_line_per_step(demo_run):
    rc, text, out = demo_run
    assert rc == 0
    lines = [ln for ln in text.splitlines() if ln.startswith("[")]
    assert [ln.split("]")[0] + "]" for ln in lines] == [f"[{i}/{len(lines)}]" for i in range(1, len(lines) + 1)]
    summary = json.loads((out / "demo.json").read_text(encoding="utf-8"))
    for path in summary["outputs"].values():
        assert Path(path).exists()
        assert str(path) in text                    # it says where each output is
    assert "meteor-anim view" in summary["viewer_command"] and summary["viewer_command"] in text


def test_demo_glb_passes_the_khronos_validator(demo_run):
    _, _, out = demo_run
    rep = validate([out / "p0.glb"])[0]
    assert rep["issues"]["numErrors"] == 0 and rep["issues"]["numWarnings"] == 0, rep["issues"]["messages"]
    assert rep["info"]["animationCount"] == len(POSES)


def test_demo_gif_moves(demo_run):
    from PIL import Image, ImageSequence
    import numpy as np
    _, _, out = demo_run
    with Image.open(out / "p0_walk_attack.gif") as im:
        assert im.n_frames > 10 and im.info.get("loop") == 0
        frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]
    assert any(not np.array_equal(frames[0], f) for f in frames[1:])


def test_demo_runs_again_into_the_same_folder(demo_run, capsys):
    _, _, out = demo_run
    assert main(["demo", "--out", str(out)]) == 0
    assert "done:" in capsys.readouterr().out


def test_demo_refuses_a_file_as_out_dir(tmp_path: Path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["demo", "--out", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(f) in err[0]


def test_demo_on_a_game_folder(data_dir: Path, tmp_path: Path, capsys):
    assert main(["demo", str(data_dir), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "character 0" in out and (tmp_path / "o" / "p0.glb").exists()
    # no character.amb, so no playable attack: the GIF is named for what it shows (issue 26)
    assert "(no playable attack)" in out and (tmp_path / "o" / "p0_walk.gif").exists()
    assert not (tmp_path / "o" / "p0_walk_attack.gif").exists()
    # the game's walk does not move d_base: the demo walks it by the stick, into the wall
    assert "walked by the stick" in out and "stopped at the wall" in out
    script = json.loads((tmp_path / "o" / "wall_script.json").read_text(encoding="utf-8"))
    assert {"t": 0, "move": "forward"} in script["commands"]


def test_demo_simulate_shows_the_wall_stop_and_the_jump(demo_run):
    from meteor_anim.cli.demo import WALL_Y
    from meteor_anim.motion.constants import RADIUS
    _, text, out = demo_run
    ticks = json.loads((out / "p0_wall_jump.json").read_text(encoding="utf-8"))["ticks"]
    at_wall = [tk for tk in ticks if tk["touching_wall"]]
    assert at_wall and all(tk["pose"] == 140 and tk["t"] < 2.0 + 1e-6 for tk in at_wall)
    ys = [tk["position"][1] for tk in at_wall]
    assert max(ys) - min(ys) < 1e-6                       # it stays stopped, pressed against the wall
    assert abs(ys[0] - WALL_Y) - RADIUS < 0.05
    first = at_wall[0]["t"]
    assert first == pytest.approx((abs(WALL_Y) - RADIUS) / 60.0, abs=0.05)   # the walk's 60 units/s
    assert max(tk["position"][2] for tk in ticks) == pytest.approx(68.0, abs=0.5)
    assert any(tk["pose"] == 151 for tk in ticks) and ticks[-1]["on_ground"]
    from PIL import Image
    with Image.open(out / "p0_wall_jump.png") as im:
        assert im.format == "PNG" and im.size[0] > 200
    assert "stopped at the wall" in text


def test_demo_refuses_a_non_empty_folder_that_is_no_demo_unless_forced(tmp_path: Path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["demo", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(out) in err[0] and "--force" in err[0]
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]         # nothing written
    assert main(["demo", "--out", str(out), "--force"]) == 0
    assert (out / "notes.txt").read_text() == "keep me" and (out / "demo.json").exists()


def test_demo_says_how_many_frames_the_gif_holds(demo_run):
    from PIL import Image
    _, text, out = demo_run
    with Image.open(out / "p0_walk_attack.gif") as im:
        n = im.n_frames
    line = next(ln for ln in text.splitlines() if "GIF of" in ln)
    assert f"({n} frames in the file" in line
