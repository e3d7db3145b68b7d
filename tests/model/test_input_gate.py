"""The input gate table (model/input_gate.py) read as MeteorController.AcceptInput (MC 257-325)
and NetUpdate's stun check (MC 1932) order their tests."""
from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from meteor_anim.model import input_gate as G


def test_the_ids_answer_in_the_controllers_order() -> None:
    ids = np.array([218, 225, 40, 88, 112, 113, 90, 111, 114, 121, 0, 213, 5, 402, 151, 160, 144, 150, 176, 179,
                    24, 36, 295, 89, 122, 217, 226])
    none = G.gate_kind(ids, np.zeros(ids.size, bool))
    want = dict(zip(ids.tolist(), [G.REFUSE] * 4 + [G.ACCEPT] * 2 + [G.REFUSE] * 4 + [G.ACCEPT] * 10
                    + [G.REFUSE] * 2 + [G.ACCEPT] * 5))
    assert dict(zip(ids.tolist(), none.tolist())) == want
    nxt = G.gate_kind(ids, np.ones(ids.size, bool))
    # with NextPose: the id rules still come first (MC 262-291), the window decides the rest,
    # weapon change 24/36 included (its refusal is reached only without NextPose, MC 320-322)
    for i, k in zip(ids.tolist(), nxt.tolist()):
        assert k == (want[i] if want[i] == G.REFUSE and i not in (24, 36) or i in
                     (112, 113, 0, 213, 5, 402, 151, 160, 144, 150, 176, 179) else G.WINDOW), i


@given(st.integers(0, 600), st.booleans(), st.integers(0, 60), st.integers(0, 60), st.integers(0, 60),
       st.floats(0, 2, allow_nan=False))
def test_gate_reasons(pose: int, has_next: bool, lo: int, hi: int, frame: int, stun: float) -> None:
    kind = G.gate_kind(np.array([pose]), np.array([has_next]))
    why = int(G.gate(kind, np.array([frame]), np.array([lo]), np.array([hi]), np.array([stun]))[0])
    if stun > 0:
        assert why == G.STUNNED                       # MC 1932 before anything else
    elif kind[0] == G.REFUSE:
        assert why == G.POSE_REFUSES
    elif kind[0] == G.WINDOW:
        assert why == (G.OK if lo < frame < hi else G.SHUT)     # strict, MC 302
    else:
        assert why == G.OK
    assert G.REASONS[why]
