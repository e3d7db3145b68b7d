"""The numpy line index and number reader of ``_text`` (issue 16) against what they
replaced: the per-line regex loop of the previous TextCursor (run from its revision in a
child process, tests/formats/_baseline.py) and Python's own ``float``/``int``."""
from __future__ import annotations

import re
from typing import Optional

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from meteor_anim.formats import _text
from meteor_anim.errors import FormatError
from tests.conftest import real_file

from tests.formats._baseline import previous_outcome

_PREVIOUS_INDEX = """
from meteor_anim.formats import _text
def call(data, comment):
    ln = _text.TextCursor(data, comment=comment).lines
    return tuple(ln._no), tuple(ln._a), tuple(ln._b), tuple(ln._c)
"""

_BYTES = st.binary(max_size=80) | st.lists(
    st.sampled_from([b" ", b"\t", b"\r", b"\n", b"\r\n", b"\x0b", b"\x0c", b"\x1c", b"\x85", b"\xa0",
                     b"#", b"a", b"v 1.5", b"{"]), max_size=40).map(b"".join)


def _index(cur) -> tuple:
    ln = cur.lines
    return tuple(ln._no), tuple(ln._a), tuple(ln._b), tuple(ln._c)


def _same_index(data: bytes, comment: Optional[bytes]) -> None:
    assert ("ok", _index(_text.TextCursor(data, comment=comment))) == \
           previous_outcome(_PREVIOUS_INDEX, data, comment)


@pytest.mark.parametrize("name", ["P0.bnc", "P1.bnc", "p0.skc", "p1_300.skc", "P0.pos"])
def test_real_files_index_as_before(name: str) -> None:
    data = real_file(name).read_bytes()
    for d in (data, data.replace(b"\n", b"\r\n")):
        _same_index(d, b"#")
        _same_index(d, None)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_BYTES, st.sampled_from([b"#", None, b"a", b"//"]), st.sampled_from([1, 3, 16, 1 << 18]),
       st.sampled_from([0, 1, 12]))
def test_random_bytes_index_as_before(data: bytes, comment: Optional[bytes], chunk: int, steps: int) -> None:
    """Any bytes, any chunking (including chunks of one line and the dense-line loop) and
    indentation searched either way: the same four arrays as the regex loop."""
    old = (_text._INDEX_CHUNK, _text._INDENT_STEPS)
    _text._INDEX_CHUNK, _text._INDENT_STEPS = chunk, steps
    try:
        _same_index(data, comment)
    finally:
        _text._INDEX_CHUNK, _text._INDENT_STEPS = old


def _error(fn) -> Optional[tuple]:
    try:
        fn()
    except FormatError as e:
        return str(e), getattr(e, "line", None)
    return None


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from([b"a", b"\r", b"\n", b"\r\n", b" ", b"#"]), max_size=30).map(b"".join),
       st.integers(0, 6), st.sampled_from([2, 3, 64]))
def test_long_lines_named_as_before(data: bytes, limit: int, chunk: int) -> None:
    old = _text._INDEX_CHUNK
    _text._INDEX_CHUNK = chunk
    try:
        assert _error(lambda: _text._index_lines(data, 35, "f", limit)) == \
               _error(lambda: _text.check_line_length(data, "f", limit))
    finally:
        _text._INDEX_CHUNK = old


def _reference(tok: bytes) -> Optional[float]:
    if re.fullmatch(rb"[+-]?(\d+\.?\d*|\.\d+)", tok) and sum(c in b"0123456789" for c in tok) <= 15:
        return float(tok)
    return None


_TOKEN = (st.binary(min_size=1, max_size=20).map(lambda b: bytes(b"0123456789.+-"[c % 13] for c in b))
          | st.floats(-1e9, 1e9, allow_nan=False).map(lambda x: repr(x).encode())
          | st.tuples(st.integers(-10 ** 16, 10 ** 16), st.integers(0, 9)).map(
              lambda t: f"{t[0] / 10 ** t[1]:.{t[1]}f}".encode())
          | st.integers(-10 ** 17, 10 ** 17).map(lambda i: str(i).encode()))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(_TOKEN, st.sampled_from([b" ", b"\t", b"\r\n", b"   "])), min_size=1, max_size=40),
       st.sampled_from([b"", b" ", b"\n"]))
def test_decimal_tokens_are_float_exactly(items, lead: bytes) -> None:
    """Every token of the accepted form reads as exactly ``float(token)`` (sign of zero
    included) with its digit count after the point; every other token is refused."""
    buf = lead + b"".join(t + sep for t, sep in items)
    a = np.frombuffer(buf, dtype=np.uint8)
    st_, en = _text.tokens(a)
    toks = [t for t, _ in items if t.strip()]
    assert [buf[s:e] for s, e in zip(st_.tolist(), en.tolist())] == toks
    val, ok, frac = _text.decimal_tokens(a, st_, en)
    for t, v, o, f in zip(toks, val.tolist(), ok.tolist(), frac.tolist()):
        ref = _reference(t)
        assert o == (ref is not None), t
        if o:
            assert repr(v) == repr(ref), t
            assert f == (len(t) - t.index(b".") - 1 if b"." in t else -1), t
