"""meteor-anim simulate with character motion: --world, jump/target, --csv, --plot."""
from __future__ import annotations

import csv
import json

import pytest

from meteor_anim.cli.main import main


def _write(tmp_path, name, doc) -> str:
    p = tmp_path / name
    p.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return str(p)


SCRIPT = {"dt": 1 / 30, "duration": 2.0, "commands": [{"t": 0, "play": 140}, {"t": 0.3, "jump": 368.8},
                                                       {"t": 1.2, "target": [20, -80, 0]}, {"t": 1.3, "play": 295},
                                                       {"t": 1.8, "target": None}]}
WORLD = {"boxes": [{"min": [-300, -300, -10], "max": [300, 300, 0]}, {"min": [-300, -140, 0], "max": [300, -120, 80]}]}


def test_world_csv_plot(sample_folder, tmp_path, capsys) -> None:
    s, w = _write(tmp_path, "s.json", SCRIPT), _write(tmp_path, "w.json", WORLD)
    c, png = tmp_path / "out.csv", tmp_path / "out.png"
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, "--world", w, "--json",
                 "--csv", str(c), "--plot", str(png)]) == 0
    ticks = json.loads(capsys.readouterr().out)["ticks"]
    assert max(t["position"][2] for t in ticks) == pytest.approx(68.0, abs=0.5)
    assert all(isinstance(t["on_ground"], bool) and isinstance(t["touching_wall"], bool) for t in ticks)
    assert any(t["contact_normal"] == pytest.approx([0, 0, 1]) for t in ticks)
    rows = list(csv.DictReader(c.open()))
    assert len(rows) == len(ticks) and float(rows[-1]["t"]) == pytest.approx(2.0, abs=1e-6)
    assert float(rows[20]["z"]) == pytest.approx(ticks[20]["position"][2], abs=1e-5)
    from PIL import Image
    im = Image.open(png)
    assert im.format == "PNG" and im.size[0] > 500
    import numpy as np
    assert len(np.unique(np.asarray(im.convert("L")))) > 20          # something was drawn
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_endless_floor_without_world(sample_folder, tmp_path, capsys) -> None:
    s = _write(tmp_path, "s.json", {"dt": 0.1, "duration": 1.0, "commands": [{"t": 0, "play": 140}]})
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, "--json"]) == 0
    ticks = json.loads(capsys.readouterr().out)["ticks"]
    assert all(t["on_ground"] and 0 <= t["position"][2] < 0.05 for t in ticks)


@pytest.mark.parametrize("world, msg", [
    ('{"boxes": [{"min": [0, 0, 0], "max": [1, 1]}]}', "boxes[0].max"),
    ("{", "invalid JSON"),
    (None, "file not found"),
])
def test_bad_world_exits_2_with_one_line(sample_folder, tmp_path, capsys, world, msg) -> None:
    s = _write(tmp_path, "s.json", {"dt": 0.1, "duration": 1.0})
    w = _write(tmp_path, "w.json", world) if world is not None else str(tmp_path / "missing.json")
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, "--world", w]) == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and len(err.splitlines()) == 1 and ("w.json" in err or "missing.json" in err)


@pytest.mark.parametrize("cmd, msg", [
    ({"t": 0, "jump": -5}, "commands[0].jump"),
    ({"t": 0, "jump": 900}, "commands[0].jump"),
    ({"t": 0, "target": [1, 2]}, "commands[0].target"),
    ({"t": 0, "target": "here"}, "commands[0].target"),
    ({"t": 0, "jump": 368.8, "direction": "up"}, "commands[0].direction"),
    ({"t": 0, "wall_kick": False}, "commands[0].wall_kick"),
    ({"t": 0, "wall_kick": True, "direction": "left"}, "commands[0]"),
])
def test_bad_motion_commands_exit_2(sample_folder, tmp_path, capsys, cmd, msg) -> None:
    s = _write(tmp_path, "s.json", {"dt": 0.1, "duration": 1.0, "commands": [cmd]})
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s]) == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and len(err.splitlines()) == 1


def test_json_scene_with_up_y_flag_is_refused(sample_folder, tmp_path, capsys) -> None:
    s, w = _write(tmp_path, "s.json", {"dt": 0.1, "duration": 0.2}), _write(tmp_path, "w.json", WORLD)
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, "--world", w, "--up", "y"]) == 2
    assert "up" in capsys.readouterr().err


def test_jump_direction_and_wall_kick(sample_folder, tmp_path, capsys) -> None:
    """A forward jump in 151 (180 along the facing, native -Y at facing 0) into a wall starts a
    wall run (161, facing it); the kick then sends the character 100 back off the wall and 100
    up (the remake's ProcessTouchWallJump from ClimbUp, MU ~1470; 447.2 is only the mid-jump kick)."""
    script = {"dt": 1 / 60, "duration": 1.2, "commands": [{"t": 0.1, "play": 151, "blend": 0},
                                                           {"t": 0.1, "jump": 368.8, "direction": "forward"},
                                                           {"t": 0.5, "wall_kick": True}]}
    world = {"boxes": [{"min": [-300, -300, -10], "max": [300, 300, 0]},
                       {"min": [-300, -80, 0], "max": [300, -40, 600]}]}
    s, w = _write(tmp_path, "s.json", script), _write(tmp_path, "w.json", world)
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, "--world", w, "--json"]) == 0
    ticks = json.loads(capsys.readouterr().out)["ticks"]
    flight = [t for t in ticks if 0.1 < t["t"] < 0.15]
    assert flight and all(t["velocity"][1] == pytest.approx(-180.0, abs=1e-6) for t in flight)
    assert any(t["touching_wall"] for t in ticks if t["t"] < 0.5)
    kicked = next(t for t in ticks if t["t"] > 0.5)
    assert kicked["velocity"][1] > 60.0 and 50.0 < kicked["velocity"][2] < 100.0
    assert ticks[-1]["position"][1] > -20.0                          # back off the wall


def test_the_script_integrator_reaches_the_command_line(sample_folder, tmp_path, capsys) -> None:
    """``"integrator": "game"``: the game's per-frame order peaks the 368.8 jump at the
    frame-by-frame sum (74.19 at 30 ticks/s), the default exact one at 68."""
    tops = {}
    for integrator in ("game", "exact"):
        script = {"dt": 1 / 30, "duration": 1.2, "integrator": integrator,
                  "commands": [{"t": 0.1, "play": 151, "blend": 0}, {"t": 0.1, "jump": 368.8}]}
        s = _write(tmp_path, f"{integrator}.json", script)
        assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, "--json"]) == 0
        z = [t["position"][2] for t in json.loads(capsys.readouterr().out)["ticks"]]
        tops[integrator] = max(z) - z[3]
    v, h, top = 368.8, 0.0, 0.0
    while v > 0:
        h, v = h + v / 30, v - 1000 / 30
        top = max(top, h)
    assert tops["game"] == pytest.approx(top, abs=1e-6) and round(top, 2) == 74.19
    assert tops["exact"] == pytest.approx(68.0, abs=0.05)


def test_csv_and_plot_are_not_overwritten_without_force(sample_folder, tmp_path, capsys) -> None:
    s = _write(tmp_path, "s.json", {"dt": 0.1, "duration": 0.5, "commands": [{"t": 0, "play": 140}]})
    c, png = tmp_path / "old.csv", tmp_path / "old.png"
    c.write_text("mine")
    png.write_bytes(b"mine")
    for flag, path in (("--csv", c), ("--plot", png)):
        assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, flag, str(path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(path) in err[0] and "--force" in err[0]
    assert c.read_text() == "mine" and png.read_bytes() == b"mine"
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, "--csv", str(c), "--plot", str(png),
                 "--force", "--json"]) == 0
    capsys.readouterr()
    assert c.read_text().startswith("t,") and png.read_bytes()[:4] == b"\x89PNG"
