"""The typed objects the two weapon/scene-object mesh formats share (``.gmb`` binary,
``.gmc`` text): a texture list, a shader table and mesh objects.

Both files describe the same thing (the GModel exporter wrote either), so one set of
types serves both; each format module keeps only what its bytes need beyond these
(declared totals as written, and for ``.gmc`` the text's own layout).  Values stay as
written: native space (right-handed, Z up), corners in file order, colours as bytes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

__all__ = ["Shader", "GeoObject", "objects_equal", "shader_equal", "check_geometry"]


@dataclass(eq=False)
class Shader:
    """One entry of the shader table: which texture (index into the texture list, -1 =
    none), how it is keyed (``NORMAL`` or ``COLORKEY``), two-sidedness, the blend line
    (three words, e.g. ``DISABLE 1 0``) and opacity."""

    texture: int = 0
    mode: str = "NORMAL"
    two_side: int = 0
    blend: str = "DISABLE 1 0"
    opaque: float = 1.0


def shader_equal(a: Shader, b: Shader) -> bool:
    return (a.texture == b.texture and a.mode == b.mode and a.two_side == b.two_side
            and a.blend == b.blend and np.float64(a.opaque).tobytes() == np.float64(b.opaque).tobytes())


@dataclass(eq=False)
class GeoObject:
    """One mesh object: V vertices (position, normal, RGBA colour, uv) and F triangles
    (a shader index per face, three corners, optionally a face normal)."""

    name: str
    positions: np.ndarray                      #: (V, 3) float
    normals: np.ndarray                        #: (V, 3) float
    colors: np.ndarray                         #: (V, 4) uint8 RGBA
    uvs: np.ndarray                            #: (V, 2) float, as written (no V flip)
    materials: np.ndarray                      #: (F,) int32 shader index per face (-1 = none)
    faces: np.ndarray                          #: (F, 3) int32 corner indices, file order
    #: (F, 3) float face normals, or None when the object's faces have none (.gmc may omit them).
    face_normals: Optional[np.ndarray] = None
    dtype: type = field(default=np.float64, repr=False)

    def __post_init__(self) -> None:
        f = self.dtype
        self.positions = np.asarray(self.positions, dtype=f).reshape(-1, 3)
        v = len(self.positions)
        self.normals = np.asarray(self.normals, dtype=f).reshape(v, 3)
        self.colors = np.asarray(self.colors, dtype=np.uint8).reshape(v, 4)
        self.uvs = np.asarray(self.uvs, dtype=f).reshape(v, 2)
        self.faces = np.asarray(self.faces, dtype=np.int32).reshape(-1, 3)
        self.materials = np.asarray(self.materials, dtype=np.int32).reshape(len(self.faces))
        if self.face_normals is not None:
            self.face_normals = np.asarray(self.face_normals, dtype=f).reshape(len(self.faces), 3)

    @property
    def num_vertices(self) -> int:
        return len(self.positions)

    @property
    def num_faces(self) -> int:
        return len(self.faces)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def objects_equal(a: GeoObject, b: GeoObject) -> bool:
    """Bitwise equality of two objects (-0.0 and 0.0 differ: both round trip)."""
    fa, fb = _normals(a), _normals(b)
    if (fa is None) != (fb is None):
        return False
    return (a.name == b.name and _same(a.positions, b.positions) and _same(a.normals, b.normals)
            and _same(a.colors, b.colors) and _same(a.uvs, b.uvs) and _same(a.materials, b.materials)
            and _same(a.faces, b.faces)
            and (fa is None or _same(fa, fb)))  # type: ignore[arg-type]


def _normals(o: GeoObject) -> Optional[np.ndarray]:
    """Face normals, None when no face has one (no faces, or all rows NaN: .gmc's "none")."""
    fn = o.face_normals
    if fn is None or not len(fn) or np.isnan(fn).all():
        return None
    return fn


def check_geometry(textures: List[str], shaders: List[Shader], objects: List[GeoObject]) -> None:
    """What a writer refuses (ValueError): corners outside their object's vertices and
    values that are not finite, so a file written is a file the readers accept."""
    for s in shaders:
        if len(s.blend.split(" ")) != 3:
            raise ValueError(f"shader blend {s.blend!r} is not three words")
    for o in objects:
        if o.num_faces and (int(o.faces.min()) < 0 or int(o.faces.max()) >= o.num_vertices):
            raise ValueError(f"object {o.name!r}: a corner is outside its {o.num_vertices} vertices")
        for what, arr in (("positions", o.positions), ("normals", o.normals), ("uvs", o.uvs),
                          ("face normals", o.face_normals)):
            if arr is not None and arr.size and not np.isfinite(arr).all():
                raise ValueError(f"object {o.name!r}: {what} are not all finite")
