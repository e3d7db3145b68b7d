"""The ``.gmc`` mesh (text, "GModel Geometry File V1.0"): weapons and scene objects, the
same content as ``.gmb`` written as text.

Grammar (words split on blanks; ``#`` lines and blank lines anywhere; read by the
remake's ``GMCLoader.cs`` ``Load``, lines 122-281)::

    file    := "Textures" T "{" NAME-LINE* "}"
               "Shaders" S  S x ("shader" I "{" "Texture" IDX MODE  "TwoSide" N
                                 "Blend" A B C  "Opaque" F "}")
               "SceneObjects" O "DummeyObjects" D   "Vertices" V "Faces" F
               object*
    object  := "Object" NAME "{" "Vertices" v "Faces" f  v x vertex  f x face "}"
    vertex  := "v" X Y Z "n" NX NY NZ "c" R G B A ("t" | "vt") U V
    face    := "f" SHADER A B C [NX NY NZ]

Texture names are whole lines (blanks around them dropped).  The declared totals are
kept as written and not trusted: ``w10_4l.GMC`` declares 2 objects and holds 1, so the
objects are read until the file ends (the remake stops at the end of the file too).
A face without a normal is kept as a NaN row in ``face_normals`` (an object whose faces
all lack one has ``face_normals=None``).  The last object's ``}`` may be missing at the end
of the file (:attr:`GmcFile.unclosed`).  Every line is kept (:mod:`._kept`), so a
game file written back is byte-identical; a changed value rewrites only its line.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from ._geometry import GeoObject, Shader, check_geometry, objects_equal, shader_equal
from ._kept import KeptLines, LineReader, integer, num
from ._limits import MAX_ABS_FLOAT
from ..errors import FormatError, PathArg, excerpt

__all__ = ["GmcFile", "FILE_TYPE", "parse", "serialize", "DECLARED_KEYS"]

#: The header's totals, as written, under these keys.
DECLARED_KEYS = ("textures", "objects", "dummies", "vertices", "faces")


@dataclass(eq=False)
class GmcFile:
    """A parsed ``.gmc``: textures, shaders and mesh objects (float64, as written)."""

    textures: List[str]
    shaders: List[Shader]
    objects: List[GeoObject]
    #: Header totals as written (keys :data:`DECLARED_KEYS`).
    declared: Dict[str, int] = field(default_factory=dict)
    #: The uv keyword each object writes (``t`` or ``vt``; ``w7_15.GMC`` has one of each);
    #: objects beyond the list write ``vt``.
    uv_words: List[str] = field(default_factory=list)
    #: The file ends before the last object's ``}`` (``w10_4l.GMC`` does; the remake reads on
    #: to the end of the file, so the object is whole).
    unclosed: bool = False
    #: The lines as read (layout only); None for a new file.
    kept: Optional[KeptLines] = field(default=None, repr=False)

    @property
    def num_vertices(self) -> int:
        return sum(o.num_vertices for o in self.objects)

    @property
    def num_faces(self) -> int:
        return sum(o.num_faces for o in self.objects)

    @property
    def declared_dummies(self) -> int:
        return self.declared.get("dummies", 0)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GmcFile):
            return NotImplemented
        return (self.textures == other.textures and self._declared() == other._declared()
                and len(self.shaders) == len(other.shaders) and len(self.objects) == len(other.objects)
                and all(shader_equal(a, b) for a, b in zip(self.shaders, other.shaders))
                and all(objects_equal(a, b) for a, b in zip(self.objects, other.objects)))

    __hash__ = None  # type: ignore[assignment]

    def _declared(self) -> Dict[str, int]:
        d = {"textures": len(self.textures), "objects": len(self.objects), "dummies": 0,
             "vertices": self.num_vertices, "faces": self.num_faces}
        d.update(self.declared)
        return d


FILE_TYPE = GmcFile


def _expect_words(r: LineReader, key, first: str, n: int, what: str):
    line, w, text = r.take(key, what)
    if not w or w[0].lower() != first.lower() or (n and len(w) != n):
        raise FormatError(f"expected {what} ({first!r} and {n - 1} words), found {excerpt(text.strip())}",
                          r.path, line=line)
    return line, w, text


def _object(r: LineReader, k: int, unclosed_ok: bool = True) -> GeoObject:
    path = r.path
    line, w, text = _expect_words(r, ("obj", k), "Object", 0, "an Object line")
    name = text.strip().split(None, 1)[1] if len(w) > 1 else ""
    if not name:
        raise FormatError("Object without a name", path, line=line)
    r.expect(("obj{", k), "{", f"the '{{' of object {name}")
    line, w, _ = _expect_words(r, ("objn", k), "Vertices", 4, "'Vertices V Faces F'")
    nv = integer(w[1], path, line, "vertex count", 0)
    nf = integer(w[3], path, line, "face count", 0)
    if nv + nf > r.remaining():
        raise FormatError(f"object {excerpt(name)} declares {nv} vertices and {nf} faces but only "
                          f"{r.remaining()} lines are left", path, line=line)
    fast = _vertices_fast(r, k, nv)
    if fast is not None:
        vals, cols = fast
    else:
        vals, cols = _vertices_slow(r, k, nv, name)
    fast_f = _faces_fast(r, k, nf, nv)
    if fast_f is not None:
        faces, fn = fast_f
    else:
        faces, fn = _faces_slow(r, k, nf, nv, name)
    if not r.at_end() or not unclosed_ok:
        r.expect(("obj}", k), "}", f"the '}}' of object {name}")
    has = ~np.isnan(fn[:, 0])
    return GeoObject(name, vals[:, 0:3], vals[:, 3:6], cols, vals[:, 6:8], faces[:, 0], faces[:, 1:],
                     fn if has.any() else None)


_VCOLS = [1, 2, 3, 5, 6, 7, 14, 15]
#: the bulk path takes blocks whose lines are at most this long (a numpy bytes array is as
#: wide as its longest word: one 64 KB word in a block would make it ~1,000x the file)
_FAST_LINE = 512


def _vertices_fast(r: LineReader, k: int, nv: int):
    """All of an object's vertex lines at once (numpy), or None to take the line-by-line
    path, which finds and names the first bad line."""
    block = r.block(nv)
    if block is None or (block and max(map(len, block)) > _FAST_LINE):
        return None
    rows = [ln.split() for ln in block]
    if any(len(w) != 16 for w in rows):
        return None
    a = np.array(rows, dtype=bytes).reshape(nv, 16)
    if not ((a[:, 0] == b"v").all() and (a[:, 4] == b"n").all() and (a[:, 8] == b"c").all()
            and np.isin(a[:, 13], [b"t", b"vt"]).all()):
        return None
    try:
        vals = a[:, _VCOLS].astype(np.float64)
        cols = a[:, 9:13].astype(np.int64)
    except (ValueError, OverflowError):     # a word too big for int64: the line-by-line path names it
        return None
    if not (np.isfinite(vals).all() and (np.abs(vals) <= MAX_ABS_FLOAT).all()
            and ((cols >= 0) & (cols <= 255)).all()):
        return None
    r.commit(block, [("v", k, j) for j in range(nv)])
    return vals, cols.astype(np.uint8)


def _faces_fast(r: LineReader, k: int, nf: int, nv: int):
    block = r.block(nf)
    if block is None or (block and max(map(len, block)) > _FAST_LINE):
        return None
    rows = [ln.split() for ln in block]
    width = len(rows[0]) if rows else 5
    if width not in (5, 8) or any(len(w) != width for w in rows):
        return None
    a = np.array(rows, dtype=bytes).reshape(nf, width)
    if not (a[:, 0] == b"f").all():
        return None
    try:
        ints = a[:, 1:5].astype(np.int64)
        fn = a[:, 5:8].astype(np.float64) if width == 8 else np.full((nf, 3), np.nan)
    except (ValueError, OverflowError):     # a word too big for int64: the line-by-line path names it
        return None
    if nf and (ints[:, 1:].min() < 0 or ints[:, 1:].max() >= nv or np.abs(ints[:, 0]).max() >= 2 ** 31 - 1):
        return None
    if width == 8 and not (np.isfinite(fn).all() and (np.abs(fn) <= MAX_ABS_FLOAT).all()):
        return None
    r.commit(block, [("f", k, j) for j in range(nf)])
    return ints.astype(np.int32), fn


def _vertices_slow(r: LineReader, k: int, nv: int, name: str):
    path = r.path
    vals = np.empty((nv, 12), np.float64)
    cols = np.empty((nv, 4), np.uint8)
    for j in range(nv):
        line, w, text = r.take(("v", k, j), f"vertex {j} of {name}")
        if len(w) != 16 or w[0] != "v" or w[4] != "n" or w[8] != "c" or w[13] not in ("t", "vt"):
            raise FormatError(f"expected 'v X Y Z n NX NY NZ c R G B A t U V', found "
                              f"{excerpt(text.strip())}", path, line=line)
        for c, i in enumerate((1, 2, 3, 5, 6, 7, 14, 15)):
            vals[j, c] = num(w[i], path, line, f"vertex {j} of {name}")
        for c in range(4):
            cols[j, c] = integer(w[9 + c], path, line, "colour", 0, 255)
    return vals, cols


def _faces_slow(r: LineReader, k: int, nf: int, nv: int, name: str):
    path = r.path
    faces = np.empty((nf, 4), np.int32)
    fn = np.full((nf, 3), np.nan)
    for j in range(nf):
        line, w, text = r.take(("f", k, j), f"face {j} of {name}")
        if w[:1] != ["f"] or len(w) not in (5, 8):
            raise FormatError(f"expected 'f SHADER A B C [NX NY NZ]', found {excerpt(text.strip())}",
                              path, line=line)
        faces[j, 0] = integer(w[1], path, line, "shader index")
        for c in range(3):
            faces[j, 1 + c] = integer(w[2 + c], path, line, f"corner of face {j}", 0, max(nv - 1, 0))
        if nv == 0:
            raise FormatError(f"face {j} of {name} has corners but the object has no vertices", path, line=line)
        if len(w) == 8:
            fn[j] = [num(x, path, line, f"normal of face {j}") for x in w[5:8]]
    return faces, fn


def parse(data: bytes, path: PathArg = None) -> GmcFile:
    """Parse a ``.gmc``'s bytes; FormatError (file + line) on anything else."""
    r = LineReader(bytes(data), path)
    line, w, _ = _expect_words(r, "tex", "Textures", 2, "'Textures T'")
    declared = {"textures": integer(w[1], path, line, "texture count", 0)}
    r.expect("tex{", "{", "the '{' of the texture list")
    textures: List[str] = []
    while True:
        line, w, text = r.take(("tname", len(textures)), "a texture name or '}'")
        if w == ["}"]:
            r.kept.lines["tex}"] = r.kept.lines.pop(("tname", len(textures)))
            b = r.kept.before.pop(("tname", len(textures)), None)
            if b:
                r.kept.before["tex}"] = b
            break
        textures.append(text.strip(" \t"))
    line, w, _ = _expect_words(r, "sh", "Shaders", 2, "'Shaders S'")
    ns = integer(w[1], path, line, "shader count", 0)
    if ns * 7 > r.remaining():
        raise FormatError(f"{ns} shaders need {ns * 7} lines, {r.remaining()} are left", path, line=line)
    shaders = []
    for i in range(ns):
        _expect_words(r, ("shader", i), "shader", 2, f"'shader {i}'")
        r.expect(("sh{", i), "{", f"the '{{' of shader {i}")
        line, w, _ = _expect_words(r, ("tx", i), "Texture", 3, "'Texture IDX MODE'")
        tex, mode = integer(w[1], path, line, "texture index"), w[2]
        line, w, _ = _expect_words(r, ("two", i), "TwoSide", 2, "'TwoSide N'")
        two = integer(w[1], path, line, "TwoSide", 0, 255)
        _, w, _ = _expect_words(r, ("blend", i), "Blend", 4, "'Blend A B C'")
        blend = " ".join(w[1:])
        line, w, _ = _expect_words(r, ("op", i), "Opaque", 2, "'Opaque F'")
        shaders.append(Shader(tex, mode, two, blend, num(w[1], path, line, "Opaque")))
        r.expect(("sh}", i), "}", f"the '}}' of shader {i}")
    line, w, _ = _expect_words(r, "so", "SceneObjects", 4, "'SceneObjects O DummeyObjects D'")
    if w[2].lower() != "dummeyobjects":
        raise FormatError(f"expected 'DummeyObjects', found {excerpt(w[2])}", path, line=line)
    declared["objects"] = integer(w[1], path, line, "object count", 0)
    declared["dummies"] = integer(w[3], path, line, "dummy count", 0)
    line, w, _ = _expect_words(r, "vf", "Vertices", 4, "'Vertices V Faces F'")
    declared["vertices"] = integer(w[1], path, line, "vertex total", 0)
    declared["faces"] = integer(w[3], path, line, "face total", 0)
    objects: List[GeoObject] = []
    uv_words: List[str] = []
    unclosed = False
    while not r.at_end():
        if r.peek_words()[:1] != ["Object"]:
            break
        objects.append(_object(r, len(objects)))
        unclosed = ("obj}", len(objects) - 1) not in r.kept.lines
        first = r.kept.lines.get(("v", len(objects) - 1, 0))
        uv_words.append("vt" if first is None else first.split()[13].decode("latin-1"))
    r.finish()
    return GmcFile(textures, shaders, objects, declared, uv_words, unclosed, r.kept)


def _f(x: float) -> str:
    return repr(float(x))


def serialize(obj: GmcFile) -> bytes:
    """The text of ``obj``; for every game file, exactly the bytes it was read from."""
    check_geometry(obj.textures, obj.shaders, [
        GeoObject(o.name, o.positions, o.normals, o.colors, o.uvs, o.materials, o.faces, None)
        for o in obj.objects])
    for o in obj.objects:
        if o.face_normals is not None:
            fn = o.face_normals
            if not (np.isfinite(fn) | np.isnan(fn).all(axis=1, keepdims=True)).all():
                raise ValueError(f"object {o.name!r}: face normals are not finite (a NaN row = no normal)")
        for t in [o.name]:
            if not t.strip() or "\n" in t or "\r" in t:
                raise ValueError(f"object name {t!r} is empty or spans lines")
    for t in obj.textures:
        if t != t.strip(" \t") or not t or "\n" in t or "\r" in t or t == "}" or t.startswith("#"):
            raise ValueError(f"texture name {t!r} cannot be written as one line")
    if any(u not in ("t", "vt") for u in obj.uv_words):
        raise ValueError(f"uv keywords {obj.uv_words!r} are not all 't' or 'vt'")
    kept = obj.kept or KeptLines()
    d = obj._declared()
    out: List[bytes] = []
    e = kept.emit
    if obj.kept is None:
        out += [b"# GModel Geometry File V1.0", b"# written by meteor-anim"]
    e(out, "tex", f"Textures {d['textures']}")
    e(out, "tex{", "{")
    for i, t in enumerate(obj.textures):
        e(out, ("tname", i), f"  {t}")
    e(out, "tex}", "}")
    e(out, "sh", f"Shaders {len(obj.shaders)}")
    for i, s in enumerate(obj.shaders):
        e(out, ("shader", i), f"shader {i}")
        e(out, ("sh{", i), "{")
        e(out, ("tx", i), f"  Texture {s.texture} {s.mode}")
        e(out, ("two", i), f"  TwoSide {s.two_side}")
        e(out, ("blend", i), f"  Blend {s.blend}")
        e(out, ("op", i), f"  Opaque {s.opaque:.3f}" if float(f"{s.opaque:.3f}") == s.opaque
          else f"  Opaque {_f(s.opaque)}")
        e(out, ("sh}", i), "}")
    e(out, "so", f"SceneObjects {d['objects']} DummeyObjects {d['dummies']}")
    e(out, "vf", f"Vertices {d['vertices']} Faces {d['faces']}")
    for k, o in enumerate(obj.objects):
        uv = obj.uv_words[k] if k < len(obj.uv_words) else "vt"
        e(out, ("obj", k), f"Object {o.name}")
        e(out, ("obj{", k), "{")
        e(out, ("objn", k), f"  Vertices {o.num_vertices} Faces {o.num_faces}")
        P, N, C, T = o.positions.tolist(), o.normals.tolist(), o.colors.tolist(), o.uvs.tolist()
        for j in range(o.num_vertices):
            p, n, c, t = P[j], N[j], C[j], T[j]
            e(out, ("v", k, j), f"v {_f(p[0])} {_f(p[1])} {_f(p[2])} n {_f(n[0])} {_f(n[1])} {_f(n[2])} "
                                f"c {c[0]} {c[1]} {c[2]} {c[3]} {uv} {_f(t[0])} {_f(t[1])}")
        F, M = o.faces.tolist(), o.materials.tolist()
        FN = o.face_normals.tolist() if o.face_normals is not None else None
        for j in range(o.num_faces):
            fl = f"f {M[j]} {F[j][0]} {F[j][1]} {F[j][2]}"
            if FN is not None and FN[j][0] == FN[j][0]:   # not NaN
                fl += f" {_f(FN[j][0])} {_f(FN[j][1])} {_f(FN[j][2])}"
            e(out, ("f", k, j), fl)
        if not (obj.unclosed and k == len(obj.objects) - 1):
            e(out, ("obj}", k), "}")
    return kept.join(out)
