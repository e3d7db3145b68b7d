"""Bounded fuzzing of the JSON scene reader (see fuzz/scene.py for the property)."""
from __future__ import annotations

import os

from fuzz import scene

SECONDS = float(os.environ.get("METEOR_FUZZ_SECONDS", "10")) / 2


def test_fuzz_scene_reader() -> None:
    st = scene.fuzz_scene(SECONDS, rng_seed=11)
    assert st.mutants > len(scene.seeds())
    assert st.accepted and st.rejected          # the mutators reach both sides
    assert not st.failures, "\n".join(f"{k}: {v}" for k, v in st.failures.items())


def test_property_is_not_vacuous() -> None:
    assert scene.check_scene(b'{"boxes": [{"min": [0,0,0], "max": [1,1,1]}]}').status == "ok"
    assert scene.check_scene(b'{"boxes": 7}').status == "rejected"
    assert scene.check_scene(b"\xff\xfe").status == "rejected"
    deep = b"[" * 100000 + b"]" * 100000
    assert scene.check_scene(deep).status == "rejected"
