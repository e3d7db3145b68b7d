"""The property of the fuzz target of the simulate script reader (its slice: tests/fuzz/test_fuzz_targets.py; see fuzz/script.py for the property)."""
from __future__ import annotations

from fuzz import script


def test_property_is_not_vacuous() -> None:
    assert script.check_script_bytes(b'{"dt": 0.1, "duration": 0.5, "commands": [{"t": 0, "play": 140}]}').status == "ok"
    assert script.check_script_bytes(b'{"dt": 0.1}').status == "rejected"
    assert script.check_script_bytes(b"\xff\xfe").status == "rejected"
    assert script.check_script_bytes(b"[" * 100000 + b"]" * 100000).status == "rejected"
    assert script.check_script_bytes(b'{"dt": 0.1, "duration": 1, "commands": [{"t": 0, "play": 999}]}').status == "ok"
