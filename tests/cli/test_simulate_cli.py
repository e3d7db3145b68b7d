"""meteor-anim simulate: JSON output, the human table, bad scripts exit 2 with one line."""
from __future__ import annotations

import json

import pytest

from meteor_anim.cli.main import main


def _write(tmp_path, doc) -> str:
    p = tmp_path / "s.json"
    p.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return str(p)


def test_simulate_json(sample_folder, tmp_path, capsys) -> None:
    s = _write(tmp_path, {"dt": 0.0333, "duration": 1.0, "start": {"position": [0, 0, 0], "facing_deg": 0},
                          "commands": [{"t": 0, "play": 140, "blend": 0.1, "mode": "freeze"},
                                       {"t": 0.5, "queue": 295}, {"t": 0.7, "face_deg": 90}]})
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["ticks"]) == 31
    assert set(out["ticks"][0]) == {"t", "position", "velocity", "facing_deg", "on_ground", "touching_wall",
                                    "pose", "frame", "blending", "events", "contact_normal", "attack_volumes"}


def test_simulate_table(sample_folder, tmp_path, capsys) -> None:
    s = _write(tmp_path, {"dt": 0.1, "duration": 0.5, "commands": [{"t": 0, "play": 140}]})
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].split() == ["t", "x", "y", "z", "facing", "pose", "frame", "blending", "ground",
                                           "wall", "events"]
    assert len(out.splitlines()) == 2 + 6


@pytest.mark.parametrize("doc, msg", [
    ({"dt": 0.1, "duration": 1, "commands": [{"t": -1, "play": 1}]}, "commands[0].t"),
    ("{", "not valid JSON"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 0, "play": 999}]}, "pose 999"),
])
def test_simulate_bad_script_exits_2(sample_folder, tmp_path, capsys, doc, msg) -> None:
    s = _write(tmp_path, doc)
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", s]) == 2
    err = capsys.readouterr().err
    assert msg in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("value", ["-1", "x", "10000"])
def test_simulate_checks_the_character_number(sample_folder, tmp_path, capsys, value) -> None:
    s = _write(tmp_path, {"dt": 0.1, "duration": 1})
    with pytest.raises(SystemExit) as e:
        main(["simulate", str(sample_folder), "-c", value, "--script", s])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "0..9999" in err or "whole number" in err


def test_help_names_every_script_action(capsys) -> None:
    """The command's description lists what a script can say (a new action must be named)."""
    from meteor_anim.play.script import ACTIONS
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for action in ACTIONS:
        assert action in text, action
