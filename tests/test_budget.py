"""The one memory budget (issue 27): how it is set, how it reads an address-space limit,
and its one-line refusal."""
from __future__ import annotations

import subprocess
import sys

import pytest
from hypothesis import given, strategies as st

from meteor_anim import _budget


@pytest.mark.parametrize("text,n", [("512M", 512 << 20), ("4G", 4 << 30), ("1.5g", int(1.5 * (1 << 30))),
                                    ("2GiB", 2 << 30), ("100000000", 100_000_000), (" 64m ", 64 << 20)])
def test_sizes(text: str, n: int) -> None:
    assert _budget.parse_size(text) == n


@pytest.mark.parametrize("text", ["", "x", "-1G", "1e9", "10", "2T1", "nan", "2P"])
def test_bad_sizes(text: str) -> None:
    with pytest.raises(ValueError):
        _budget.parse_size(text)


@given(st.text(max_size=30))
def test_parse_size_raises_only_value_error(text: str) -> None:
    try:
        n = _budget.parse_size(text)
    except ValueError as e:
        assert "\n" not in str(e)
    else:
        assert _budget.MIN_BUDGET <= n <= _budget.MAX_BUDGET


def test_order_option_then_environment_then_default(monkeypatch) -> None:
    monkeypatch.delenv(_budget.ENV, raising=False)
    default = _budget.memory_budget()
    assert _budget.MIN_BUDGET <= default <= _budget.DEFAULT_BUDGET
    monkeypatch.setenv(_budget.ENV, "300M")
    assert _budget.memory_budget() == 300 << 20
    _budget.set_budget(1 << 30)
    try:
        assert _budget.memory_budget() == 1 << 30
    finally:
        _budget.set_budget(None)
    monkeypatch.setenv(_budget.ENV, "lots")
    with pytest.raises(_budget.BudgetError, match=_budget.ENV):
        _budget.memory_budget()


def test_check_is_one_line_naming_what_to_change() -> None:
    _budget.set_budget(64 << 20)
    try:
        _budget.check(64 << 20, "x", "y")          # at the budget: fine
        with pytest.raises(_budget.BudgetError) as e:
            _budget.check(100 << 20, "render 9x9", "--size")
    finally:
        _budget.set_budget(None)
    msg = str(e.value)
    assert msg.startswith("render 9x9 needs about 100.0 MiB, over the memory budget of 64.0 MiB: lower --size")
    assert "--memory" in msg and _budget.ENV in msg and "\n" not in msg


def test_an_address_space_limit_lowers_the_default() -> None:
    code = ("import resource\nfrom meteor_anim import _budget\n"
            "resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))\nprint(_budget.memory_budget())\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={k: v for k, v in __import__("os").environ.items() if k != _budget.ENV})
    assert r.returncode == 0, r.stderr
    assert _budget.MIN_BUDGET <= int(r.stdout) < int(0.8 * (3 << 30))


def test_memory_option_on_the_command_line(capsys) -> None:
    from meteor_anim.cli.main import main
    with pytest.raises(SystemExit) as e:
        main(["--memory", "12", "info", "x"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--memory" in err and "64.0 MiB..1.0 TiB" in err and err.count("\n") == 1
