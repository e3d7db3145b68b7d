"""Bounded fuzzing of every reader (the CI slice) and the regression corpus.

Each reader gets a slice of atheris (``fuzz/cover.py``, coverage-guided; ``SLICE`` seconds,
``METEOR_FUZZ_SECONDS`` sets it) on the real game files, from a fixed libFuzzer seed and
no working corpus, so a run is the same each time on the same code.  The property is the
one in ``fuzz/harness.py``: only FormatError escapes, at most 1 s of CPU per input,
traced peak memory within 10x the input size plus 4 MiB, accepted files write back.

Every failure the fuzzer ever found is kept under ``corpus/<target>/`` (small inputs as
bytes, large ones as a recipe of edits over a named real file) and replayed here.  Known
failures in readers owned elsewhere are listed in ``corpus/xfail.txt``; the fuzz slice
tolerates (xfails on) failures with the same signature and fails on any new one.
"""
from __future__ import annotations

import os
import zlib
from pathlib import Path
from typing import Dict

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import _need, real_file
from fuzz import harness
from fuzz.cover import run_slice

#: seconds of fuzzing a target gets in the suite (after its warm-up)
SLICE = float(os.environ.get("METEOR_FUZZ_SECONDS", "3"))
READERS = ("bnc", "skc", "amb", "pos", "gmb", "gmc", "des", "characteract", "read", "bvh", "gltf")


def _known_signatures() -> Dict[str, str]:
    """signature -> reason for every xfail'ed corpus case (recomputed, not trusted)."""
    out: Dict[str, str] = {}
    reasons = harness.xfail_reasons()
    for p in harness.corpus_cases():
        key = f"{p.parent.name}/{p.name}"
        if key not in reasons:
            continue
        try:
            target, data, ext = harness.load_case(p)
        except LookupError:
            continue
        o = harness.check(target, data, ext=ext, tmp=_tmp(), trace=True)
        if o.status == "fail":
            out[o.signature] = reasons[key]
    return out


_TMP: Dict[str, Path] = {}


def _tmp() -> Path:
    import tempfile
    if "d" not in _TMP:
        _TMP["d"] = Path(tempfile.mkdtemp(prefix="meteor-fuzz-test-"))
    return _TMP["d"]


@pytest.mark.parametrize("target", READERS)
def test_fuzz_reader(target: str) -> None:
    pytest.importorskip("atheris", reason="the fuzz slice runs on atheris (the test extra; CPython on Linux)")
    for name in harness.SEED_FILES[target][:1]:
        src = harness.SEED_SOURCE.get(name, name)   # skip (or fail under METEOR_REQUIRE_DATA=1) without the data
        _need(harness.seed_path(src)) if "/" in src else real_file(src)   # weapons/, objects/ (issue 23)
    seeds = harness.load_seeds(target)
    st = run_slice(target, SLICE, seed=zlib.crc32(target.encode()) & 0x7FFFFFFF, extra=["--fresh"])
    print(f"\n{target}: {st['inputs']} inputs, {st['accepted']} accepted, {st['rejected']} rejected, cov {st['cov']}")
    assert st["inputs"] > len(seeds) and st["cov"] > 0
    new = st["failures"]
    known = _known_signatures() if new else {}
    unknown = {sig: f for sig, f in new.items() if sig not in known}
    assert not unknown, "new fuzz failures (run python -m fuzz.cover TARGET --save to keep them):\n" + "\n".join(
        f"  {sig}: {f['detail']}"[:600] for sig, f in unknown.items())
    if new:
        pytest.xfail("known failures only: " + "; ".join(f"{s} ({known[s]})" for s in new))


def _case_params():
    reasons = harness.xfail_reasons()
    out = []
    for p in harness.corpus_cases():
        if p.name == "xfail.txt" or p.parent == harness.CORPUS:
            continue
        key = f"{p.parent.name}/{p.name}"
        marks = [pytest.mark.xfail(strict=False, reason=reasons[key])] if key in reasons else []
        out.append(pytest.param(p, id=key, marks=marks))
    return out


@pytest.mark.parametrize("case", _case_params())
def test_corpus_case(case: Path, tmp_path: Path) -> None:
    try:
        target, data, ext = harness.load_case(case)
    except LookupError as e:
        pytest.skip(str(e))
    # check() times an untraced run first, then measures memory on a traced one
    out = harness.check(target, data, ext=ext, tmp=tmp_path, trace=True)
    assert out.status != "fail", f"{case.name}: {out.kind}: {out.detail}"


def test_corpus_files_are_small_or_recipes() -> None:
    """The corpus never holds game data: bytes cases are small, large cases are recipes."""
    for p in harness.corpus_cases():
        if p.name.endswith(".recipe.json") or p.parent == harness.CORPUS:
            continue
        assert p.stat().st_size <= 4096, f"{p} is {p.stat().st_size} bytes; store a recipe instead"


# -------------------------------------------------------------------- the harness itself

def test_harness_catches_planted_failures(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The property check is not vacuous: a reader that leaks an IndexError, burns CPU or
    over-allocates is reported, and FormatError is not."""
    import time

    from meteor_anim.formats import bnc
    from meteor_anim.errors import FormatError

    def leaky(data, path=None):
        if b"\xff" in data:
            raise IndexError("planted")
        if b"slow" in data:
            t = time.process_time()
            while time.process_time() - t < harness.TIME_LIMIT * 1.2:
                pass
        if b"big" in data:
            return bytearray(harness.mem_bound(len(data)) + 1024)
        raise FormatError("planted rejection", path, line=1)

    monkeypatch.setattr(bnc, "parse", leaky)
    assert harness.check("bnc", b"ok").status == "rejected"
    o = harness.check("bnc", b"\xff")
    assert (o.status, o.kind, o.signature) == ("fail", "exception", "IndexError@test_fuzz_readers.leaky")
    assert harness.check("bnc", b"slow").kind == "slow"
    assert harness.check("bnc", b"big", trace=True, roundtrip=False).kind == "memory"
    # the dispatcher target reads through a real file
    assert harness.check("read", b"\xff", ext=".bnc", tmp=tmp_path).kind == "exception"


def test_ops_replay_exactly() -> None:
    """A mutant is fully described by its ops, so recipes replay byte for byte."""
    import random
    seed = harness.Seed("x.bnc", b"Bones: 1 Dummey: 0\nbone a {\n parent NULL\n}\n" * 3)
    rng = random.Random(5)
    for _ in range(300):
        ops, _names = harness.make_mutant(rng, seed, "bnc")
        a, _ = harness.apply_ops(seed.data, ops)
        b, _ = harness.apply_ops(seed.data, [list(o) for o in ops])
        assert a == b and len(a) <= harness.MAX_MUTANT_BYTES


def test_minimize_shrinks_to_the_trigger(monkeypatch: pytest.MonkeyPatch) -> None:
    from meteor_anim.formats import bnc
    from meteor_anim.errors import FormatError

    def picky(data, path=None):
        if b"BOOM" in data:
            raise KeyError("planted")
        raise FormatError("no", path, line=1)

    monkeypatch.setattr(bnc, "parse", picky)
    data = b"line one\n" * 50 + b"xxBOOMxx\n" + b"tail\n" * 50
    sig = harness.check("bnc", data).signature
    assert harness.minimize("bnc", data, sig, seconds=20) == b"BOOM"


_LINES = st.lists(st.sampled_from([b"bone a\n", b"{\n", b"}\n", b"children 1\n", b"\r\n", b"x", b""]), max_size=30)


@settings(max_examples=300, deadline=None)
@given(_LINES.map(b"".join), _LINES.map(b"".join))
def test_recipe_ops_rebuild_the_input(seed: bytes, data: bytes) -> None:
    """A failure kept as a recipe replays to the very input: the ops over the seed give it back."""
    ops = harness.recipe_ops(seed, data)
    assert harness.apply_ops(seed, ops)[0] == data
    assert all(op[0] == "splice" for op in ops)


def test_recipe_holds_only_the_edits() -> None:
    seed = b"".join(b"line %d\n" % i for i in range(2000))
    data = seed.replace(b"line 700\n", b"children 2147483648\n")
    ops = harness.recipe_ops(seed, data)
    assert len(ops) == 1 and bytes.fromhex(ops[0][3]) == b"children 2147483648\n"
