"""Bounded fuzzing of the simulate script reader (see fuzz/script.py for the property)."""
from __future__ import annotations

import os

from fuzz import script

SECONDS = float(os.environ.get("METEOR_FUZZ_SECONDS", "10")) / 2


def test_fuzz_script_reader() -> None:
    st = script.fuzz_script(SECONDS, rng_seed=13)
    assert st.mutants > len(script.seeds())
    assert st.accepted and st.rejected          # the mutators reach both sides
    assert not st.failures, "\n".join(f"{k}: {v}" for k, v in st.failures.items())


def test_property_is_not_vacuous() -> None:
    assert script.check_script_bytes(b'{"dt": 0.1, "duration": 0.5, "commands": [{"t": 0, "play": 140}]}').status == "ok"
    assert script.check_script_bytes(b'{"dt": 0.1}').status == "rejected"
    assert script.check_script_bytes(b"\xff\xfe").status == "rejected"
    assert script.check_script_bytes(b"[" * 100000 + b"]" * 100000).status == "rejected"
    assert script.check_script_bytes(b'{"dt": 0.1, "duration": 1, "commands": [{"t": 0, "play": 999}]}').status == "ok"
