"""Collision geometry in: mesh files through trimesh, or a small JSON scene of boxes and planes.

Everything here ends as one triangle soup in native space (right-handed, Z up, game units),
which :class:`~meteor_anim.motion.world.World` hands to the query library.

JSON scene schema (``docs/motion.md`` has the full page)::

    {
      "up": "z",                                   # optional: "z" (default) or "y"
      "boxes": [
        {"min": [x, y, z], "max": [x, y, z]},      # axis-aligned, or
        {"center": [x, y, z], "size": [sx, sy, sz],
         "rotation": [rx, ry, rz]}                 # degrees about X, then Y, then Z (optional)
      ],
      "planes": [
        {"point": [x, y, z], "normal": [nx, ny, nz], "size": 100000}   # a square of side size
      ]
    }

Every number must be finite, coordinates within +-1e6, sizes in [0.001, 2e6]; a scene holds at
most :data:`MAX_SHAPES` shapes.  Any other key is an error (a typo must not silently drop a
wall).  Mistakes raise :class:`FormatError` naming the file, and the line for JSON syntax or
the field (``boxes[3].size[1]``) for values.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .._budget import check as budget_check
from ..errors import FormatError, read_error
from .. import spaces

PathLike = Union[str, "os.PathLike[str]"]

#: most shapes (boxes + planes) one JSON scene may hold
MAX_SHAPES = 100_000
#: most triangles one JSON scene may make (a box is 12, a plane 2): 20,833 boxes; the
#: benchmark room has 996.  99,999 boxes (under MAX_SHAPES) took ~1.6 GB and 45 s
MAX_SCENE_TRIANGLES = 250_000
#: most triangles of a world mesh file
MAX_MESH_TRIANGLES = 2_000_000
#: largest mesh file read (bytes), and largest file a mesh may name (a .gltf buffer, an
#: .obj's mtllib or texture); a .gltf buffer is read only up to its declared byteLength
MAX_MESH_BYTES = 256 << 20
MAX_ASSET_BYTES = 256 << 20
#: memory estimates for the budget (meteor_anim._budget), measured: a World keeps ~1.1 KB a
#: triangle (two coal hierarchies and the per-triangle lists of its inner loop: 1.2M
#: triangles -> 1.3 GB); json.loads of a scene ~35x its bytes; trimesh ~20x a mesh file
WORLD_BYTES_PER_TRIANGLE = 1200
SCENE_JSON_FACTOR = 40
MESH_FILE_FACTOR = 20
#: largest JSON scene read, bytes
MAX_SCENE_BYTES = 64 << 20
#: largest |coordinate| accepted anywhere
MAX_COORD = 1e6
#: smallest box side or plane size, game units
MIN_SIZE = 1e-3
#: default side of a plane's square, game units
PLANE_SIZE = 100_000.0
#: mesh file extensions trimesh reads for us
MESH_EXTENSIONS = (".obj", ".gltf", ".glb", ".stl")
#: files that say they are Y up (glTF 2.0 is Y up by specification)
_Y_UP_BY_FORMAT = (".gltf", ".glb")

# unit box corners and its 12 triangles, outward counter-clockwise
_BOX_CORNERS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
_BOX_FACES = np.array([
    [0, 1, 3], [0, 3, 2],   # -x
    [4, 6, 7], [4, 7, 5],   # +x
    [0, 4, 5], [0, 5, 1],   # -y
    [2, 3, 7], [2, 7, 6],   # +y
    [0, 2, 6], [0, 6, 4],   # -z
    [1, 5, 7], [1, 7, 3],   # +z
], dtype=np.int64)

Triangles = Tuple[np.ndarray, np.ndarray]   # vertices (V, 3) float64, faces (F, 3) int64


def _rotation(deg: Sequence[float]) -> np.ndarray:
    """Rotation matrix for degrees about X, then Y, then Z (fixed axes)."""
    rx, ry, rz = (math.radians(float(a)) for a in deg)
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    mx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    my = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    mz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return mz @ my @ mx


def box(center: Sequence[float], size: Sequence[float], rotation: Sequence[float] = (0.0, 0.0, 0.0)) -> Triangles:
    """The 12 triangles of a box (outward facing)."""
    v = _BOX_CORNERS * np.asarray(size, dtype=np.float64)
    v = v @ _rotation(rotation).T + np.asarray(center, dtype=np.float64)
    return v, _BOX_FACES.copy()


def plane(point: Sequence[float], normal: Sequence[float], size: float = PLANE_SIZE) -> Triangles:
    """A square of side ``size`` centred on ``point``, facing ``normal`` (2 triangles)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    h = 0.5 * float(size)
    p = np.asarray(point, dtype=np.float64)
    v = np.array([p - h * a - h * b, p + h * a - h * b, p + h * a + h * b, p - h * a + h * b])
    faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    # counter-clockwise seen from the side the normal points to
    if np.dot(np.cross(v[1] - v[0], v[2] - v[0]), n) < 0:
        faces = faces[:, ::-1].copy()
    return v, faces


def concat(parts: Sequence[Triangles]) -> Triangles:
    """One soup from many (indices shifted)."""
    if not parts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    verts, faces, base = [], [], 0
    for v, f in parts:
        verts.append(v)
        faces.append(f + base)
        base += len(v)
    return np.concatenate(verts), np.concatenate(faces)


# --------------------------------------------------------------------------- JSON scene

class _Fields:
    """Checks values of one parsed scene, raising FormatError that names the field."""

    def __init__(self, path: Optional[str]) -> None:
        self.path = path

    def fail(self, field: str, msg: str) -> FormatError:
        return FormatError(f"{field}: {msg}", self.path)

    def number(self, x: Any, field: str, lo: float = -MAX_COORD, hi: float = MAX_COORD,
               lo_open: bool = False) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise self.fail(field, f"expected a number, found {type(x).__name__}")
        f = float(x)
        if not math.isfinite(f) or f > hi or f < lo or (lo_open and f <= lo):
            low = f"({lo:g}" if lo_open else f"[{lo:g}"
            raise self.fail(field, f"expected a finite number in {low}, {hi:g}], found {x!r}")
        return f

    def vec3(self, x: Any, field: str, lo: float = -MAX_COORD, hi: float = MAX_COORD,
             lo_open: bool = False) -> List[float]:
        if not isinstance(x, list) or len(x) != 3:
            raise self.fail(field, "expected a list of 3 numbers")
        return [self.number(v, f"{field}[{i}]", lo, hi, lo_open) for i, v in enumerate(x)]

    def keys(self, obj: Any, field: str, allowed: Sequence[str]) -> Dict[str, Any]:
        if not isinstance(obj, dict):
            raise self.fail(field, f"expected an object, found {type(obj).__name__}")
        for k in obj:
            if k not in allowed:
                raise self.fail(field, f"unknown key {k!r}; expected one of {', '.join(allowed)}")
        return obj


def _scene_box(c: _Fields, obj: Any, field: str) -> Triangles:
    o = c.keys(obj, field, ("min", "max", "center", "size", "rotation"))
    if "min" in o or "max" in o:
        if "center" in o or "size" in o:
            raise c.fail(field, "give either min/max or center/size, not both")
        if "min" not in o or "max" not in o:
            raise c.fail(field, "min and max go together")
        lo, hi = c.vec3(o["min"], f"{field}.min"), c.vec3(o["max"], f"{field}.max")
        for i in range(3):
            if not hi[i] - lo[i] >= MIN_SIZE:
                raise c.fail(f"{field}.max[{i}]", f"must exceed min[{i}] ({lo[i]:g}) by at least {MIN_SIZE:g}, "
                                                  f"found {hi[i]:g}")
        center = [(a + b) / 2 for a, b in zip(lo, hi)]
        size = [b - a for a, b in zip(lo, hi)]
    else:
        if "center" not in o or "size" not in o:
            raise c.fail(field, "a box needs min/max or center/size")
        center = c.vec3(o["center"], f"{field}.center")
        size = c.vec3(o["size"], f"{field}.size", MIN_SIZE, 2 * MAX_COORD)
    rot = c.vec3(o.get("rotation", [0, 0, 0]), f"{field}.rotation", -360.0, 360.0)
    return box(center, size, rot)


def _scene_plane(c: _Fields, obj: Any, field: str) -> Triangles:
    o = c.keys(obj, field, ("point", "normal", "size"))
    if "point" not in o or "normal" not in o:
        raise c.fail(field, "a plane needs point and normal")
    p = c.vec3(o["point"], f"{field}.point")
    n = c.vec3(o["normal"], f"{field}.normal", -1e3, 1e3)
    if math.sqrt(sum(v * v for v in n)) < 1e-6:
        raise c.fail(f"{field}.normal", "must not be zero")
    size = c.number(o.get("size", PLANE_SIZE), f"{field}.size", MIN_SIZE, 2 * MAX_COORD)
    return plane(p, n, size)


def parse_scene(text: Union[str, bytes], path: Optional[str] = None) -> Triangles:
    """Triangles (native space) of a JSON scene; FormatError on anything malformed."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as e:
            raise FormatError(f"not UTF-8 text (byte {e.start})", path, offset=e.start) from None
    try:
        # integers as floats: a 5,000-digit literal is then just out of range (inf), not a
        # ValueError from Python's integer-digits limit (found by fuzz/scene.py)
        doc = json.loads(text, parse_int=float)
    except json.JSONDecodeError as e:
        raise FormatError(f"invalid JSON: {e.msg} (column {e.colno})", path, line=e.lineno) from None
    except RecursionError:
        raise FormatError("invalid JSON: nested too deeply", path) from None
    c = _Fields(path)
    c.keys(doc, "scene", ("up", "boxes", "planes"))
    up = doc.get("up", "z")
    if up not in ("z", "y"):
        raise c.fail("up", f"expected \"z\" or \"y\", found {up!r}")
    parts: List[Triangles] = []
    count = triangles = 0
    for key, per in (("boxes", 12), ("planes", 2)):
        items = doc.get(key, [])
        if not isinstance(items, list):
            raise c.fail(key, f"expected a list, found {type(items).__name__}")
        count += len(items)
        triangles += per * len(items)
        if count > MAX_SHAPES:
            raise c.fail(key, f"at most {MAX_SHAPES} shapes per scene, found more")
    if triangles > MAX_SCENE_TRIANGLES:     # counted before any is made
        raise c.fail("scene", f"{len(doc.get('boxes', []))} boxes and {len(doc.get('planes', []))} planes make "
                              f"{triangles} triangles; a scene may make at most {MAX_SCENE_TRIANGLES}")
    budget_check(triangles * WORLD_BYTES_PER_TRIANGLE, f"{path or 'the scene'}: a world of {triangles} triangles",
                 f"the shapes of {path or 'the scene'}")
    for key, make in (("boxes", _scene_box), ("planes", _scene_plane)):
        parts.extend(make(c, item, f"{key}[{i}]") for i, item in enumerate(doc.get(key, [])))
    if not parts:
        raise c.fail("scene", "no boxes or planes: nothing to collide with")
    v, f = concat(parts)
    return _to_native(v, f, up)


def _to_native(v: np.ndarray, f: np.ndarray, up: str, scale: float = 1.0) -> Triangles:
    """Y-up input (x, y, z) with Y up becomes native Z up (the glTF axes, via spaces)."""
    if up == "y":
        v = spaces.convert_positions(v, "gltf", "native", scale)
        f = spaces.convert_triangles(f, "gltf", "native")
    elif scale != 1.0:
        v = v / scale
    return np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64)


def read_scene(path: PathLike) -> Triangles:
    """Triangles of the JSON scene file at ``path``."""
    from ..formats.files import read_bytes
    p = str(path)
    data = read_bytes(p, MAX_SCENE_BYTES)    # a regular file (a FIFO would block), size-bounded
    budget_check(len(data) * SCENE_JSON_FACTOR, f"{p}: a {len(data)}-byte JSON scene", f"the size of {p}")
    return parse_scene(data, p)


# --------------------------------------------------------------------------- mesh files

def read_mesh(path: PathLike, up: Optional[str] = None, scale: Optional[float] = None) -> Triangles:
    """Triangles of an OBJ / glTF / GLB / STL file, in native space.

    ``up``: ``"z"`` (native) or ``"y"``; by default glTF/GLB are Y up (their specification)
    and the rest native.  ``scale``: file units per game unit; by default glTF/GLB are in
    metres at the project's glTF scale (``spaces.DEFAULT_GLTF_SCALE``), the rest in game units.
    """
    import trimesh

    p = Path(path)
    ext = p.suffix.lower()
    if ext not in MESH_EXTENSIONS:
        raise FormatError(f"unknown world extension {p.suffix!r}; expected .json or one of "
                          f"{', '.join(MESH_EXTENSIONS + MODEL_EXTENSIONS)}", str(p))
    if up is None:
        up = "y" if ext in _Y_UP_BY_FORMAT else "z"
    if up not in ("z", "y"):
        raise ValueError(f"up must be 'z' or 'y', got {up!r}")
    if scale is None:
        scale = spaces.DEFAULT_GLTF_SCALE if ext in _Y_UP_BY_FORMAT else 1.0
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be finite and > 0, got {scale!r}")
    import io

    from ..formats.files import read_bytes
    data = read_bytes(p, MAX_MESH_BYTES)     # a regular file (a FIFO would block), size-bounded
    budget_check(len(data) * MESH_FILE_FACTOR, f"{p}: a {len(data)}-byte mesh", f"the size of {p}")
    resolver = _resolver(p, _buffer_lengths(data, ext))
    try:
        # the bytes read above, not the path: what was checked is what trimesh parses; every
        # file the mesh names (buffers, mtllib, textures) comes through the checked resolver
        loaded = trimesh.load(io.BytesIO(data), file_type=ext[1:], resolver=resolver, force="mesh",
                              process=False)
    except FormatError:
        raise
    except OSError as e:
        raise resolver.problem or read_error(str(p), e) from None
    except Exception as e:   # trimesh raises many kinds on bad files; one error family out
        if resolver.problem is not None:
            raise resolver.problem from None
        raise FormatError(f"cannot read mesh: {type(e).__name__}: {e}".splitlines()[0][:300], str(p)) from None
    if resolver.problem is not None:        # refused, though trimesh carried on without the file
        raise resolver.problem
    v = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=np.float64)
    f = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
    if v.size % 3 or (v.ndim == 2 and v.shape[1] != 3):
        raise FormatError(f"mesh vertices have shape {v.shape}, not (N, 3)", str(p))
    if f.size % 3 or (f.ndim == 2 and f.shape[1] != 3):   # e.g. an OBJ of quads trimesh kept whole
        raise FormatError(f"mesh faces have shape {f.shape}, not triangles (N, 3)", str(p))
    v, f = v.reshape(-1, 3), f.reshape(-1, 3)
    if len(f) == 0:
        raise FormatError("mesh has no triangles", str(p))
    if len(f) > MAX_MESH_TRIANGLES:
        raise FormatError(f"mesh has {len(f)} triangles; a world may have at most {MAX_MESH_TRIANGLES}", str(p))
    budget_check(len(f) * WORLD_BYTES_PER_TRIANGLE, f"{p}: a world of {len(f)} triangles", f"the mesh {p}")
    if not np.isfinite(v).all():
        raise FormatError("mesh has non-finite vertex coordinates", str(p))
    if f.min() < 0 or f.max() >= len(v):
        raise FormatError("mesh has a face index out of range", str(p))
    v, f = _to_native(v, f, up, scale)
    if np.abs(v).max() > MAX_COORD:
        raise FormatError(f"mesh coordinates beyond +-{MAX_COORD:g} game units (wrong scale?)", str(p))
    return v, f


#: the game's own model files (issue 23): a scene object's mesh, with the .des beside it
MODEL_EXTENSIONS = (".gmb", ".gmc")


def read_model_world(path: PathLike, up: Optional[str] = None, scale: Optional[float] = None) -> Triangles:
    """Triangles of a game model (``BBox01.gmb``, ``.gmc``; the ``.des`` beside it), native
    space, every part that has faces (a scene object's meshes are already where the level puts
    them relative to its origin; the remake builds them at identity, as weapons)."""
    from ..model.weapon import load_file_model
    if up not in (None, "z") or scale not in (None, 1.0):
        raise FormatError("a .gmb/.gmc world is in the game's own space and units (no --up/--scale)", str(path))
    model = load_file_model(path)
    vs, fs, n = [], [], 0
    for part in model.parts:
        if part.num_vertices and len(part.triangles):
            vs.append(part.positions.astype(np.float64))
            fs.append(part.triangles.astype(np.int64) + n)
            n += part.num_vertices
    if not fs:
        raise FormatError("model has no triangles to collide with", str(path))
    return np.concatenate(vs), np.concatenate(fs)


def _buffer_lengths(data: bytes, ext: str) -> Dict[str, int]:
    """``{uri: byteLength}`` of the external buffers a .gltf (or a .glb's JSON chunk) names;
    {} when the document cannot be read (trimesh then says what is wrong)."""
    import struct
    try:
        if ext == ".glb":
            if len(data) < 20 or data[:4] != b"glTF" or data[16:20] != b"JSON":
                return {}
            (n,) = struct.unpack_from("<I", data, 12)
            doc = json.loads(data[20:20 + n].decode("utf-8"))
        elif ext == ".gltf":
            doc = json.loads(data.decode("utf-8-sig"))
        else:
            return {}
        out: Dict[str, int] = {}
        for b in doc.get("buffers", []) if isinstance(doc, dict) else []:
            uri, n = (b.get("uri"), b.get("byteLength")) if isinstance(b, dict) else (None, None)
            if isinstance(uri, str) and not uri.startswith("data:") and isinstance(n, int) and n >= 0:
                from urllib.parse import unquote
                for key in (uri, unquote(uri)):
                    out[key] = min(out.get(key, n), n) if key in out else n
        return out
    except (ValueError, RecursionError, struct.error, UnicodeDecodeError, AttributeError):
        return {}


class _Refused(Exception):
    """Carries a FormatError through trimesh (which may wrap what its resolver raises)."""

    def __init__(self, error: FormatError) -> None:
        super().__init__(str(error))
        self.error = error


def _make_resolver_class() -> Any:
    from trimesh.resolvers import FilePathResolver

    class SafeResolver(FilePathResolver):
        """trimesh's file resolver with this project's checks: a named file must be a regular
        file (a FIFO would block the read forever), at most :data:`MAX_ASSET_BYTES`, and a
        .gltf buffer is read only up to its declared ``byteLength`` (a 36-byte buffer naming a
        1 GiB file read the whole file)."""

        def __init__(self, source: Path, lengths: Dict[str, int]) -> None:
            super().__init__(str(source))
            self.source = source
            self.lengths = lengths
            self.problem: Optional[FormatError] = None

        def get(self, name: str) -> bytes:
            from ..formats.files import open_regular
            limit = self.lengths.get(name, self.lengths.get(name.strip()))
            for candidate in (name.strip(), name.strip().lstrip("/"), os.path.split(name)[-1]):
                try:
                    path = self.absolute(candidate)
                except ValueError:
                    continue
                if not os.path.lexists(path):
                    continue
                try:
                    with open_regular(path) as f:
                        size = os.fstat(f.fileno()).st_size
                        if limit is None and size > MAX_ASSET_BYTES:
                            raise FormatError(f"names {candidate!r}, {size} bytes; a file a world names may have "
                                              f"at most {MAX_ASSET_BYTES}", str(self.source))
                        want = size if limit is None else min(size, limit)
                        budget_check(want * 2, f"{self.source}: {candidate!r} ({want} bytes)",
                                     f"the files {self.source} names")
                        return bytes(f.read(want))
                except FormatError as e:
                    self.problem = self.problem or e
                    raise _Refused(e) from None
                except OSError as e:
                    self.problem = self.problem or read_error(str(path), e)
                    raise _Refused(self.problem) from None
            return super().get(name)      # not found: trimesh's own error

    return SafeResolver


_RESOLVER: List[Any] = []


def _resolver(source: Path, lengths: Dict[str, int]) -> Any:
    """A checked resolver for the files ``source`` names (the class is made on first use:
    trimesh is imported only to read a mesh).  Its ``problem`` is the first refusal, kept
    because trimesh swallows some resolver errors (an .obj's mtllib) and loads on."""
    if not _RESOLVER:
        _RESOLVER.append(_make_resolver_class())
    return _RESOLVER[0](source, lengths)


def read_world_file(path: PathLike, up: Optional[str] = None, scale: Optional[float] = None) -> Triangles:
    """JSON scene, mesh file or game model (``.gmb``/``.gmc``), by extension."""
    if Path(path).suffix.lower() in MODEL_EXTENSIONS:
        return read_model_world(path, up, scale)
    if Path(path).suffix.lower() == ".json":
        if scale is not None:
            raise ValueError("scale applies to mesh files, not to JSON scenes (they are in game units)")
        v, f = read_scene(path)
        if up == "y":   # the file's own "up" key is the way; --up y on top of it would flip twice
            raise FormatError("a JSON scene declares its axes with its own \"up\" key, not with up=y", str(path))
        return v, f
    return read_mesh(path, up, scale)


# --------------------------------------------------------------------------- a sample room

def closed_room(size: float = 600.0, height: float = 200.0, crates: int = 77, seed: int = 0,
                wall: float = 20.0) -> Dict[str, Any]:
    """A JSON scene: a closed box room (floor, ceiling, four walls, each ``wall`` thick) with
    ``crates`` boxes of random size, height and yaw on the floor (12 triangles each; the
    default makes 996 triangles, the benchmark's room).  Deterministic for a seed."""
    rng = np.random.default_rng(seed)
    h, t = size / 2.0, wall
    boxes: List[Dict[str, Any]] = [
        {"min": [-h - t, -h - t, -t], "max": [h + t, h + t, 0.0]},              # floor
        {"min": [-h - t, -h - t, height], "max": [h + t, h + t, height + t]},   # ceiling
        {"min": [-h - t, -h - t, 0.0], "max": [-h, h + t, height]},
        {"min": [h, -h - t, 0.0], "max": [h + t, h + t, height]},
        {"min": [-h, -h - t, 0.0], "max": [h, -h, height]},
        {"min": [-h, h, 0.0], "max": [h, h + t, height]},
    ]
    for _ in range(crates):
        sx, sy = rng.uniform(8, 40, 2)
        sz = float(rng.choice([4.0, 6.0, 10.0, 30.0, 60.0]))
        cx, cy = rng.uniform(-h * 0.9, h * 0.9, 2)
        boxes.append({"center": [float(cx), float(cy), sz / 2], "size": [float(sx), float(sy), sz],
                      "rotation": [0.0, 0.0, float(rng.uniform(0, 90))]})
    return {"boxes": boxes}
