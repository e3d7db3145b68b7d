"""The simulate script: schema errors name the field; valid scripts read back; fuzz-safe."""
from __future__ import annotations

import json

import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.play.script import ScriptError, parse_script, read_script

GOOD = {"dt": 0.0333, "duration": 3.0, "start": {"position": [1, 2, 0], "facing_deg": 30},
        "commands": [{"t": 0, "play": 900, "blend": 0.1, "mode": "freeze"}, {"t": 0.5, "queue": 901},
                     {"t": 1.5, "face_deg": 90}]}


def test_the_issue_example_reads() -> None:
    s = parse_script(json.dumps(GOOD))
    assert s.dt == 0.0333 and s.duration == 3.0 and s.position == (1.0, 2.0, 0.0) and s.facing_deg == 30
    assert [(c.t, c.action, c.value, c.blend, c.mode) for c in s.commands] == [
        (0.0, "play", 900, 0.1, "freeze"), (0.5, "queue", 901, None, "freeze"), (1.5, "face_deg", 90, None, "freeze")]
    assert s.num_ticks == 91


def test_commands_are_sorted_by_time_stably() -> None:
    doc = {"dt": 0.1, "duration": 1, "commands": [{"t": 0.5, "play": 2}, {"t": 0.1, "play": 1}, {"t": 0.5, "queue": 3}]}
    assert [c.value for c in parse_script(json.dumps(doc)).commands] == [1, 2, 3]


@pytest.mark.parametrize("doc, field", [
    ({"dt": 0, "duration": 1}, "dt"),
    ({"dt": 0.1}, "script: 'duration' is a required property"),
    ({"dt": 0.1, "duration": -1}, "duration"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 0, "play": 1}, {"t": -1, "play": 3}]}, "commands[1].t"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 1, "play": 3, "mode": "fade"}]}, "commands[0].mode"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 1, "plya": 3}]}, "commands[0]: needs one action"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 1, "play": 3, "queue": 4}]}, "commands[0]: has 2 actions"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 1, "face_deg": 3, "blend": 1}]}, "commands[0]: Additional"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 1, "play": 2.5}]}, "commands[0].play"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 1, "play": 2, "blend": -0.1}]}, "commands[0].blend"),
    ({"dt": 0.1, "duration": 1, "start": {"position": [1, 2]}}, "start.position"),
    ({"dt": 0.1, "duration": 1, "start": {"facing": 2}}, "start: Additional"),
    ({"dt": 0.1, "duration": 1, "extra": 1}, "script: Additional"),
    ({"dt": 1e-6, "duration": 1000}, "duration: 1000 s at dt"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 0, "move": "up"}]}, "commands[0].move"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 0, "move": [1.5, 0]}]}, "commands[0].move"),
    ({"dt": 0.1, "duration": 1, "commands": [{"t": 0, "move": "forward", "speed": -1}]}, "commands[0].speed"),
])
def test_a_bad_script_names_the_field(doc, field) -> None:
    with pytest.raises(ScriptError) as e:
        parse_script(json.dumps(doc), "S.json")
    msg = str(e.value)
    assert msg.startswith("S.json: ") and field in msg and "\n" not in msg


@pytest.mark.parametrize("text, what", [("[1", "line 1 column 3"), ('{"dt": NaN, "duration": 1}', "NaN"),
                                        ('{"dt": 1, "dt": 1, "duration": 1}', "twice"), ("", "line 1")])
def test_bad_json(text, what) -> None:
    with pytest.raises(ScriptError, match=what):
        parse_script(text, "S.json")


def test_read_script_file_errors(tmp_path) -> None:
    with pytest.raises(ScriptError, match="file not found"):
        read_script(tmp_path / "none.json")
    with pytest.raises(ScriptError, match="is a folder"):
        read_script(tmp_path)
    p = tmp_path / "bad.json"
    p.write_bytes(b'{"dt": 0.1, "duration": 1, "commands": [{"t": 0, "play": "\xff"}]}')
    with pytest.raises(ScriptError, match="not UTF-8"):
        read_script(p)


json_values = st.recursive(st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats() | st.text(max_size=8),
                           lambda c: st.lists(c, max_size=4) | st.dictionaries(
                               st.sampled_from(["dt", "duration", "start", "commands", "t", "play", "queue",
                                                "face_deg", "blend", "mode", "position", "facing_deg", "x"]),
                               c, max_size=5), max_leaves=20)


@settings(max_examples=300, deadline=None)
@given(doc=json_values)
def test_any_json_is_read_or_refused_with_a_script_error(doc) -> None:
    try:
        text = json.dumps(doc, allow_nan=True)
    except (ValueError, TypeError):
        return
    try:
        s = parse_script(text)
    except ScriptError as e:
        assert "\n" not in str(e)
        return
    assert s.dt > 0 and s.num_ticks >= 1


def test_the_move_action_takes_a_direction_a_stick_or_null() -> None:
    doc = {"dt": 0.1, "duration": 1, "commands": [{"t": 0, "move": "forward", "speed": 1200},
                                                  {"t": 0.5, "move": [0.5, -1]}, {"t": 0.8, "move": None}]}
    cmds = parse_script(json.dumps(doc)).commands
    assert [(c.action, c.value) for c in cmds] == [("move", "forward"), ("move", [0.5, -1]), ("move", None)]
    assert cmds[0].extra == {"speed": 1200}
