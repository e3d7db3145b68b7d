"""The ``.gmb`` mesh (binary, little-endian, ``GMDL V1.00`` magic): weapons and scene
objects.

Layout (read by the remake's ``GMBLoader.cs`` ``Analyse``, lines 92-177)::

    10 bytes        magic b"GMDL V1.00"
    int32 T         textures, then T x (int32 n, n bytes name)
    int32 S         shaders, then S x (int32 texture index (-1 = none), int32 n, n bytes mode
                    "NORMAL"/"COLORKEY", uint8 two-side, int32 n, n bytes blend "A B C",
                    float32 opacity)
    int32 x4        declared totals: scene objects O, dummies, vertices, faces
    O x object      int32 n, n bytes name, int32 V, int32 F,
                    V x (float32[3] position, float32[3] normal, uint8[4] RGBA, float32[2] uv)  36 bytes
                    F x (int32 shader, int32[3] corners, float32[3] face normal)             28 bytes

The file ends after the last object.  Names are kept as latin-1 text so every byte round
trips (the game's are ASCII; the remake decodes them as Big5).  Every count is checked
against the bytes left before anything is allocated; the declared dummy, vertex and face
totals are kept as written (the remake never reads them back).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import List, Tuple

import numpy as np

from ._geometry import GeoObject, Shader, check_geometry, objects_equal, shader_equal
from ._limits import MAX_ABS_FLOAT
from ..errors import FormatError, PathArg, excerpt

__all__ = ["GmbFile", "FILE_TYPE", "parse", "serialize", "MAGIC", "MAX_NAME_BYTES",
           "VERTEX_DTYPE", "FACE_DTYPE"]

MAGIC = b"GMDL V1.00"
#: A name longer than this is not a texture or object name (the game's are < 40 bytes).
MAX_NAME_BYTES = 4096

#: One vertex record, byte for byte (36 bytes).
VERTEX_DTYPE = np.dtype([("pos", "<f4", 3), ("normal", "<f4", 3), ("color", "u1", 4), ("uv", "<f4", 2)])
#: One face record, byte for byte (28 bytes).
FACE_DTYPE = np.dtype([("material", "<i4"), ("corners", "<i4", 3), ("normal", "<f4", 3)])
_I32 = struct.Struct("<i")
_F32 = struct.Struct("<f")


@dataclass(eq=False)
class GmbFile:
    """A parsed ``.gmb``: textures, shaders and mesh objects (float32, as stored)."""

    textures: List[str]
    shaders: List[Shader]
    objects: List[GeoObject]
    #: The header's totals as written: (scene objects, dummies, vertices, faces).
    declared: Tuple[int, int, int, int] = (0, 0, 0, 0)
    magic: bytes = field(default=MAGIC)

    @property
    def num_vertices(self) -> int:
        return sum(o.num_vertices for o in self.objects)

    @property
    def num_faces(self) -> int:
        return sum(o.num_faces for o in self.objects)

    @property
    def declared_dummies(self) -> int:
        return self.declared[1]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GmbFile):
            return NotImplemented
        return (self.textures == other.textures and tuple(self.declared) == tuple(other.declared)
                and len(self.shaders) == len(other.shaders) and len(self.objects) == len(other.objects)
                and all(shader_equal(a, b) for a, b in zip(self.shaders, other.shaders))
                and all(objects_equal(a, b) for a, b in zip(self.objects, other.objects)))

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def new(cls, textures: List[str], shaders: List[Shader], objects: List[GeoObject],
            dummies: int = 0) -> "GmbFile":
        """A file with consistent totals (what a writer of new models wants)."""
        objs = [_as_f32(o) for o in objects]
        return cls(list(textures), list(shaders), objs,
                   (len(objs), dummies, sum(o.num_vertices for o in objs), sum(o.num_faces for o in objs)))


FILE_TYPE = GmbFile


def _as_f32(o: GeoObject) -> GeoObject:
    if o.dtype is np.float32 and o.face_normals is not None:
        return o
    fn = o.face_normals if o.face_normals is not None else np.zeros((o.num_faces, 3))
    return GeoObject(o.name, o.positions, o.normals, o.colors, o.uvs, o.materials, o.faces, fn,
                     dtype=np.float32)


class _Reader:
    def __init__(self, data: bytes, path: PathArg) -> None:
        self.data, self.path, self.p = data, path, 0

    def fail(self, reason: str, at: int) -> FormatError:
        return FormatError(reason, self.path, offset=at)

    def need(self, n: int, what: str) -> None:
        if n < 0 or self.p + n > len(self.data):
            raise self.fail(f"{what} needs {n} bytes, {len(self.data) - self.p} left", self.p)

    def i32(self, what: str) -> int:
        self.need(4, what)
        v = _I32.unpack_from(self.data, self.p)[0]
        self.p += 4
        return v

    def count(self, what: str, each: int) -> int:
        at = self.p
        n = self.i32(what)
        left = len(self.data) - self.p
        if n < 0 or n * each > left:
            raise self.fail(f"{what} {n} cannot fit in the {left} bytes left ({each} bytes each at least)", at)
        return n

    def name(self, what: str) -> str:
        at = self.p
        n = self.i32(f"length of {what}")
        if not 0 <= n <= MAX_NAME_BYTES:
            raise self.fail(f"length of {what} {n} is outside 0..{MAX_NAME_BYTES}", at)
        self.need(n, what)
        raw = self.data[self.p:self.p + n]
        self.p += n
        return raw.decode("latin-1")


def _check_floats(arr: np.ndarray, what: str, name: str, base: int, rec: int, path: PathArg) -> None:
    bad = ~np.isfinite(arr) | (np.abs(arr) > MAX_ABS_FLOAT)
    if bad.any():
        i = int(np.argwhere(bad.reshape(len(arr), -1).any(axis=1))[0][0])
        raise FormatError(f"object {excerpt(name)}: {what} of record {i} is not a finite number "
                          f"within ±{MAX_ABS_FLOAT:g}", path, offset=base + i * rec)


def parse(data: bytes, path: PathArg = None) -> GmbFile:
    """Parse a ``.gmb``'s bytes; FormatError (file + byte offset) on anything else."""
    r = _Reader(bytes(data), path)
    r.need(len(MAGIC), "magic")
    if r.data[:len(MAGIC)] != MAGIC:
        raise r.fail(f"expected magic {MAGIC!r}, found {excerpt(r.data[:len(MAGIC)])}", 0)
    r.p = len(MAGIC)
    textures = [r.name(f"texture {i}") for i in range(r.count("texture count", 4))]
    shaders = []
    for i in range(r.count("shader count", 17)):
        tex = r.i32(f"shader {i} texture")
        mode = r.name(f"shader {i} mode")
        r.need(1, f"shader {i} two-side")
        two = r.data[r.p]
        r.p += 1
        at = r.p
        blend = r.name(f"shader {i} blend")
        if len(blend.split(" ")) != 3:
            raise r.fail(f"shader {i} blend {excerpt(blend)} is not three words", at)
        r.need(4, f"shader {i} opacity")
        op = _F32.unpack_from(r.data, r.p)[0]
        if not np.isfinite(op):
            raise r.fail(f"shader {i} opacity is not finite", r.p)
        r.p += 4
        shaders.append(Shader(tex, mode, two, blend, float(op)))
    n_obj = r.count("scene object count", 12 + 12)   # 12 more: the three totals after it
    declared = (n_obj, r.i32("dummy total"), r.i32("vertex total"), r.i32("face total"))
    objects = []
    for k in range(n_obj):
        name = r.name(f"object {k} name")
        at = r.p
        nv, nf = r.i32(f"object {k} vertex count"), r.i32(f"object {k} face count")
        left = len(r.data) - r.p
        if nv < 0 or nf < 0 or nv * VERTEX_DTYPE.itemsize + nf * FACE_DTYPE.itemsize > left:
            raise r.fail(f"object {excerpt(name)}: {nv} vertices and {nf} faces cannot fit in the "
                         f"{left} bytes left", at)
        vb = r.p
        v = np.frombuffer(r.data, VERTEX_DTYPE, nv, vb)
        fb = vb + nv * VERTEX_DTYPE.itemsize
        f = np.frombuffer(r.data, FACE_DTYPE, nf, fb)
        r.p = fb + nf * FACE_DTYPE.itemsize
        for what, arr in (("position", v["pos"]), ("normal", v["normal"]), ("uv", v["uv"])):
            _check_floats(arr, what, name, vb, VERTEX_DTYPE.itemsize, path)
        _check_floats(f["normal"], "face normal", name, fb, FACE_DTYPE.itemsize, path)
        if nf:
            c = f["corners"]
            bad = (c < 0) | (c >= nv)
            if bad.any():
                i = int(np.argwhere(bad.any(axis=1))[0][0])
                raise r.fail(f"object {excerpt(name)}: face {i} corner {c[i].tolist()} is outside its "
                             f"{nv} vertices", fb + i * FACE_DTYPE.itemsize + 4)
        objects.append(GeoObject(name, v["pos"], v["normal"], v["color"], v["uv"], f["material"],
                                 f["corners"], f["normal"], dtype=np.float32))
    if r.p != len(r.data):
        raise r.fail(f"{len(r.data) - r.p} trailing bytes after the last object", r.p)
    return GmbFile(textures, shaders, objects, declared)


def _name(s: str, what: str) -> bytes:
    try:
        b = s.encode("latin-1")
    except UnicodeEncodeError:
        raise ValueError(f"{what} {s!r} is not latin-1 text") from None
    if len(b) > MAX_NAME_BYTES:
        raise ValueError(f"{what} is {len(b)} bytes, over {MAX_NAME_BYTES}")
    return _I32.pack(len(b)) + b


def serialize(obj: GmbFile) -> bytes:
    """The bytes of ``obj``; for every game file, exactly the bytes it was read from."""
    objs = [_as_f32(o) for o in obj.objects]
    check_geometry(obj.textures, obj.shaders, objs)
    if obj.declared[0] != len(objs):
        raise ValueError(f"declared {obj.declared[0]} objects but holds {len(objs)} (the count is "
                         "how a reader finds them)")
    out = [MAGIC, _I32.pack(len(obj.textures))]
    out += [_name(t, "texture name") for t in obj.textures]
    out.append(_I32.pack(len(obj.shaders)))
    for s in obj.shaders:
        if not 0 <= s.two_side <= 255:
            raise ValueError(f"two-side {s.two_side} is not a byte")
        out += [_I32.pack(s.texture), _name(s.mode, "shader mode"), bytes([s.two_side]),
                _name(s.blend, "shader blend"), _F32.pack(s.opaque)]
    out.append(struct.pack("<4i", *obj.declared))
    for o in objs:
        v = np.zeros(o.num_vertices, VERTEX_DTYPE)
        v["pos"], v["normal"], v["color"], v["uv"] = o.positions, o.normals, o.colors, o.uvs
        f = np.zeros(o.num_faces, FACE_DTYPE)
        f["material"], f["corners"], f["normal"] = o.materials, o.faces, o.face_normals
        out += [_name(o.name, "object name"), struct.pack("<2i", o.num_vertices, o.num_faces),
                v.tobytes(), f.tobytes()]
    return b"".join(out)
