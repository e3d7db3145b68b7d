"""Resource bounds of the readers: one test per bound.

Every hostile input here is written by hand (none comes from a game file).  Each must
raise FormatError naming the right line/offset, quickly (CPU time, so a busy machine
does not make it flaky), without allocating memory sized by an untrusted count and
without recursion a deep file could exhaust.
"""
from __future__ import annotations

import inspect
import struct
import sys
import time
import tracemalloc
from typing import Callable, Optional

import pytest

import meteor_anim
from meteor_anim.formats import _text, amb, bnc, pos, skc
from meteor_anim.errors import FormatError

# ------------------------------------------------------------------------- small valid files

BNC = (b"Bones: 1 Dummey: 1\n"
       b"bone a\n{\n  parent NULL\n  pivot 0 0 0\n  quaternion 1 0 0 0\n  children 0\n}\n"
       b"Dummey d\n{\n  parent b0\n  pivot 1 2 3\n  quaternion 1 0 0 0\n}\n")
_MAT = (b"  Material\n    Texture   NULL\n    ColorKey  0 0 0 0\n    Ambient   1 1 1\n"
        b"    Diffuse   1 1 1\n    Specular  1 1 1\n    Emissive  0 0 0\n    Opacity   1\n"
        b"    Option    NONE\n    TwoSide   FALSE\n")
SKC = (b"Static Skins: 1 Dynamic Skins: 0\nStatic Skin s\n{\n  Materials: 1\n" + _MAT +
       b"  Vertices: 3\n"
       b"  v 0 0 0 vt 0 0 Bones 1 0 1.0\n"
       b"  v 1 0 0 vt 1 0 Bones 1 0 1.0\n"
       b"  v 0 1 0 vt 0 1 Bones 2 0 0.5 1 0.5\n"
       b"  Triangles: 1\n  f 3 0 0 1 2\n}\n")
POS = (b"Pose 0 # idle\n{\n  source 1\n  Start 1\n  End 65\n"
       b"  Blend {\n    Start 1\n    End 2\n    Speed 1\n  }\n}\n"
       b"Pose 1\n{\n}\n")
TEXT = {"bnc": (bnc, BNC), "skc": (skc, SKC), "pos": (pos, POS)}
#: The constant part of the memory bound: one line may hold MAX_LINE_BYTES/2 tokens,
#: ~60 bytes each as Python strings (about 2 MB), plus interpreter noise.
MEM_CONST = 4 << 20


def amb_bytes(bones: int = 2, dummies: int = 1, frames: int = 2, fps: int = 30,
              body: Optional[bytes] = None) -> bytes:
    head = struct.pack("<5s4i", b"BANIM", bones, dummies, frames, fps)
    if body is None:
        body = bytes(amb.record_size(bones, dummies) * max(frames, 0))
    return head + body


def _line_of(data: bytes, needle: bytes) -> int:
    return data[:data.index(needle)].count(b"\n") + 1


def rejects(parse: Callable[[bytes], object], data: bytes, *, line: Optional[int] = None,
            offset: Optional[int] = None, match: Optional[str] = None, max_cpu: float = 1.0,
            max_peak: Optional[int] = None) -> FormatError:
    """``parse(data)`` raises FormatError (at ``line``/``offset``), within ``max_cpu`` CPU
    seconds (untraced run) and ``max_peak`` traced bytes (default 10x the input + MEM_CONST)."""
    t = time.process_time()
    with pytest.raises(FormatError, match=match) as ei:
        parse(data)
    cpu = time.process_time() - t
    assert cpu < max_cpu, f"{cpu:.2f} s CPU"
    if line is not None:
        assert ei.value.line == line, str(ei.value)
    if offset is not None:
        assert ei.value.offset == offset, str(ei.value)
    bound = 10 * len(data) + MEM_CONST if max_peak is None else max_peak
    tracemalloc.start()
    try:
        with pytest.raises(FormatError):
            parse(data)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= bound, f"peak {peak} bytes > {bound}"
    return ei.value


def test_small_files_are_valid() -> None:
    for mod, data in TEXT.values():
        mod.parse(data)
    amb.parse(amb_bytes())


# ------------------------------------------------------------------------- header counts

@pytest.mark.parametrize("old,new", [
    (b"Bones: 1 ", b"Bones: 999999999 "), (b"Dummey: 1", b"Dummey: 999999999"),
    (b"Bones: 1 ", b"Bones: 65536 "), (b"Dummey: 1", b"Dummey: 65536"),
    (b"Bones: 1 ", b"Bones: 99999999999999999999 "), (b"Bones: 1 ", b"Bones: -1 ")])
def test_bnc_counts_allocate_nothing(old: bytes, new: bytes) -> None:
    """The counts are limited (MAX_NODES) and compared with the blocks found; nothing is
    sized from them, so a count of a billion costs nothing."""
    rejects(bnc.parse, BNC.replace(old, new), line=1, max_peak=200_000)


@pytest.mark.parametrize("old,new,line", [
    (b"Vertices: 3", b"Vertices: 999999999", None), (b"Triangles: 1", b"Triangles: 999999999", None),
    (b"Materials: 1", b"Materials: 999999999", 4), (b"Static Skins: 1", b"Static Skins: 999999999", 1),
    (b"Dynamic Skins: 0", b"Dynamic Skins: 999999999", 1),
    (b"Vertices: 3", b"Vertices: 99999999999999999999", None),
    (b"Bones 2 0 0.5 1 0.5", b"Bones 999999999 0 0.5 1 0.5", None)])
def test_skc_counts_checked_against_the_file(old: bytes, new: bytes, line: Optional[int]) -> None:
    """``Vertices: 999999999`` must not allocate 999999999 rows: every count is checked
    against the lines left in the file before any array is made."""
    data = SKC.replace(old, new)
    rejects(skc.parse, data, line=line or _line_of(data, new), max_peak=200_000)


def test_amb_frame_count_checked_against_the_size() -> None:
    """A header promising 2**31-1 frames over a 2-frame body fails on the size check (the
    error points at the end of the data, where the promised records run out)."""
    data = amb_bytes(frames=2)[:13] + struct.pack("<i", (1 << 31) - 1) + amb_bytes()[17:]
    rejects(amb.parse, data, offset=len(data), match="header says", max_peak=100_000)


@pytest.mark.parametrize("bones,dummies,frames,fps,offset", [
    (1025, 1, 0, 30, 5), (-1, 1, 0, 30, 5), (2, 1025, 0, 30, 9), (2, -5, 0, 30, 9),
    (2, 1, -1, 30, 13), (2, 1, 0, 0, 17), (2, 1, 0, 1001, 17), (1 << 30, 1, 0, 30, 5)])
def test_amb_header_fields_limited(bones: int, dummies: int, frames: int, fps: int, offset: int) -> None:
    data = struct.pack("<5s4i", b"BANIM", bones, dummies, frames, fps)
    rejects(amb.parse, data, offset=offset, max_peak=100_000)


def test_amb_largest_record_times_huge_frames() -> None:
    """The biggest legal record (1024 bones, 1024 dummies) times 2**31-1 frames is plain
    integer arithmetic (no int32 overflow that could make the size check pass)."""
    data = struct.pack("<5s4i", b"BANIM", amb.MAX_BONES, amb.MAX_DUMMIES, (1 << 31) - 1, 30) + bytes(64)
    rejects(amb.parse, data, offset=len(data), match="header says", max_peak=200_000)


def test_amb_mmap_checks_the_header_before_mapping(tmp_path) -> None:
    p = tmp_path / "x.amb"
    p.write_bytes(amb_bytes(frames=3)[:-5])
    with pytest.raises(FormatError, match="header says"):
        amb.open_mmap(p)


@pytest.mark.parametrize("pose_id", [b"99999999999999999999", b"2147483649", b"-1", b"1e9", b"nan"])
def test_pos_huge_ids_rejected(pose_id: bytes) -> None:
    data = POS.replace(b"Pose 1", b"Pose " + pose_id)
    rejects(pos.parse, data, line=_line_of(data, pose_id), max_peak=200_000)


@pytest.mark.parametrize("pose_id", [b"2147483647", b"2000000000"])
def test_pos_large_legal_id_allocates_nothing(pose_id: bytes) -> None:
    """A large id is legal, but must not size a table by the id (it is a sparse key)."""
    data = POS.replace(b"Pose 1", b"Pose " + pose_id)
    tracemalloc.start()
    try:
        try:
            pos.parse(data)
        except FormatError:
            pass
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 200_000


@pytest.mark.parametrize("link", [b"99999999999999999999", b"2147483647"])
def test_pos_huge_link_costs_nothing(link: bytes) -> None:
    data = POS.replace(b"  End 65\n", b"  End 65\n  link " + link + b"\n", 1)
    tracemalloc.start()
    try:
        try:
            pos.parse(data)
        except FormatError as e:
            assert e.line == _line_of(data, b"link")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 200_000


def test_bnc_header_lines_limited() -> None:
    data = b"#\n" * (bnc.MAX_HEADER_LINES + 1) + BNC
    rejects(bnc.parse, data, line=bnc.MAX_HEADER_LINES + 2, match="before the counts line")


# ------------------------------------------------------------------------- numbers

BAD_FLOATS = [b"nan", b"NaN", b"inf", b"-inf", b"1e40", b"-1e40", b"1e309", b"99999999999999999999",
              b"1e", b"0x10", b"1_0"]
BAD_INTS = [b"99999999999999999999", b"4294967296", b"-2147483649", b"nan", b"1e3", b"1.5", b"inf", b"1_0"]

_FLOAT_FIELDS = [
    ("bnc", b"pivot 1 2 3"), ("bnc", b"quaternion 1 0 0 0\n}"),
    ("skc", b"v 1 0 0"), ("skc", b"vt 1 0"), ("skc", b"0 1.0\n  v 0 1"), ("skc", b"Opacity   1"),
    ("skc", b"Ambient   1 1 1"), ("pos", b"Speed 1")]
def _float_cases():
    for fmt, old in _FLOAT_FIELDS:
        for tok in BAD_FLOATS:
            yield pytest.param(fmt, old, tok, id=f"{fmt}-{old.split()[0].decode()}-{tok.decode()}")


@pytest.mark.parametrize("fmt,old,tok", list(_float_cases()))
def test_bad_floats_rejected_with_line(fmt: str, old: bytes, tok: bytes) -> None:
    """nan, inf, 1e40 (beyond MAX_ABS_FLOAT) and non-numbers in a float field."""
    mod, base = TEXT[fmt]
    num = _first_number(old)
    new = old.replace(num, tok, 1)
    data = base.replace(old, new, 1)
    assert data != base
    rejects(mod.parse, data, line=_line_of(data, new), max_peak=200_000)


@pytest.mark.parametrize("tok", BAD_INTS)
@pytest.mark.parametrize("fmt,old", [
    ("bnc", b"children 0"), ("skc", b"Bones 1 0 1.0\n  v 1"), ("skc", b"f 3 0 0 1 2"),
    ("skc", b"ColorKey  0"), ("pos", b"Start 1\n  End"), ("pos", b"source 1")])
def test_bad_integers_rejected_with_line(fmt: str, old: bytes, tok: bytes) -> None:
    """Integers beyond int32, floats and nan where an integer belongs."""
    mod, base = TEXT[fmt]
    num = _last_number(old) if fmt == "skc" and old.startswith(b"f ") else _first_number(old)
    new = _replace_last(old, num, tok) if old.startswith(b"f ") else old.replace(num, tok, 1)
    data = base.replace(old, new, 1)
    assert data != base
    rejects(mod.parse, data, line=_line_of(data, new), max_peak=200_000)


def _first_number(s: bytes) -> bytes:
    import re
    return re.search(rb"\d+(?:\.\d+)?", s).group()  # type: ignore[union-attr]


def _last_number(s: bytes) -> bytes:
    import re
    return re.findall(rb"\d+(?:\.\d+)?", s)[-1]


def _replace_last(s: bytes, old: bytes, new: bytes) -> bytes:
    i = s.rindex(old)
    return s[:i] + new + s[i + len(old):]


def test_skc_index_beyond_int32_rejected() -> None:
    data = SKC.replace(b"Bones 1 0 1.0\n  v 1", b"Bones 1 99999999999999999999 1.0\n  v 1")
    rejects(skc.parse, data, line=_line_of(data, b"99999999999999999999"), max_peak=200_000)


# ------------------------------------------------------------------------- line lengths

HUNDRED_MB = 100_000_000


@pytest.fixture(scope="module")
def huge_line() -> bytes:
    return b"x" * HUNDRED_MB


@pytest.mark.parametrize("fmt", ["bnc", "skc", "pos"])
def test_100mb_single_line_fails_fast(fmt: str, huge_line: bytes) -> None:
    """A 100 MB line fails in well under a second, copying nothing: no token list, no
    split of the file (the traced peak stays under 1 MB)."""
    mod, _ = TEXT[fmt]
    rejects(mod.parse, huge_line, max_cpu=0.5, max_peak=1 << 20)


@pytest.mark.parametrize("fmt", ["bnc", "skc"])
def test_long_line_error_names_its_line(fmt: str) -> None:
    mod, base = TEXT[fmt]
    data = base[:base.index(b"\n", 30) + 1] + b"1 " * (_text.MAX_LINE_BYTES // 2 + 1) + b"\n" + base
    rejects(mod.parse, data, line=_line_of(data, b"1 1 1"), match="bytes long")


@pytest.mark.parametrize("fmt", ["bnc", "skc", "pos"])
def test_many_lines_just_under_the_limit_are_linear(fmt: str) -> None:
    """16 lines of 65 000 bytes: the long-line check must not restart a scan at every byte
    (a naive ``[^\\n]{65537}`` regex search is quadratic here: seconds for 1 MB)."""
    mod, _ = TEXT[fmt]
    data = (b"a" * (_text.MAX_LINE_BYTES - 500) + b"\n") * 16
    rejects(mod.parse, data, max_cpu=0.5)


@pytest.mark.parametrize("fmt", ["bnc", "skc", "pos"])
def test_a_line_of_32k_tokens_is_cheap(fmt: str) -> None:
    mod, base = TEXT[fmt]
    data = base + b"1 " * (_text.MAX_LINE_BYTES // 2 - 1) + b"\n"
    rejects(mod.parse, data, line=base.count(b"\n") + 1, max_cpu=0.5)


def test_find_long_line() -> None:
    lim = 10
    assert _text.find_long_line(b"a" * 10 + b"\n" + b"b" * 10, lim) is None
    assert _text.find_long_line(b"a" * 10 + b"\r\n", lim) is None          # \r not counted
    assert _text.find_long_line(b"a" * 10 + b"\r", lim) is None
    assert _text.find_long_line(b"ab\n" + b"a" * 11, lim) == (2, 11)
    assert _text.find_long_line(b"a" * 10 + b"\r" + b"\n" * 3 + b"c" * 12 + b"\n", lim) == (4, 12)
    with pytest.raises(FormatError, match="bytes long") as ei:
        _text.check_line_length(b"\n\n" + b"z" * 11, "f.bnc", lim)
    assert (ei.value.line, ei.value.path) == (3, "f.bnc")


def test_text_file_size_limited(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_text, "MAX_TEXT_BYTES", 1000)
    with pytest.raises(FormatError, match="at most 1000"):
        _text.TextCursor(b"a b\n" * 300, "f.skc")


def test_cursor_index_is_bounded_per_line() -> None:
    """The cursor keeps 16 bytes per non-blank line, not a token list: the shortest
    possible lines (2 bytes) stay within 10x their size."""
    data = b"{\n" * 50_000
    tracemalloc.start()
    try:
        cur = _text.TextCursor(data, comment=b"#")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(cur.lines) == 50_000 and cur.lines[-1].tokens == ["{"]
    assert peak <= 10 * len(data)
    lines = cur.lines[:]          # holding every line view at once is still cheap
    assert [ln.number for ln in lines[:3]] == [1, 2, 3] and lines[-1].raw == b"{"


# ------------------------------------------------------------------------- nesting, recursion

def _shallow_stack(fn: Callable[[], object], budget: int = 150) -> None:
    """Run ``fn`` with only ``budget`` frames of recursion left: a reader that recursed
    once per nesting level would die with RecursionError."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(len(inspect.stack(0)) + budget)
    try:
        fn()
    finally:
        sys.setrecursionlimit(old)


@pytest.mark.parametrize("fmt", ["bnc", "skc", "pos"])
@pytest.mark.parametrize("unit", [b"{\n", b"{", b"Blend {\n"])
def test_deep_nesting_is_an_error_not_a_recursion(fmt: str, unit: bytes) -> None:
    mod, base = TEXT[fmt]
    n = 20_000 if b"\n" in unit else _text.MAX_LINE_BYTES // len(unit) - 1
    first = base.index(b"{")
    data = base[:first] + unit * n + base[first:]
    _shallow_stack(lambda: rejects(mod.parse, data))


@pytest.mark.parametrize("fmt", ["bnc", "skc", "pos"])
def test_deep_nesting_after_a_valid_file(fmt: str) -> None:
    mod, base = TEXT[fmt]
    data = base + b"{\n" * 20_000 + b"}\n" * 20_000
    _shallow_stack(lambda: rejects(mod.parse, data, line=base.count(b"\n") + 1))


def test_pos_depth_limit_is_reported() -> None:
    inner = b"  Blend {\n" * (pos.MAX_DEPTH + 1) + b"  }\n" * (pos.MAX_DEPTH + 1)
    data = b"Pose 0\n{\n" + inner + b"}\n"
    err = rejects(pos.parse, data)
    assert err.line is not None


# ------------------------------------------------------------------------- dispatch

def test_read_of_a_huge_single_line_file(tmp_path, huge_line: bytes) -> None:
    p = tmp_path / "big.skc"
    p.write_bytes(huge_line)
    t = time.process_time()
    with pytest.raises(FormatError) as ei:
        meteor_anim.read(p)
    assert time.process_time() - t < 1.0
    assert ei.value.path == str(p)


# ------------------------------------------------------------------------- amb values

def test_amb_parse_keeps_nan_but_check_values_names_it() -> None:
    """parse() is byte-exact (NaN payloads survive a round trip); check_values() turns the
    first non-finite or absurd float into a FormatError at its byte offset."""
    bones, dummies = 2, 2
    rs = amb.record_size(bones, dummies)
    clean = amb_bytes(bones, dummies, frames=3)
    body = bytearray(clean[amb.HEADER_SIZE:])
    for r in range(3):
        struct.pack_into("<4f", body, r * rs + 20, 1, 0, 0, 0)          # valid rotations
    good = amb.parse(clean[:amb.HEADER_SIZE] + bytes(body))
    amb.check_values(good)
    # (record, offset in record, value): root position, a bone rotation, dummy 1 position/rotation
    rot0 = 20
    dummy1 = 20 + 16 * bones + 33
    for rec_i, at, value in [(0, 8, float("nan")), (1, rot0 + 16 + 12, float("inf")),
                             (2, dummy1 + 5 + 4, 3e38), (2, dummy1 + 5 + 12 + 8, float("-inf"))]:
        b = bytearray(body)
        struct.pack_into("<f", b, rec_i * rs + at, value)
        data = clean[:amb.HEADER_SIZE] + bytes(b)
        a = amb.parse(data)                       # accepted as bytes
        assert amb.serialize(a) == data
        with pytest.raises(FormatError, match="not a finite number") as ei:
            amb.check_values(a, "x.amb")
        assert ei.value.offset == amb.HEADER_SIZE + rec_i * rs + at, str(ei.value)
        assert ei.value.path == "x.amb"


# ------------------------------------------------------------------------- line floods

@pytest.mark.parametrize("fmt", ["bnc", "skc", "pos"])
@pytest.mark.parametrize("where", ["before", "after"])
def test_a_flood_of_blank_lines_stays_within_bounds(fmt: str, where: str) -> None:
    """Blank lines (1 byte each, the worst case per byte): whatever the reader decides, it
    stays fast, and each extra blank line costs at most 10 bytes of peak memory (the
    marginal cost, measured between 30 000 and 60 000 lines, so the constant cancels)."""
    mod, base = TEXT[fmt]

    def make(n: int) -> bytes:
        return b"\n" * n + base if where == "before" else base + b"\n" * n

    def peak_of(data: bytes) -> int:
        tracemalloc.start()
        try:
            try:
                mod.parse(data)
            except FormatError:
                pass
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    big = make(300_000)
    t = time.process_time()
    try:
        mod.parse(big)
    except FormatError:
        pass
    assert time.process_time() - t < 0.5
    n = 30_000
    per_line = (peak_of(make(2 * n)) - peak_of(make(n))) / n
    assert per_line <= 10, f"{per_line:.1f} bytes of peak memory per 1-byte blank line"


# ------------------------------------------------------------------------- pos: per-item costs

def test_pos_repeated_unknown_keys_are_linear() -> None:
    """3 000 repeats of one unknown key in a pose (kept as extras, "Foo", "Foo#2", ...)
    within 0.5 s.  Found by the fuzzer: the free "#n" was searched from 2 on every repeat,
    O(n^2) (20 000 repeats took ~34 s); now ~10 ms."""
    data = POS.replace(b"  End 65\n", b"  End 65\n" + b"  Foo 1\n" * 3, 1)
    assert pos.parse(data).poses[0].extra == {"Foo": "1", "Foo#2": "1", "Foo#3": "1"}
    data = POS.replace(b"  End 65\n", b"  End 65\n" + b"  Foo 1\n" * 3000, 1)
    t = time.process_time()
    try:
        pos.parse(data)
    except FormatError:
        pass
    assert time.process_time() - t < 0.5


def test_pos_long_mixed_encoding_name_is_bounded() -> None:
    """A 6 KB pose name mixing Big5-only and GBK-only characters (forcing the per-character
    decoding) stays within 10x the file plus MEM_CONST.  Found by the fuzzer: the mixed
    decoding is O(n^2) in the name length (a 26 KB "name" from a CR-only file peaked at
    1 GB); names over 256 bytes (the game's are < 70) now skip it."""
    data = POS.replace(b"# idle", b"# " + b"\xa4\x40\x81\x40\xa1\x40" * 1000)
    tracemalloc.start()
    try:
        try:
            pos.parse(data)
        except FormatError:
            pass
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= 10 * len(data) + MEM_CONST, f"peak {peak / 1e6:.1f} MB"


def test_read_refuses_an_endless_device(tmp_path) -> None:
    """A symlink to /dev/zero named .bnc: FormatError, not a read until memory runs out
    (run in a child with a 1 GB address-space limit, so a regression fails fast)."""
    import subprocess
    if not __import__("os").path.exists("/dev/zero"):
        pytest.skip("no /dev/zero")
    link = tmp_path / "zero.bnc"
    link.symlink_to("/dev/zero")
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))\n"
            "import meteor_anim\n"
            "from meteor_anim.errors import FormatError\n"
            "try:\n    meteor_anim.read(sys.argv[1])\n"
            "except FormatError:\n    sys.exit(0)\n"
            "except BaseException as e:\n    print(type(e).__name__); sys.exit(3)\n"
            "sys.exit(4)\n")
    r = subprocess.run([sys.executable, "-c", code, str(link)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr[-300:]


@pytest.mark.parametrize("name,data", [("s.bnc", BNC), ("s.skc", SKC), ("s.pos", POS),
                                       ("s.amb", amb_bytes())])
def test_read_buffer_is_sized_by_the_file(tmp_path, name: str, data: bytes) -> None:
    p = tmp_path / name
    p.write_bytes(data)
    tracemalloc.start()
    try:
        meteor_anim.read(p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= 10 * len(data) + MEM_CONST, f"peak {peak / 1e6:.0f} MB to read {len(data)} bytes"
