"""What a fuzzing run checks, and what it keeps: the property, the mutators, the corpus.

atheris (coverage-guided libFuzzer, see :mod:`fuzz.cover`) drives the inputs; this module
says what every input must do, how the project's own mutators edit one (libFuzzer's are
blind to the formats; these know counts, nesting, long lines, keywords), and how a failure
is kept as a regression case under ``tests/fuzz/corpus/``.

Seeds are the real game files (read from METEOR_DATA at run time, never stored).  A
mutation is a short list of *ops*, each a small JSON-able edit (replace a byte range, copy
a range of the same buffer elsewhere, insert a repeated pattern, change line endings), so
a crash on a 700 KB game file can be kept as a few hundred bytes of recipe instead of a
copy of the file (:func:`recipe_ops` writes any input as ops over its seed).

The property every input must keep (:func:`check`):

* the reader returns, or raises :class:`~meteor_anim.errors.FormatError`; any
  other exception (IndexError, struct.error, UnicodeDecodeError, MemoryError,
  RecursionError, ...) is a failure;
* it uses at most :data:`TIME_LIMIT` seconds of CPU (CPU rather than wall time so a busy
  machine does not make the property flaky; a CPU-time alarm interrupts endless loops);
* its traced peak allocation (tracemalloc) is at most ``MEM_FACTOR * size + MEM_CONST``;
* a file it accepts can be written back, and the written bytes read again.
"""
from __future__ import annotations

import hashlib
import importlib
import json
import math
import os
import random
import re
import signal
import struct
import tempfile
import threading
import time
import traceback
import tracemalloc
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from meteor_anim.errors import FormatError

#: CPU seconds one input may take.
TIME_LIMIT = 1.0
#: CPU seconds after which a run is interrupted (it has failed TIME_LIMIT long before;
#: a CPU timer, not a wall clock, so a loaded machine cannot fake a hang).
HANG_SECONDS = 3.0
#: Peak traced memory may be MEM_FACTOR x the input size plus MEM_CONST bytes (one line
#: may hold MAX_LINE_BYTES/2 tokens, ~60 bytes each as Python strings: about 2 MB).
MEM_FACTOR = 10
MEM_CONST = 4 << 20
#: Mutants larger than this are cut back (keeps the loop fast; limits are tested elsewhere).
MAX_MUTANT_BYTES = 2 << 20
#: Accepted inputs below this size are always written back and re-read; bigger ones
#: (a whole .pos takes ~0.1 s to write) one time in four.
ROUNDTRIP_ALWAYS_BYTES = 64 << 10

TARGETS = ("bnc", "skc", "amb", "pos", "gmb", "gmc", "des", "characteract", "read", "bvh", "gltf")
EXT = {"bnc": ".bnc", "skc": ".skc", "amb": ".amb", "pos": ".pos", "bvh": ".bvh", "gltf": ".glb",
       "gmb": ".gmb", "gmc": ".gmc", "des": ".des", "characteract": ""}
SEED_FILES: Dict[str, Tuple[str, ...]] = {
    "bnc": ("P0.bnc", "P1.bnc"),
    "skc": ("p0_300.skc", "p1_300.skc", "p0_800.skc", "p1_800.skc", "p0.skc", "p1.skc"),
    "amb": ("p0.amb", "p1.amb"),
    "pos": ("P0.pos", "P1.pos"),
    "characteract": ("characteract",),
}
#: weapon and object files (issue 23) live beside characters/: a name with a folder is
#: relative to the data folder itself (see seed_path)
SEED_FILES.update({
    "gmb": ("weapons/W10_0l.gmb", "weapons/w2_0.gmb", "objects/BBox01.gmb"),
    "gmc": ("weapons/w7_15.GMC", "weapons/w10_4l.GMC", "weapons/W0_10.GMC"),
    "des": ("weapons/w7_15.des", "objects/Desk02.des"),
})
SEED_FILES["read"] = tuple(n for t in ("bnc", "skc", "amb", "pos") for n in SEED_FILES[t])
#: the importers' readers (meteor_anim.inputs) are seeded with files the project's own
#: exporters make at run time from the real characters (two short poses, no mesh): name ->
#: character number.  SEED_SOURCE names the real file each one needs.
GENERATED: Dict[str, int] = {"p0.bvh": 0, "p1.bvh": 1, "p0_anim.glb": 0, "p1_anim.gltf": 1}
SEED_FILES["bvh"] = ("p0.bvh", "p1.bvh")
SEED_FILES["gltf"] = ("p0_anim.glb", "p1_anim.gltf")
SEED_SOURCE: Dict[str, str] = {name: f"P{n}.bnc" for name, n in GENERATED.items()}
#: targets without a writer: an accepted input is not written back
NO_WRITER = {"bvh", "gltf"}

ROOT = Path(__file__).resolve().parents[1]
#: regression inputs the test suite replays (tests/fuzz/test_fuzz_readers.py)
CORPUS = ROOT / "tests" / "fuzz" / "corpus"
XFAIL_FILE = CORPUS / "xfail.txt"

Op = list  # ["splice", a, b, hex] | ["copy", sa, sb, da, db] | ["repeat", at, hex, n]
#          | ["window", a, b] | ["eol", "crlf"|"lf"|"cr"] | ["ext", ".pos"]


def data_dir() -> Path:
    """The meteor-data folder, found as tests/conftest.py finds it (METEOR_DATA, else
    ../shared/meteor-data beside the checkout)."""
    return Path(os.environ.get("METEOR_DATA", ROOT / ".." / "shared" / "meteor-data")).resolve()


# ------------------------------------------------------------------------------ seeds

@dataclass
class Seed:
    name: str
    data: bytes

    @property
    def ext(self) -> str:
        return Path(self.name).suffix.lower()

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.data).hexdigest()


def seed_path(name: str, base: Optional[Path] = None) -> Path:
    """Where a seed file is: under characters/, or under the data folder when the name has a folder."""
    base = base or data_dir()
    return base / name if "/" in name else base / "characters" / name


def load_seeds(target: str, folder: Optional[Path] = None) -> List[Seed]:
    """The real files a target mutates (missing ones are skipped)."""
    base = folder or data_dir()
    folder = base / "characters"
    out = []
    for name in SEED_FILES[target]:
        if name in GENERATED:
            if (folder / SEED_SOURCE[name]).is_file():
                out.append(Seed(name, _generated(name, base)))
            continue
        p = seed_path(name, base)
        if p.is_file():
            out.append(Seed(name, p.read_bytes()))
    return out


_GENERATED_CACHE: Dict[Tuple[str, str], bytes] = {}


def _generated(name: str, folder: Path) -> bytes:
    """A BVH or glTF seed exported from real character ``GENERATED[name]`` (its two
    shortest playable poses, without the mesh): the same bytes every run for the same code."""
    key = (name, str(folder))
    hit = _GENERATED_CACHE.get(key)
    if hit is not None:
        return hit
    from meteor_anim.model.character import load_character
    from meteor_anim.outputs import prepare_clips
    ch = load_character(folder, GENERATED[name], with_mesh=False)
    shortest = sorted(ch.playable_poses(), key=lambda p: (p.end - p.start, p.id))[:2]   # small seeds: more mutants
    clips = prepare_clips(ch, sorted(shortest, key=lambda p: p.id))
    if name.endswith(".bvh"):
        from meteor_anim.outputs.bvh import build_bvh
        data = build_bvh(ch, clips, scale=0.05).text
    else:
        from meteor_anim.outputs.gltf import build_gltf, gltf_bytes
        build = build_gltf(ch, clips, scale=0.05)
        table = build.gltf.extras["meteor_anim"]           # shared by the root and the scene
        table["poses"] = [e for e in table["poses"] if e["animation"] is not None]   # not all 574
        data = gltf_bytes(build, binary=name.endswith(".glb"))
    _GENERATED_CACHE[key] = data
    return data


# ------------------------------------------------------------------------------ ops

def apply_ops(data: bytes, ops: Sequence[Op]) -> Tuple[bytes, Optional[str]]:
    """Apply ops in order; returns the mutant and the path suffix an ``ext`` op asked for."""
    buf = bytes(data)
    ext = None
    for op in ops:
        kind = op[0]
        n = len(buf)
        if kind == "splice":
            a, b = _clamp(op[1], n), _clamp(op[2], n)
            buf = buf[:a] + bytes.fromhex(op[3]) + buf[max(a, b):]
        elif kind == "copy":
            sa, sb = _clamp(op[1], n), _clamp(op[2], n)
            da, db = _clamp(op[3], n), _clamp(op[4], n)
            buf = buf[:da] + buf[sa:max(sa, sb)] + buf[max(da, db):]
        elif kind == "repeat":
            a = _clamp(op[1], n)
            buf = buf[:a] + bytes.fromhex(op[2]) * int(op[3]) + buf[a:]
        elif kind == "window":
            buf = buf[_clamp(op[1], n):_clamp(op[2], n)]
        elif kind == "eol":
            lf = buf.replace(b"\r\n", b"\n")
            buf = {"lf": lf, "crlf": lf.replace(b"\n", b"\r\n"), "cr": lf.replace(b"\n", b"\r")}[op[1]]
        elif kind == "ext":
            ext = op[1]
        else:
            raise ValueError(f"unknown op {kind!r}")
        if len(buf) > MAX_MUTANT_BYTES:
            buf = buf[:MAX_MUTANT_BYTES]
    return buf, ext


def _clamp(v: int, n: int) -> int:
    return max(0, min(int(v), n))


# ------------------------------------------------------------------------------ mutators

_NUM = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_WORD = re.compile(rb"[A-Za-z_][A-Za-z_0-9:]*")
SPECIAL_NUMBERS = (b"nan", b"NaN", b"inf", b"-inf", b"1e40", b"-1e40", b"1e308", b"1e309",
                   b"99999999999999999999", b"-99999999999999999999", b"-1", b"0", b"-0", b"1",
                   b"2147483647", b"2147483648", b"-2147483649", b"4294967296", b"999999999",
                   b"0x10", b"1_000", b"1e", b".", b"-", b"1.5", b"3.4e38", b"1e-400", b"00",
                   b"\xd9\xa3", b"\xef\xbc\x91")
HUGE_COUNTS = (b"999999999", b"2147483647", b"2147483648", b"99999999999999999999", b"-1", b"0",
               b"65536", b"65537", b"1000000", b"nan", b"1e9")
INSERTS = (b"{", b"}", b"{}", b"#", b"\r", b"\n", b"\r\n", b"\x00", b"\xff", b"\xa0", b"\x85",
           b"\x0b", b"\x0c", b"\x1c", b'"', b'""', b",", b":", b" ", b"\t", b"=", b"\\", b"-",
           b"NULL", b"b99", b"d99", b"b-1", b"Pose 0\n{\n}\n", b"Pose 99999999999\n{\n",
           b"\xe5\x88\x80", b"\xb4\xe1")
_COUNT_WORDS = {
    "bnc": (b"Bones:", b"Dummey:", b"children", b"b", b"d"),
    "skc": (b"Static Skins:", b"Dynamic Skins:", b"Materials:", b"Vertices:", b"Triangles:",
            b"Bones", b"Material", b"f", b"ColorKey", b"Opacity"),
    "pos": (b"Pose", b"source", b"Start", b"End", b"LoopStart", b"LoopEnd", b"link", b"Speed",
            b"EffectID", b"TargetPose", b"Color", b"Time"),
    "bvh": (b"Frames:", b"CHANNELS", b"OFFSET", b"Time:"),
    "gltf": (b'"count":', b'"byteOffset":', b'"byteLength":', b'"node":', b'"sampler":', b'"input":',
             b'"output":', b'"bufferView":', b'"byteStride":', b'"componentType":', b'"children":[', b'"buffer":'),
}
_KEYWORDS = {
    "bnc": (b"bone", b"Dummey", b"Dummy", b"parent", b"pivot", b"quaternion", b"children", b"NULL",
            b"Bones:", b"Dummey:", b"{", b"}"),
    "skc": (b"Static", b"Dynamic", b"Skin", b"Skins:", b"Materials:", b"Material", b"Texture",
            b"ColorKey", b"Ambient", b"Diffuse", b"Specular", b"Emissive", b"Opacity", b"Option",
            b"TwoSide", b"TRUE", b"FALSE", b"Vertices:", b"Triangles:", b"v", b"vt", b"Bones", b"f",
            b"{", b"}"),
    "pos": (b"Pose", b"source", b"Start", b"End", b"LoopStart", b"LoopEnd", b"EffectType",
            b"EffectID", b"link", b"Blend", b"Action", b"Attack", b"Drag", b"NextPose", b"bone",
            b"=", b"Speed", b"AttackType", b"CheckFriend", b"DefenseValue", b"DefenseMove",
            b"TargetValue", b"TargetMove", b"TargetPose", b"TargetPoseFront", b"TargetPoseBack",
            b"Time", b"Color", b"{", b"}", b'"a"', b'"b",'),
    "bvh": (b"HIERARCHY", b"ROOT", b"JOINT", b"End", b"Site", b"OFFSET", b"CHANNELS", b"MOTION", b"Frames:",
            b"Frame", b"Time:", b"Xposition", b"Yrotation", b"Zrotation", b"{", b"}", b"0", b"6", b"3"),
    "gltf": (b'"LINEAR"', b'"STEP"', b'"CUBICSPLINE"', b'"rotation"', b'"translation"', b'"scale"',
             b'"weights"', b'"SCALAR"', b'"VEC3"', b'"VEC4"', b'"MAT4"', b"null", b"[]", b"{}", b'"matrix"',
             b'"children"', b'"uri"', b'"data:,"', b"5126", b"5120", b"true", b"-1"),
}
NEST_COUNTS = (63, 64, 65, 200, 1000, 20000)
try:
    from meteor_anim.formats._text import MAX_LINE_BYTES
except ImportError:  # pragma: no cover
    MAX_LINE_BYTES = 1 << 16
LONG_LINE_SIZES = (MAX_LINE_BYTES - 2, MAX_LINE_BYTES, MAX_LINE_BYTES + 1, 1 << 20)


def _hex(b: bytes) -> str:
    return b.hex()


def _line_at(d: bytes, p: int) -> Tuple[int, int]:
    """(start, end incl. newline) of the line holding offset p."""
    a = d.rfind(b"\n", 0, p) + 1
    b = d.find(b"\n", p)
    return a, (len(d) if b < 0 else b + 1)


def m_flip(rng: random.Random, d: bytes, t: str) -> Op:
    if not d:
        return ["splice", 0, 0, _hex(bytes([rng.randrange(256)]))]
    p = rng.randrange(len(d))
    v = rng.randrange(256) if rng.random() < 0.5 else d[p] ^ (1 << rng.randrange(8))
    return ["splice", p, p + 1, _hex(bytes([v]))]


def m_truncate(rng: random.Random, d: bytes, t: str) -> Op:
    p = rng.randrange(len(d) + 1) if rng.random() < 0.7 else max(0, len(d) - rng.randrange(64))
    return ["splice", p, len(d), ""]


def m_insert(rng: random.Random, d: bytes, t: str) -> Op:
    p = rng.randrange(len(d) + 1)
    if rng.random() < 0.8:
        s = rng.choice(INSERTS)
    else:
        s = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
    return ["splice", p, p, _hex(s)]


def m_delete(rng: random.Random, d: bytes, t: str) -> Op:
    p = rng.randrange(len(d) + 1)
    return ["splice", p, p + rng.choice((1, 2, 4, 16, 64, 512)), ""]


def m_dup_line(rng: random.Random, d: bytes, t: str) -> Op:
    a, b = _line_at(d, rng.randrange(len(d) + 1))
    dst, _ = _line_at(d, rng.randrange(len(d) + 1)) if rng.random() < 0.5 else (b, b)
    return ["copy", a, b, dst, dst]


def m_del_line(rng: random.Random, d: bytes, t: str) -> Op:
    a, b = _line_at(d, rng.randrange(len(d) + 1))
    if rng.random() < 0.3:  # several lines
        for _ in range(rng.randint(1, 20)):
            _, b = _line_at(d, min(b, len(d)))
    return ["splice", a, b, ""]


def m_copy_block(rng: random.Random, d: bytes, t: str) -> Op:
    a = rng.randrange(len(d) + 1)
    b = a + rng.choice((8, 64, 700, 4096))
    dst = rng.randrange(len(d) + 1)
    return ["copy", a, b, dst, dst]


def m_number(rng: random.Random, d: bytes, t: str) -> Op:
    m = _NUM.search(d, rng.randrange(len(d) + 1)) or _NUM.search(d)
    if not m:
        return m_flip(rng, d, t)
    return ["splice", m.start(), m.end(), _hex(rng.choice(SPECIAL_NUMBERS))]


def m_count(rng: random.Random, d: bytes, t: str) -> Op:
    words = _COUNT_WORDS.get(t) or _COUNT_WORDS[rng.choice(("bnc", "skc", "pos"))]
    w = rng.choice(words)
    start = rng.randrange(len(d) + 1) if rng.random() < 0.5 else 0
    i = d.find(w, start)
    if i < 0:
        i = d.find(w)
    if i < 0:
        return m_number(rng, d, t)
    m = _NUM.search(d, i + len(w))
    if not m:
        return m_number(rng, d, t)
    return ["splice", m.start(), m.end(), _hex(rng.choice(HUGE_COUNTS))]


def m_nest(rng: random.Random, d: bytes, t: str) -> Op:
    a, _ = _line_at(d, rng.randrange(len(d) + 1))
    unit = rng.choice((b"{", b"{\n", b"{ ", b"}\n", b"Blend {\n", b"x {\n", b"{}"))
    n = rng.choice(NEST_COUNTS)
    if len(unit) * n > MAX_LINE_BYTES and b"\n" not in unit:
        n = MAX_LINE_BYTES // len(unit) - 1
    return ["repeat", a, _hex(unit), n]


def m_long_line(rng: random.Random, d: bytes, t: str) -> Op:
    a, _ = _line_at(d, rng.randrange(len(d) + 1))
    unit = rng.choice((b"x", b"1 ", b" ", b"\t", b"{", b'"', b"#", b"1", b"\r", b"a,"))
    n = max(1, rng.choice(LONG_LINE_SIZES) // len(unit))
    return ["repeat", a, _hex(unit), n]


def m_many_lines(rng: random.Random, d: bytes, t: str) -> Op:
    """Many short lines: blank ones, comments, or a repeated line (fast-path stress)."""
    a, b = _line_at(d, rng.randrange(len(d) + 1))
    unit = rng.choice((b"\n", b" \n", b"#\n", b"\r\n", d[a:b][:120] or b"\n"))
    return ["repeat", a, _hex(unit), rng.choice((1000, 10000))]


def m_word(rng: random.Random, d: bytes, t: str) -> Op:
    m = _WORD.search(d, rng.randrange(len(d) + 1)) or _WORD.search(d)
    if not m:
        return m_insert(rng, d, t)
    w = m.group()
    r = rng.random()
    if r < 0.25:
        new = w.swapcase() if rng.random() < 0.5 else w.upper()
    elif r < 0.35:
        new = b""
    else:
        new = rng.choice(_KEYWORDS.get(t) or _KEYWORDS[rng.choice(("bnc", "skc", "pos"))])
    return ["splice", m.start(), m.end(), _hex(new)]


def m_eol(rng: random.Random, d: bytes, t: str) -> Op:
    return ["eol", rng.choice(("crlf", "lf", "cr"))]


# binary (.amb) ----------------------------------------------------------------------
SPECIAL_INTS = (0, -1, 1, 2, 29, 30, 31, 36, 1023, 1024, 1025, 1000, 1001, 650, 651, 65535,
                1 << 20, (1 << 31) - 1, -(1 << 31), 0x7FFFFFF0)
SPECIAL_FLOATS = (math.nan, math.inf, -math.inf, 1e38, -1e38, 3.4028234e38, 1e-45, 0.0, -0.0)


def b_header(rng: random.Random, d: bytes, t: str) -> Op:
    off = rng.choice((5, 9, 13, 17))
    v = rng.choice(SPECIAL_INTS) if rng.random() < 0.8 else rng.randrange(-(1 << 31), 1 << 31)
    return ["splice", off, off + 4, _hex(struct.pack("<i", v))]


def b_magic(rng: random.Random, d: bytes, t: str) -> Op:
    return ["splice", 0, 5, _hex(rng.choice((b"BANIM"[:4] + b"X", b"banim", b"\0" * 5, b"BNC\0\0",
                                             b"BANI", b"BANIMX")))]


def b_value(rng: random.Random, d: bytes, t: str) -> Op:
    if len(d) < 26:
        return m_flip(rng, d, t)
    off = 21 + 4 * rng.randrange((len(d) - 21) // 4)
    if rng.random() < 0.6:
        raw = struct.pack("<f", rng.choice(SPECIAL_FLOATS))
    else:
        raw = struct.pack("<i", rng.choice(SPECIAL_INTS))
    return ["splice", off, off + 4, _hex(raw)]


def b_resize(rng: random.Random, d: bytes, t: str) -> Op:
    """Cut or grow the body near a record boundary (698 bytes in the game's files)."""
    rs = 698
    k = rng.randrange(max(1, (len(d) - 21) // rs) + 2)
    end = 21 + k * rs + rng.choice((-1, 0, 0, 1, 33, -33))
    if end <= len(d):
        return ["splice", max(0, end), len(d), ""]
    return ["repeat", len(d), "00", end - len(d)]


TEXT_MUTATORS: Tuple[Tuple[Callable, float], ...] = (
    (m_flip, 3), (m_truncate, 1), (m_insert, 3), (m_delete, 2), (m_dup_line, 2), (m_del_line, 2),
    (m_copy_block, 1), (m_number, 4), (m_count, 3), (m_nest, 1), (m_long_line, 0.5),
    (m_many_lines, 0.5), (m_word, 3), (m_eol, 0.3),
)
BINARY_MUTATORS: Tuple[Tuple[Callable, float], ...] = (
    (b_header, 4), (b_magic, 0.5), (b_value, 2), (b_resize, 2), (m_flip, 2), (m_truncate, 1),
    (m_insert, 1), (m_delete, 1), (m_copy_block, 0.5),
)
#: Mutators whose inputs are always measured with tracemalloc (the resource-heavy ones).
HEAVY = {"m_nest", "m_long_line", "m_many_lines", "b_header", "b_resize"}


def make_mutant(rng: random.Random, seed: Seed, target: str) -> Tuple[List[Op], List[str]]:
    """A random op list for one mutant of ``seed`` and the names of the mutators used."""
    ops: List[Op] = []
    names: List[str] = []
    data = seed.data
    binary = seed.ext == ".amb"
    if seed.ext == ".pos" and rng.random() < 0.8:
        # a window of whole poses: a smaller, still valid seed, so more mutants per second
        starts = [m.start() for m in re.finditer(rb"(?m)^Pose ", data)]
        if len(starts) > 40:
            i = rng.randrange(len(starts) - 30)
            j = min(len(starts) - 1, i + rng.randint(1, 30))
            ops.append(["window", starts[i], starts[j]])
            data = data[starts[i]:starts[j]]
    table = BINARY_MUTATORS if binary else TEXT_MUTATORS
    funcs, weights = zip(*table)
    n = 1
    while n < 6 and rng.random() < 0.45:
        n += 1
    for _ in range(n):
        f = rng.choices(funcs, weights)[0]
        op = f(rng, data, seed.ext.lstrip(".") if target == "read" else target)
        ops.append(op)
        names.append(f.__name__)
        data, _ = apply_ops(data, [op])
    if target == "read" and rng.random() < 0.2:
        ops.append(["ext", rng.choice((".bnc", ".skc", ".amb", ".pos", ".BNC", ".Pos", ".txt", ""))])
        names.append("ext")
    return ops, names


#: dialects whose files are binary (the .amb mutators: header fields, records, resizing)
BINARY_DIALECTS = ("amb", "gmb")


def mutate(rng: random.Random, data: bytes, dialect: str, max_size: int) -> bytes:
    """One mutant of ``data`` by the project's mutators for ``dialect`` (a format name:
    its keywords and count fields), at most ``max_size`` bytes: atheris's custom mutator."""
    ext = "." + dialect
    ops, _names = make_mutant(rng, Seed("input" + ext, data), dialect)
    out, _ = apply_ops(data, ops)
    return out[:max_size]


# ------------------------------------------------------------------------------ checking

class Hang(BaseException):
    """Raised by the alarm inside a reader that runs past HANG_SECONDS of CPU (BaseException,
    so a reader's ``except Exception`` cannot swallow it)."""


@dataclass
class Outcome:
    status: str                   # "ok" | "rejected" | "fail"
    kind: str = ""                # for "fail": exception | slow | memory | hang | roundtrip
    signature: str = ""
    detail: str = ""
    cpu: float = 0.0
    peak: Optional[int] = None


def _reader(target: str, ext: Optional[str], tmp: Optional[Path]) -> Callable[[bytes], object]:
    if target == "read":
        import meteor_anim
        if tmp is None:
            raise ValueError("the read target needs a temporary folder")

        def run(data: bytes, _ext=ext) -> object:
            p = tmp / ("input" + (_ext if _ext is not None else ".bnc"))
            p.write_bytes(data)
            return meteor_anim.read(p)
        return run
    if target == "bvh":
        return _read_bvh
    if target == "gltf":
        return _read_gltf
    mod = importlib.import_module(f"meteor_anim.formats.{target}")
    return lambda data: mod.parse(data, f"fuzz{EXT[target]}")


def _read_bvh(data: bytes) -> object:
    """The importer's BVH reader, and the local transforms of the first frames (the import
    bounds frames x joints itself before it asks for all of them)."""
    from meteor_anim.inputs import bvh
    b = bvh.parse(data, "fuzz.bvh")
    b.local_transforms(0, 8)
    return b


def _read_gltf(data: bytes) -> object:
    """The importer's glTF reader and sampler (five times across each of the first
    animations), and the check of each one's pose-table entry (the export's extras)."""
    import numpy as np
    from meteor_anim.inputs import gltf, table
    s = gltf.parse(data, "fuzz.glb")
    for a in s.animations[:4]:
        gltf.sample_locals(s, a, np.linspace(a.start, a.end, 5).tolist())
        entry = a.extras.get(gltf.MARKER)
        if isinstance(entry, dict):
            version = table.table_version(s.marker(), "fuzz.glb", "extras")
            table.read_entry(entry, version=version, fps=30.0, path="fuzz.glb", where="entry", pose_ids=None)
    return s


def _signature(e: BaseException) -> str:
    frames = traceback.extract_tb(e.__traceback__)
    ours = [f for f in frames if "meteor_anim" in f.filename] or frames
    where = f"{Path(ours[-1].filename).stem}.{ours[-1].name}" if ours else "?"
    return f"{type(e).__name__}@{where}"


class _Alarm:
    """CPU-time guard against endless loops (SIGPROF; main thread only, else a no-op)."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.active = threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer")

    def __enter__(self):
        if self.active:
            def handler(signum, frame):
                raise Hang(f"interrupted after {self.seconds:g} s of CPU")
            self.old = signal.signal(signal.SIGPROF, handler)
            signal.setitimer(signal.ITIMER_PROF, self.seconds)
        return self

    def __exit__(self, *exc):
        if self.active:
            signal.setitimer(signal.ITIMER_PROF, 0)
            signal.signal(signal.SIGPROF, self.old)
        return False


def mem_bound(size: int) -> int:
    return MEM_FACTOR * size + MEM_CONST


def _run(read: Callable[[bytes], object], data: bytes, trace: bool,
         rejected: Tuple[type, ...] = (FormatError,), hang: float = HANG_SECONDS):
    """One call: (status, result, exception, cpu seconds, traced peak or None)."""
    if trace:
        tracemalloc.start()
    t0 = time.process_time()
    result = exc = None
    try:
        with _Alarm(hang):
            result = read(data)
        status = "ok"
    except rejected:
        status = "rejected"
    except Hang as e:
        status, exc = "hang", e
    except Exception as e:  # the property: nothing else may escape
        status, exc = "exception", e
    finally:
        cpu = time.process_time() - t0
        peak = None
        if trace:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
    return status, result, exc, cpu, peak


def judge(label: str, read: Callable[[bytes], object], data: bytes, *, trace: bool = False,
          rejected: Tuple[type, ...] = (FormatError,), time_limit: float = TIME_LIMIT,
          mem_limit: Optional[Callable[[object], int]] = None) -> Tuple[Outcome, object]:
    """Run ``read(data)`` against the property every target shares: only ``rejected``
    escapes, at most ``time_limit`` s of CPU (an alarm at three times that ends a hang),
    and with ``trace`` a second, traced run whose peak stays within ``mem_limit(result)``
    (default :func:`mem_bound` of the size).  Returns the outcome and what ``read`` gave."""
    status, result, exc, cpu, _ = _run(read, data, False, rejected, max(HANG_SECONDS, 3 * time_limit))
    if status == "hang":  # far over the time limit: the same failure as "slow"
        return Outcome("fail", "slow", f"slow@{label}", f"{exc} for {len(data)} bytes", cpu), None
    if status == "exception":
        return Outcome("fail", "exception", _signature(exc),  # type: ignore[arg-type]
                       f"{type(exc).__name__}: {str(exc)[:300]}", cpu), None
    if cpu > time_limit:
        return Outcome("fail", "slow", f"slow@{label}", f"{cpu:.2f} s CPU for {len(data)} bytes", cpu), None
    peak = None
    if trace:
        result = None
        _status, result, _exc, _cpu, peak = _run(read, data, True, rejected)
        bound = mem_limit(result) if mem_limit else mem_bound(len(data))
        if peak is not None and peak > bound:
            return Outcome("fail", "memory", f"memory@{label}",
                           f"peak {peak} bytes for {len(data)} bytes (bound {bound})", cpu, peak), None
    return Outcome(status, cpu=cpu, peak=peak), result


def check(target: str, data: bytes, *, ext: Optional[str] = None, tmp: Optional[Path] = None,
          trace: bool = False, roundtrip: bool = True) -> Outcome:
    """Run one input through a reader and judge it against the property.  Time is measured
    on an untraced run; with ``trace`` a second, traced run measures the peak memory."""
    out, result = judge(target, _reader(target, ext, tmp), data, trace=trace)
    if out.status == "ok" and roundtrip and target not in NO_WRITER:
        fail = _roundtrip(target, result, ext)
        if fail:
            return Outcome("fail", "roundtrip", fail[0], fail[1], out.cpu, out.peak)
    return out


def _roundtrip(target: str, obj: object, ext: Optional[str]) -> Optional[Tuple[str, str]]:
    """A file the reader accepted must serialize, and the writer's bytes must read back."""
    name = type(obj).__module__.split(".")[2]   # meteor_anim.formats.<format>[.module]
    mod = importlib.import_module(f"meteor_anim.formats.{name}")
    try:
        out = mod.serialize(obj)
    except Exception as e:
        return f"roundtrip-write:{_signature(e)}", f"serialize failed: {type(e).__name__}: {str(e)[:200]}"
    try:
        mod.parse(out, f"roundtrip.{name}")
    except Exception as e:
        return f"roundtrip-read:{_signature(e)}", f"written bytes do not read back: {type(e).__name__}: {str(e)[:200]}"
    return None


# ------------------------------------------------------------------------------ minimizing

def minimize(target: str, data: bytes, signature: str, *, ext: Optional[str] = None,
             seconds: float = 30.0) -> bytes:
    """Shrink ``data`` while :func:`check` still fails with the same signature
    (lines first, then bytes; a time-boxed delta debugging)."""
    t_end = time.monotonic() + seconds
    with tempfile.TemporaryDirectory(prefix="meteor-min-") as td:
        tmp = Path(td)
        needs_trace = signature.startswith("memory@")

        def still(d: bytes) -> bool:
            o = check(target, d, ext=ext, tmp=tmp, trace=needs_trace)
            return o.status == "fail" and o.signature == signature

        for unit in ("line", "byte"):
            parts = data.splitlines(keepends=True) if unit == "line" else [bytes([c]) for c in data]
            if unit == "byte" and len(parts) > 4096:
                continue
            chunk = max(1, len(parts) // 2)
            while chunk >= 1 and time.monotonic() < t_end:
                i = 0
                changed = False
                while i < len(parts) and time.monotonic() < t_end:
                    trial = parts[:i] + parts[i + chunk:]
                    if trial and still(b"".join(trial)):
                        parts = trial
                        changed = True
                    else:
                        i += chunk
                if not changed:
                    chunk //= 2
            data = b"".join(parts)
    return data


# ------------------------------------------------------------------------------ corpus

#: A minimized crash input is stored as bytes only when at most this big; larger ones
#: (they still hold game data) are stored as a recipe of ops over the seed file.
MAX_STORED_BYTES = 512
#: A recipe holds at most this many new bytes (more would be a copy of game data).
MAX_RECIPE_BYTES = 4096


def _slug(sig: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", sig).strip("-")[:60]


def recipe_ops(seed: bytes, data: bytes) -> List[Op]:
    """Splice ops that turn ``seed`` into ``data`` (a line diff, applied back to front so
    every offset is the seed's): what a recipe stores instead of the input's bytes."""
    import difflib
    a = seed.splitlines(keepends=True)
    b = data.splitlines(keepends=True)
    starts = [0]
    for ln in a:
        starts.append(starts[-1] + len(ln))
    ops: List[Op] = []
    sm = difflib.SequenceMatcher(None, a, b, autojunk=False)
    for tag, i1, i2, j1, j2 in reversed(sm.get_opcodes()):
        if tag != "equal":
            ops.append(["splice", starts[i1], starts[i2], b"".join(b[j1:j2]).hex()])
    return ops


def _closest_seed(target: str, data: bytes) -> Optional[Seed]:
    """The seed sharing the longest head and tail with ``data`` (mutants keep most of theirs)."""
    def shared(s: Seed) -> int:
        n = min(len(s.data), len(data))
        head = next((i for i in range(n) if s.data[i] != data[i]), n)
        tail = next((i for i in range(n - head) if s.data[-1 - i] != data[-1 - i]), n - head)
        return head + tail
    pool = load_seeds(target) if target in SEED_FILES else []
    return max(pool, key=shared, default=None)


def save_case(target: str, data: bytes, outcome: Outcome, *, ext: Optional[str] = None,
              minimize_seconds: float = 30.0, folder: Path = CORPUS) -> Optional[Path]:
    """Keep a failure of a reader target as a regression case: minimized bytes if small,
    else a recipe over the closest seed.  None when neither is possible without storing
    game bytes (more than :data:`MAX_RECIPE_BYTES` of new material)."""
    small = data
    if outcome.kind in ("exception", "roundtrip", "memory"):
        small = minimize(target, data, outcome.signature, ext=ext, seconds=minimize_seconds)
    out_dir = folder / target
    h = hashlib.sha256(small).hexdigest()[:10]
    base = f"{_slug(outcome.signature)}-{h}"
    if len(small) <= MAX_STORED_BYTES and outcome.kind != "slow":
        out_dir.mkdir(parents=True, exist_ok=True)
        suffix = ext if (target == "read" and ext) else EXT.get(target, ".bin")
        p = out_dir / (base + (suffix or ".bin"))
        p.write_bytes(small)
        return p
    seed = _closest_seed(target, data)
    if seed is None:
        return None
    ops = recipe_ops(seed.data, data)
    if ext is not None and target == "read" and ext != seed.ext:
        ops.append(["ext", ext])
    if sum(len(o[3]) // 2 for o in ops if o[0] == "splice") > MAX_RECIPE_BYTES:
        return None
    recipe = {"target": target, "seed": seed.name, "seed_sha256": seed.sha256, "ops": ops,
              "kind": outcome.kind, "signature": outcome.signature, "detail": outcome.detail,
              "found": time.strftime("%Y-%m-%d")}
    out_dir.mkdir(parents=True, exist_ok=True)
    p = out_dir / (base + ".recipe.json")
    p.write_text(json.dumps(recipe, indent=1) + "\n")
    return p


def corpus_cases(folder: Path = CORPUS) -> List[Path]:
    return sorted(p for p in folder.glob("*/*") if p.is_file() and not p.name.startswith("."))


def xfail_reasons(folder: Path = CORPUS) -> Dict[str, str]:
    """``corpus/xfail.txt``: ``<target>/<file name>  reason`` per line (known, unfixed bugs)."""
    out: Dict[str, str] = {}
    f = folder / "xfail.txt"
    if f.exists():
        for line in f.read_text().splitlines():
            line = line.strip()
            if line and not line.startswith("#"):
                name, _, reason = line.partition(" ")
                out[name] = reason.strip()
    return out


def load_case(p: Path) -> Tuple[str, bytes, Optional[str]]:
    """(target, input bytes, path suffix) of a corpus file; recipes are rebuilt from the seed.
    Raises LookupError when a recipe's seed file is absent or differs."""
    target = p.parent.name
    if p.name.endswith(".recipe.json"):
        r = json.loads(p.read_text())
        seeds = {s.name: s for s in load_seeds(r["target"])}
        seed = seeds.get(r["seed"])
        if seed is None:
            raise LookupError(f"seed file {r['seed']} not found under METEOR_DATA")
        if seed.sha256 != r["seed_sha256"]:
            raise LookupError(f"seed file {r['seed']} differs from the one the recipe was made on")
        data, ext = apply_ops(seed.data, r["ops"])
        if target == "read" and ext is None:
            ext = seed.ext
        return target, data, ext
    ext = p.suffix if target == "read" else None
    return target, p.read_bytes(), ext
