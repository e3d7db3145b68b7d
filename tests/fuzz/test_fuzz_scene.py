"""The property of the fuzz target of the JSON scene reader (its slice: tests/fuzz/test_fuzz_targets.py; see fuzz/scene.py for the property)."""
from __future__ import annotations

from fuzz import scene


def test_property_is_not_vacuous() -> None:
    assert scene.check_scene(b'{"boxes": [{"min": [0,0,0], "max": [1,1,1]}]}').status == "ok"
    assert scene.check_scene(b'{"boxes": 7}').status == "rejected"
    assert scene.check_scene(b"\xff\xfe").status == "rejected"
    deep = b"[" * 100000 + b"]" * 100000
    assert scene.check_scene(deep).status == "rejected"
