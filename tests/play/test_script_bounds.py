"""Scripts an attacker writes (issue 27): many invalid commands, deep nesting, the tick limit,
FIFOs and the memory budget -- one ScriptError line, bounded time and memory."""
from __future__ import annotations

import json
import os
import resource
import time
import tracemalloc
from pathlib import Path

import pytest

from meteor_anim import _budget
from meteor_anim.play.script import MAX_COMMANDS, MAX_TICKS, ScriptError, parse_script, read_script


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _bounded(text: str, cpu_limit: float, peak_limit: int) -> ScriptError:
    tracemalloc.start()
    t0 = _cpu()
    try:
        with pytest.raises(ScriptError) as e:
            parse_script(text, "S.json")
        cpu = _cpu() - t0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert cpu < cpu_limit, f"{cpu:.2f} s of CPU"
    assert peak < peak_limit, f"peak {peak / 1e6:.0f} MB"
    return e.value


def test_12000_invalid_commands_stop_at_the_first() -> None:
    """Was 526 MB and 7 s (every error collected, then ranked); now the first bad command."""
    text = json.dumps({"dt": 0.0333, "duration": 1, "commands": [{"t": 0, "play": "xx"}] * 12_000})
    err = _bounded(text, 2.0, 40 << 20)
    assert str(err) == "S.json: commands[0].play: 'xx' is not of type 'integer'"


def test_megabytes_of_invalid_commands_are_bounded() -> None:
    """2.7 MB of them took 4.2 GB and 103 s."""
    bad = [{"t": 0, "play": 900, "blend": 0.1}] * 5 + [{"t": 0, "queue": 1, "mode": "x", "blend": -1}] * 90_000
    text = json.dumps({"dt": 0.0333, "duration": 1, "commands": bad})
    assert len(text) > 2_700_000
    err = _bounded(text, 3.0, 300 << 20)
    assert str(err).startswith("S.json: commands[5]")


def test_messages_name_the_command_and_its_action() -> None:
    cases = {
        '{"t": 0}': "commands[0]: needs one action",
        '{"t": 0, "play": 1, "queue": 2}': "commands[0]: has 2 actions (play, queue)",
        '{"t": -1, "play": 1}': "commands[0].t: -1 is less than the minimum of 0",
        '{"t": 0, "play": 1, "colour": 2}': "commands[0]: Additional properties are not allowed",
        '7': "commands[0]: 7 is not of type 'object'",
    }
    for cmd, want in cases.items():
        with pytest.raises(ScriptError) as e:
            parse_script(f'{{"dt": 0.1, "duration": 1, "commands": [{cmd}]}}', "S.json")
        assert want in str(e.value), (cmd, str(e.value))


@pytest.mark.parametrize("depth", [40, 990, 5000])
def test_deep_nesting_is_a_script_error(depth: int) -> None:
    """~990 nested arrays made the schema check raise RecursionError (json.loads took them)."""
    text = '{"dt": 0.1, "duration": 1, "commands": ' + "[" * depth + "]" * depth + "}"
    with pytest.raises(ScriptError) as e:
        parse_script(text, "S.json")
    assert "nested" in str(e.value) and len(str(e.value)) < 200


def test_too_many_commands_are_refused() -> None:
    text = json.dumps({"dt": 0.0333, "duration": 1, "commands": [{"t": 0, "play": 1}] * (MAX_COMMANDS + 1)})
    with pytest.raises(ScriptError, match=f"S.json: commands: holds {MAX_COMMANDS + 1} items; at most {MAX_COMMANDS}"):
        parse_script(text, "S.json")


def test_tick_limit_keeps_the_output_bounded() -> None:
    """At most MAX_TICKS (100,000: ~27 MB of JSON); the old 1,000,000 printed 286 MB."""
    assert MAX_TICKS <= 100_000
    ok = parse_script(json.dumps({"dt": 0.1, "duration": (MAX_TICKS - 1) * 0.1}), "S.json")
    assert ok.num_ticks == MAX_TICKS
    with pytest.raises(ScriptError, match="at most 100000"):
        parse_script(json.dumps({"dt": 0.01, "duration": MAX_TICKS * 0.01 + 1}), "S.json")


def test_ticks_respect_the_memory_budget() -> None:
    _budget.set_budget(64 << 20)
    try:
        with pytest.raises(_budget.BudgetError) as e:
            parse_script(json.dumps({"dt": 0.01, "duration": 900}), "S.json")
    finally:
        _budget.set_budget(None)
    msg = str(e.value)
    assert "S.json" in msg and "duration" in msg and "--memory" in msg and "\n" not in msg


def test_script_file_checked_against_the_budget(tmp_path: Path) -> None:
    p = tmp_path / "big.json"
    p.write_text(json.dumps({"dt": 0.1, "duration": 1, "commands": [{"t": 0, "play": 1}] * 200_000}))
    _budget.set_budget(64 << 20)
    try:
        t0 = time.monotonic()
        with pytest.raises(_budget.BudgetError, match="big.json"):
            read_script(p)
        assert time.monotonic() - t0 < 0.5           # refused before it is read
    finally:
        _budget.set_budget(None)


def test_script_fifo_is_refused(tmp_path: Path) -> None:
    fifo = tmp_path / "s.json"
    os.mkfifo(fifo)
    with pytest.raises(ScriptError):
        read_script(fifo)
