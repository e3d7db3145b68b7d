"""simulate: tick i at t = i*dt, positions after moving up to t, the output fields."""
from __future__ import annotations

import json

import pytest

from meteor_anim.play.script import parse_script
from meteor_anim.play.simulate import simulate
from meteor_anim.synthetic import WALK_SPEED

FIELDS = {"t", "position", "velocity", "facing_deg", "on_ground", "touching_wall", "pose", "frame", "blending",
          "events"}


def _script(**kw):
    doc = {"dt": 1 / 30, "duration": 2.0, "start": {"position": [10, 20, 0], "facing_deg": 0},
           "commands": [{"t": 0, "play": 140, "blend": 0}]}
    doc.update(kw)
    return parse_script(json.dumps(doc))


def test_ticks_fields_and_times(sample) -> None:
    out = simulate(sample, _script())
    ticks = out["ticks"]
    assert list(out) == ["ticks"] and len(ticks) == 61
    assert all(set(t) == FIELDS for t in ticks)
    assert [t["t"] for t in ticks] == [round(i / 30, 9) for i in range(61)]
    assert ticks[0]["position"] == [10.0, 20.0, 0.0] and ticks[0]["pose"] == 140
    assert [e["type"] for e in ticks[0]["events"]] == ["pose_finished", "pose_started"]
    # as the game: tick 1 shows the walk's clock at 0 (its first shown tick moves nothing,
    # P 929-930, 1072), so after 1 s the character is 29 ticks' worth ahead (forward is -Y)
    assert ticks[30]["position"][1] == pytest.approx(20 - WALK_SPEED * 29 / 30, abs=1e-6)
    assert ticks[30]["velocity"][1] == pytest.approx(-WALK_SPEED, abs=1e-6)
    assert all(t["on_ground"] and not t["touching_wall"] for t in ticks)


def test_face_and_queue_commands(sample) -> None:
    s = _script(commands=[{"t": 0, "play": 295, "blend": 0}, {"t": 0.5, "queue": 296},
                          {"t": 1.0, "face_deg": 90}, {"t": 0.1, "queue": 296}])
    ticks = simulate(sample, s)["ticks"]
    kinds = [e["type"] for t in ticks for e in t["events"]]
    assert "queue_refused" in kinds and "queued" in kinds
    assert ticks[30]["facing_deg"] == pytest.approx(90)
    assert 296 in [t["pose"] for t in ticks]


def test_identical_scripts_give_identical_output(sample) -> None:
    s = _script(commands=[{"t": 0, "play": 140}, {"t": 0.4, "play": 295, "mode": "inertialize", "blend": 0.2},
                          {"t": 0.8, "queue": 296}, {"t": 1.2, "play": 144, "mode": "crossfade", "blend": 0.3}])
    assert json.dumps(simulate(sample, s)) == json.dumps(simulate(sample, s))
