"""glTF 2.0 / GLB reader for animation import: the node tree, its rest pose and the
animations' channels, sampled at any times.

The GLB container (12-byte header, JSON chunk, BIN chunk) is checked here, byte offset by
byte offset; the JSON document is read by :mod:`pygltflib` and every field the importer
uses is then checked for type and range, so a hostile file is a :class:`FormatError`,
never a stray ``KeyError``.  Buffers are the GLB's BIN chunk, ``data:`` URIs, or files
beside a ``.gltf`` (relative names only, inside its folder).

Sampling follows the spec: ``LINEAR`` (slerp on the shortest arc for rotations),
``STEP`` and ``CUBICSPLINE`` (Hermite with the stored tangents, rotations renormalised);
before the first key the first value holds, after the last the last.
"""
from __future__ import annotations

import base64
import binascii
import json
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..errors import FormatError, PathArg

__all__ = ["GltfScene", "GltfAnimation", "GltfChannel", "parse", "MAX_GLTF_BYTES", "MAX_NODES", "MAX_KEYS",
           "MARKER", "SCHEMA"]

#: Largest glTF/GLB accepted (and largest external buffer).
MAX_GLTF_BYTES = 1 << 30
MAX_NODES = 65_536
#: Most keys one animation sampler may hold.
MAX_KEYS = 10_000_000
#: the key of the project's own extras, and the schema name its exports write
MARKER = "meteor_anim"
SCHEMA = "meteor-anim pose table"

_CTYPES: Dict[int, Any] = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_PATH_WIDTH = {"translation": 3, "rotation": 4, "scale": 3}
_INTERP = ("LINEAR", "STEP", "CUBICSPLINE")


@dataclass(eq=False)
class GltfChannel:
    """One animated property of one node: key times and values (rotations ``w x y z``)."""

    node: int
    path: str                 # "translation" | "rotation" | "scale"
    interpolation: str
    times: np.ndarray         # (K,) float64
    values: np.ndarray        # (K, w) or (3K, w) for CUBICSPLINE, float64

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Values at times ``t`` (T,) -> (T, w)."""
        return _sample(self, np.asarray(t, np.float64))


@dataclass(eq=False)
class GltfAnimation:
    index: int
    name: str
    channels: List[GltfChannel]
    extras: Dict[str, Any] = field(default_factory=dict)

    @property
    def start(self) -> float:
        return min((float(c.times[0]) for c in self.channels), default=0.0)

    @property
    def end(self) -> float:
        return max((float(c.times[-1]) for c in self.channels), default=0.0)


@dataclass(eq=False)
class GltfScene:
    """Nodes (file order), their rest TRS (rotation ``w x y z``) and the animations."""

    names: List[str]
    parents: np.ndarray          # (N,) int64, -1 for a root
    translations: np.ndarray     # (N,3)
    rotations: np.ndarray        # (N,4) w x y z
    scales: np.ndarray           # (N,3)
    joints: np.ndarray           # (N,) bool: a joint of some skin
    animations: List[GltfAnimation]
    extras: Dict[str, Any] = field(default_factory=dict)   # root extras, then the scene's
    warnings: List[str] = field(default_factory=list)
    animation_names: List[str] = field(default_factory=list)   # every animation of the file

    @property
    def num_nodes(self) -> int:
        return len(self.names)

    def marker(self) -> Optional[Dict[str, Any]]:
        """The export's pose table (``extras.meteor_anim``) when the file carries one."""
        m = self.extras.get(MARKER)
        return m if isinstance(m, dict) and m.get("schema") == SCHEMA else None


# ---------------------------------------------------------------------------------------
# container and document
# ---------------------------------------------------------------------------------------
def _glb(data: bytes, path: PathArg) -> Tuple[bytes, Optional[bytes]]:
    if len(data) < 20:
        raise FormatError(f"GLB is {len(data)} bytes, shorter than its 12-byte header and a chunk header",
                          path, offset=len(data))
    _, version, length = struct.unpack_from("<4sII", data, 0)
    if version != 2:
        raise FormatError(f"GLB version {version}; only version 2 is read", path, offset=4)
    if length != len(data):
        raise FormatError(f"GLB header says {length} bytes, the file has {len(data)}", path, offset=8)
    n, kind = struct.unpack_from("<II", data, 12)
    if kind != 0x4E4F534A:
        raise FormatError(f"first GLB chunk is 0x{kind:08x}, not JSON", path, offset=16)
    if 20 + n > len(data):
        raise FormatError(f"JSON chunk of {n} bytes runs past the end of the file", path, offset=12)
    js = data[20:20 + n]
    off = 20 + n + (-n % 4 if 20 + n + (-n % 4) <= len(data) else 0)
    blob = None
    if off + 8 <= len(data):
        m, kind = struct.unpack_from("<II", data, off)
        if kind == 0x004E4942:
            if off + 8 + m > len(data):
                raise FormatError(f"BIN chunk of {m} bytes runs past the end of the file", path, offset=off)
            blob = data[off + 8:off + 8 + m]
    return js, blob


Select = Callable[[List[str]], List[int]]


def _document(js: bytes, path: PathArg, select: Optional[Select]) -> Tuple[Any, Dict[str, Any], "_Pruned"]:
    """(pygltflib document, the raw JSON, what was kept): json parses the text once, the
    document is cut down to what an import reads (nodes, skins' joints, buffers, the chosen
    animations and the accessors they use) and pygltflib builds its objects from that.  Its
    decoder costs ~0.3 ms an object, and an exported GLB holds ~70,000 (480 animations,
    the mesh, the pose table in extras); one animation of it needs a few hundred."""
    try:
        text = js.decode("utf-8")
    except UnicodeDecodeError as e:
        raise FormatError(f"JSON is not UTF-8 (byte {e.start})", path) from None
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as e:
        raise FormatError(f"JSON: {e.msg} (column {e.colno})", path, line=e.lineno) from None
    except ValueError as e:      # e.g. an integer of 5,000 digits
        raise FormatError(f"JSON: {str(e)[:120]}", path) from None
    except RecursionError:
        raise FormatError("JSON nests too deeply", path) from None
    if not isinstance(raw, dict):
        raise FormatError("JSON document is not an object", path)
    pruned = _prune(raw, select, path)
    import pygltflib
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return pygltflib.GLTF2.from_dict(pruned.doc, infer_missing=True), raw, pruned
    except RecursionError:
        raise FormatError("JSON nests too deeply", path) from None
    except Exception as e:  # pygltflib/dataclasses_json raise many types for odd documents
        raise FormatError(f"not a glTF document: {type(e).__name__}: {str(e)[:200]}", path) from None


@dataclass(eq=False)
class _Pruned:
    doc: Dict[str, Any]
    names: List[str]            # every animation's name
    chosen: List[int]           # original index of each kept animation
    accessors: List[int]        # original index of each kept accessor
    extras: List[Dict[str, Any]]  # each kept animation's extras (raw)


def _list(raw: Dict[str, Any], key: str, path: PathArg) -> List[Any]:
    v = raw.get(key)
    if v is None:
        return []
    if not isinstance(v, list):
        raise FormatError(f"{key} is not a list", path)
    return v


def _prune(raw: Dict[str, Any], select: Optional[Select], path: PathArg) -> _Pruned:
    anims = _list(raw, "animations", path)
    accs = _list(raw, "accessors", path)
    names = []
    for i, a in enumerate(anims):
        if not isinstance(a, dict):
            raise FormatError(f"animation {i} is not an object", path)
        nm = a.get("name")
        names.append(nm if isinstance(nm, str) else f"animation {i}")
    chosen = list(range(len(anims))) if select is None else list(select(names))
    keep: Dict[int, int] = {}
    kept_anims, extras = [], []
    for i in chosen:
        a = anims[i]
        samplers = a.get("samplers")
        out_s: List[Any] = []
        for s in samplers if isinstance(samplers, list) else []:
            if isinstance(s, dict):
                s = dict(s)
                for key in ("input", "output"):
                    v = s.get(key)
                    if isinstance(v, int) and not isinstance(v, bool) and 0 <= v < len(accs):
                        s[key] = keep.setdefault(v, len(keep))
                    else:
                        s[key] = -1 if v is not None else None      # reported by the checks below
            out_s.append(s)
        kept_anims.append({**{k: v for k, v in a.items() if k != "extras"}, "samplers": out_s})
        extras.append(_dict(a.get("extras")))
    order = sorted(keep, key=keep.__getitem__)
    node_keys = ("name", "children", "matrix", "translation", "rotation", "scale")
    doc: Dict[str, Any] = {k: raw[k] for k in ("asset", "buffers", "bufferViews") if k in raw}
    doc["nodes"] = [{k: v for k, v in n.items() if k in node_keys} if isinstance(n, dict) else n
                    for n in _list(raw, "nodes", path)]
    doc["skins"] = [{"joints": s.get("joints")} if isinstance(s, dict) else s for s in _list(raw, "skins", path)]
    doc["accessors"] = [accs[i] for i in order]
    doc["animations"] = kept_anims
    return _Pruned(doc, names, chosen, order, extras)


def _int(v: Any, what: str, lo: int, hi: int, path: PathArg) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise FormatError(f"{what}: expected a whole number, found {str(v)[:40]!r}", path)
    if not lo <= v <= hi:
        raise FormatError(f"{what} {v} is outside {lo}..{hi}", path)
    return v


def _floats(v: Any, n: int, what: str, path: PathArg) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise FormatError(f"{what}: expected {n} numbers, found {str(v)[:60]!r}", path)
    a = np.asarray(v, np.float64)
    if not np.all(np.abs(a) <= 1e12):
        raise FormatError(f"{what}: values must be finite, found {str(v)[:60]!r}", path)
    return a


def _dict(v: Any) -> Dict[str, Any]:
    return v if isinstance(v, dict) else {}


class _Buffers:
    def __init__(self, gltf: Any, blob: Optional[bytes], path: PathArg, base_dir: Optional[Path],
                 accessor_names: Sequence[int] = ()) -> None:
        self.gltf, self.blob, self.path, self.base_dir = gltf, blob, path, base_dir
        self.names = list(accessor_names)       # the file's index of each accessor kept
        self.cache: Dict[int, bytes] = {}
        #: accessors read once however many channels use them (a file may point 10,000
        #: channels at one accessor; each must not get its own copy)
        self.values: Dict[Any, Any] = {}

    def get(self, index: Any) -> bytes:
        bufs = self.gltf.buffers or []
        i = _int(index, "bufferView.buffer", 0, len(bufs) - 1, self.path)
        hit = self.cache.get(i)
        if hit is not None:
            return hit
        b = bufs[i]
        uri = getattr(b, "uri", None)
        if uri is None:
            if i != 0 or self.blob is None:
                raise FormatError(f"buffer {i} has no uri and the file has no BIN chunk", self.path)
            data = self.blob
        elif not isinstance(uri, str):
            raise FormatError(f"buffer {i}: uri is not a string", self.path)
        elif uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if not head.endswith(";base64"):
                raise FormatError(f"buffer {i}: only base64 data URIs are read", self.path)
            try:
                data = base64.b64decode(payload, validate=True)
            except (binascii.Error, ValueError):
                raise FormatError(f"buffer {i}: data URI is not valid base64", self.path) from None
        else:
            data = self._external(i, uri)
        length = getattr(b, "byteLength", None)
        length = _int(length, f"buffer {i} byteLength", 0, MAX_GLTF_BYTES, self.path)
        if len(data) < length:
            raise FormatError(f"buffer {i} has {len(data)} bytes, byteLength says {length}", self.path)
        self.cache[i] = data
        return data

    def _external(self, i: int, uri: str) -> bytes:
        from urllib.parse import unquote
        if self.base_dir is None:
            raise FormatError(f"buffer {i} is an external file ({uri[:60]!r}); read the .gltf from disk", self.path)
        name = unquote(uri)
        rel = Path(name)
        if ":" in name.split("/")[0] or rel.is_absolute() or ".." in rel.parts:
            raise FormatError(f"buffer {i}: only files beside the .gltf are read, not {uri[:80]!r}", self.path)
        from ..formats import read_bytes
        return read_bytes(self.base_dir / rel, MAX_GLTF_BYTES)

    def accessor(self, index: Any, what: str) -> Tuple[np.ndarray, bool]:
        """(values (count, k) as float64 before normalisation, normalized flag)."""
        accs = self.gltf.accessors or []
        if isinstance(index, int) and index == -1:
            raise FormatError(f"{what}: accessor index is not one of the file's {len(accs)}", self.path)
        i = _int(index, f"{what} accessor", 0, len(accs) - 1, self.path)
        hit = self.values.get(i)
        if hit is None:
            hit = self.values[i] = self._accessor(i, accs, what)
        return hit

    def _accessor(self, i: int, accs: List[Any], what: str) -> Tuple[np.ndarray, bool]:
        a = accs[i]
        where = f"accessor {self.names[i] if i < len(self.names) else i}"
        if getattr(a, "sparse", None) is not None:
            raise FormatError(f"{where}: sparse accessors are not read", self.path)
        ctype = getattr(a, "componentType", None)
        if not isinstance(ctype, int) or ctype not in _CTYPES:
            raise FormatError(f"{where}: componentType {str(ctype)[:20]} is not one of glTF's", self.path)
        atype = getattr(a, "type", None)
        if not isinstance(atype, str) or atype not in _NCOMP:
            raise FormatError(f"{where}: type {str(atype)[:20]!r} is not one of glTF's", self.path)
        k = _NCOMP[atype]
        count = _int(getattr(a, "count", None), f"{where} count", 1, MAX_KEYS, self.path)
        dt = np.dtype(_CTYPES[ctype]).newbyteorder("<")
        view_i = getattr(a, "bufferView", None)
        if view_i is None:
            return np.zeros((count, k)), bool(getattr(a, "normalized", False))
        views = self.gltf.bufferViews or []
        v = views[_int(view_i, f"{where} bufferView", 0, len(views) - 1, self.path)]
        data = self.get(getattr(v, "buffer", None))
        voff = _int(getattr(v, "byteOffset", None) or 0, f"bufferView {view_i} byteOffset", 0, len(data), self.path)
        vlen = _int(getattr(v, "byteLength", None), f"bufferView {view_i} byteLength", 0, len(data) - voff,
                    self.path)
        aoff = _int(getattr(a, "byteOffset", None) or 0, f"{where} byteOffset", 0, vlen, self.path)
        elem = dt.itemsize * k
        stride = getattr(v, "byteStride", None) or elem
        stride = _int(stride, f"bufferView {view_i} byteStride", elem, 252 if stride != elem else elem, self.path)
        need = aoff + stride * (count - 1) + elem
        if need > vlen:
            raise FormatError(f"{where}: {count} elements need {need} bytes, its bufferView has {vlen}", self.path)
        start = voff + aoff
        if stride == elem:
            arr = np.frombuffer(data, dtype=dt, count=count * k, offset=start).reshape(count, k)
        else:
            rows = np.frombuffer(data, dtype=np.uint8, count=stride * (count - 1) + elem, offset=start)
            idx = np.arange(count)[:, None] * stride + np.arange(elem)[None, :]
            arr = rows[idx].copy().view(dt).reshape(count, k)
        with np.errstate(invalid="ignore"):     # a signalling NaN raises the flag in the cast
            out = arr.astype(np.float64)
        if not np.all(np.isfinite(out)):
            bad = int(np.argmax(~np.isfinite(out).all(axis=1)))
            raise FormatError(f"{where} ({what}): element {bad} is not a finite number", self.path)
        return out, bool(getattr(a, "normalized", False))


def _normalized(vals: np.ndarray, ctype_max: float) -> np.ndarray:
    return np.maximum(vals / ctype_max, -1.0)


def parse(data: bytes, path: PathArg = None, base_dir: Optional[Path] = None,
          select: Optional[Select] = None) -> GltfScene:
    """Read a GLB or ``.gltf`` (by its first bytes).  ``base_dir``: where a ``.gltf``'s
    external buffers are (None: external buffers are an error).  ``select(names)`` gives
    the indices of the animations to read (default all); ``animation_names`` lists all."""
    if len(data) > MAX_GLTF_BYTES:
        raise FormatError(f"file is {len(data)} bytes; the limit for glTF is {MAX_GLTF_BYTES}", path)
    if data[:4] == b"glTF":
        js, blob = _glb(data, path)
    else:
        js, blob = (data[3:] if data[:3] == b"\xef\xbb\xbf" else data), None
    gltf, raw, pruned = _document(js, path, select)
    nodes = gltf.nodes or []
    if not isinstance(nodes, list) or not nodes:
        raise FormatError("the document has no nodes", path)
    if len(nodes) > MAX_NODES:
        raise FormatError(f"{len(nodes)} nodes; at most {MAX_NODES} are read", path)
    n = len(nodes)
    names: List[str] = []
    parents = -np.ones(n, np.int64)
    tr = np.zeros((n, 3))
    rot = np.tile(np.array([1.0, 0, 0, 0]), (n, 1))
    sc = np.ones((n, 3))
    warn: List[str] = []
    from ..runtime import quat
    for i, nd in enumerate(nodes):
        nm = getattr(nd, "name", None)
        names.append(nm if isinstance(nm, str) and nm.strip() else f"node{i}")
        for c in (getattr(nd, "children", None) or []):
            c = _int(c, f"node {i} child", 0, n - 1, path)
            if parents[c] >= 0 or c == i:
                raise FormatError(f"node {c} has two parents (nodes {parents[c]} and {i})", path)
            parents[c] = i
        mat = getattr(nd, "matrix", None)
        if mat is not None:
            m = _floats(mat, 16, f"node {i} matrix", path).reshape(4, 4).T   # column-major
            s = np.linalg.norm(m[:3, :3], axis=0)
            if not np.all(s > 1e-12):
                raise FormatError(f"node {i} matrix is singular", path)
            r = m[:3, :3] / s
            if np.linalg.det(r) < 0:
                s[0], r[:, 0] = -s[0], -r[:, 0]
            tr[i], sc[i] = m[:3, 3], s
            rot[i] = quat.from_matrix(r)
        else:
            if getattr(nd, "translation", None) is not None:
                tr[i] = _floats(nd.translation, 3, f"node {i} translation", path)
            if getattr(nd, "rotation", None) is not None:
                x, y, z, w = _floats(nd.rotation, 4, f"node {i} rotation", path)
                q = np.array([w, x, y, z])
                ln = float(np.linalg.norm(q))
                if not ln > 1e-9:
                    raise FormatError(f"node {i} rotation is not a rotation (zero quaternion)", path)
                rot[i] = q / ln
            if getattr(nd, "scale", None) is not None:
                sc[i] = _floats(nd.scale, 3, f"node {i} scale", path)
    _check_acyclic(parents, path)
    joints = np.zeros(n, bool)
    for s_i, skin in enumerate(gltf.skins or []):
        for j in (getattr(skin, "joints", None) or []):
            joints[_int(j, f"skin {s_i} joint", 0, n - 1, path)] = True
    bufs = _Buffers(gltf, blob, path, base_dir, pruned.accessors)
    anims: List[GltfAnimation] = []
    for k, an in enumerate(gltf.animations or []):
        a = _animation(pruned.chosen[k], an, n, bufs, path)
        a.extras = pruned.extras[k]
        anims.append(a)
    extras: Dict[str, Any] = {}
    for sc_obj in _list(raw, "scenes", path):
        if isinstance(sc_obj, dict):
            extras.update({k: v for k, v in _dict(sc_obj.get("extras")).items() if k not in extras})
    extras.update(_dict(raw.get("extras")))      # root extras win
    return GltfScene(names, parents, tr, rot, sc, joints, anims, extras, warn, pruned.names)


def _check_acyclic(parents: np.ndarray, path: PathArg) -> None:
    n = len(parents)
    state = np.zeros(n, np.int8)     # 0 unseen, 1 on the current walk, 2 done
    for i in range(n):
        walk = []
        j = i
        while j >= 0 and state[j] == 0:
            state[j] = 1
            walk.append(j)
            j = int(parents[j])
        if j >= 0 and state[j] == 1:
            raise FormatError(f"node {j} is its own ancestor (the node tree has a cycle)", path)
        for k in walk:
            state[k] = 2


def _animation(a_i: int, an: Any, n_nodes: int, bufs: _Buffers, path: PathArg) -> GltfAnimation:
    name = getattr(an, "name", None)
    name = name if isinstance(name, str) else f"animation {a_i}"
    samplers = getattr(an, "samplers", None) or []
    chans: List[GltfChannel] = []
    times_cache: Dict[int, np.ndarray] = {}
    for c_i, ch in enumerate(getattr(an, "channels", None) or []):
        where = f"animation {a_i} channel {c_i}"
        tgt = getattr(ch, "target", None)
        p = getattr(tgt, "path", None)
        if p == "weights" or p is None and tgt is not None:
            continue                                   # morph weights: nothing to import
        if p not in _PATH_WIDTH:
            raise FormatError(f"{where}: target path {str(p)[:30]!r} is not translation, rotation, scale or weights",
                              path)
        node = getattr(tgt, "node", None)
        if node is None:
            continue                                   # spec: an extension targets something else
        node = _int(node, f"{where} target node", 0, n_nodes - 1, path)
        s = samplers[_int(getattr(ch, "sampler", None), f"{where} sampler", 0, len(samplers) - 1, path)]
        interp = getattr(s, "interpolation", None) or "LINEAR"
        if interp not in _INTERP:
            raise FormatError(f"{where}: interpolation {str(interp)[:20]!r} is not LINEAR, STEP or CUBICSPLINE",
                              path)
        inp = getattr(s, "input", None)
        if isinstance(inp, int) and inp in times_cache:
            t = times_cache[inp]
        else:
            tv, _ = bufs.accessor(inp, f"{where} input")
            if tv.shape[1] != 1:
                raise FormatError(f"{where}: input accessor is not SCALAR", path)
            t = tv[:, 0]
            if np.any(np.diff(t) < 0):
                k = int(np.argmax(np.diff(t) < 0)) + 1
                raise FormatError(f"{where}: key time {k} ({t[k]:g}) is before the key before it", path)
            if not np.all(np.abs(t) <= 1e7):
                raise FormatError(f"{where}: key times beyond ±1e7 s", path)
            if isinstance(inp, int):
                times_cache[inp] = t
        out_i = getattr(s, "output", None)
        key = ("out", out_i, p, interp)
        done = bufs.values.get(key)
        if done is not None:
            if len(done) != len(t) * (3 if interp == "CUBICSPLINE" else 1):
                raise FormatError(f"{where}: {len(t)} key times but {len(done)} output values", path)
            chans.append(GltfChannel(node, p, interp, t, done))
            continue
        vals, normalized = bufs.accessor(out_i, f"{where} output")
        w = _PATH_WIDTH[p]
        if vals.shape[1] != w:
            raise FormatError(f"{where}: {p} output has {vals.shape[1]} components, expected {w}", path)
        acc = bufs.gltf.accessors[getattr(s, "output")]
        ctype = getattr(acc, "componentType", 5126)
        if ctype != 5126:
            if not (normalized and p == "rotation" and ctype in (5120, 5121, 5122, 5123)):
                raise FormatError(f"{where}: {p} output must be FLOAT (or normalized integers for rotations)", path)
            vals = _normalized(vals, float(np.iinfo(_CTYPES[ctype]).max))
        want = len(t) * (3 if interp == "CUBICSPLINE" else 1)
        if len(vals) != want:
            raise FormatError(f"{where}: {len(t)} key times but {len(vals)} output values (expected {want})", path)
        if p == "rotation":
            vals = vals[:, [3, 0, 1, 2]]
            if interp != "CUBICSPLINE":
                ln = np.linalg.norm(vals, axis=1)
                if not np.all(ln > 1e-9):
                    k = int(np.argmax(~(ln > 1e-9)))
                    raise FormatError(f"{where}: rotation key {k} is a zero quaternion", path)
                vals = vals / ln[:, None]
        bufs.values[key] = vals
        chans.append(GltfChannel(node, p, interp, t, vals))
    return GltfAnimation(a_i, name, chans, _dict(getattr(an, "extras", None)))


# ---------------------------------------------------------------------------------------
# sampling
# ---------------------------------------------------------------------------------------
def _sample(ch: GltfChannel, t: np.ndarray) -> np.ndarray:
    from ..runtime import quat
    times = ch.times
    k = len(times)
    cubic = ch.interpolation == "CUBICSPLINE"
    vals = ch.values[1::3] if cubic else ch.values
    if k == 1:
        return np.repeat(vals[:1], len(t), axis=0)
    tt = np.clip(t, times[0], times[-1])
    i = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, k - 2)
    span = times[i + 1] - times[i]
    u = np.where(span > 0, (tt - times[i]) / np.where(span > 0, span, 1.0), 0.0)
    if ch.interpolation == "STEP":
        j = np.where(tt >= times[i + 1], i + 1, i)
        return vals[j].copy()
    a, b = vals[i], vals[i + 1]
    if cubic:
        out_t = ch.values[2::3][i] * span[:, None]
        in_t = ch.values[0::3][i + 1] * span[:, None]
        u2, u3 = u * u, u * u * u
        res = ((2 * u3 - 3 * u2 + 1)[:, None] * a + (u3 - 2 * u2 + u)[:, None] * out_t
               + (-2 * u3 + 3 * u2)[:, None] * b + (u3 - u2)[:, None] * in_t)
        if ch.path == "rotation":
            res = np.asarray(quat.normalize(res), np.float64)
        return res
    if ch.path == "rotation":
        return np.asarray(quat.slerp(a, b, u), np.float64)
    return a + u[:, None] * (b - a)


def sample_locals(scene: GltfScene, anim: GltfAnimation, times: Sequence[float]
                  ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Local (rotations (T,N,4), translations (T,N,3), scales (T,N,3)) of every node at
    ``times``, and which nodes' translation is animated (N,) bool."""
    t = np.asarray(times, np.float64)
    n = scene.num_nodes
    rot = np.broadcast_to(scene.rotations, (len(t), n, 4)).copy()
    tr = np.broadcast_to(scene.translations, (len(t), n, 3)).copy()
    sc = np.broadcast_to(scene.scales, (len(t), n, 3)).copy()
    moves = np.zeros(n, bool)
    for ch in anim.channels:
        v = ch.sample(t)
        if ch.path == "rotation":
            rot[:, ch.node] = v
        elif ch.path == "translation":
            tr[:, ch.node] = v
            moves[ch.node] = True
        else:
            sc[:, ch.node] = v
    return rot, tr, sc, moves
