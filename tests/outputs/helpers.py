"""Independent readers for the exported files (the tests' own code, not the exporter's).

- a glTF animation sampler working from the accessors (LINEAR: lerp / shortest-arc slerp),
- forward kinematics with 4x4 matrices built from node TRS (the runtime uses quaternions),
- a BVH parser that composes channel rotations in the order the file lists them,
- the runtime's world positions in glTF space (``sample --space gltf``) for comparison,
- the Khronos validator runner.
"""
from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import pytest
import pygltflib

ROOT = Path(__file__).resolve().parents[2]
VALIDATOR_DIR = ROOT / "tools" / "validator"

_CTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


# ---------------------------------------------------------------------------------------
# glTF reading
# ---------------------------------------------------------------------------------------
class _Obj:
    """Attribute access over a glTF JSON object (absent fields read as None), the way
    pygltflib objects are used in the tests; ``extras`` stay plain dicts."""

    __slots__ = ("_d", "_cache")

    def __init__(self, d: dict) -> None:
        self._d = d
        self._cache: dict = {}

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._cache[name]
        except KeyError:
            pass
        v = self._d.get(name)
        if name not in ("extras", "extensions"):
            v = _wrap(v)
        self._cache[name] = v
        return v


def _wrap(v):
    if isinstance(v, dict):
        return _Obj(v)
    if isinstance(v, list):
        return [_wrap(x) for x in v] if v and isinstance(v[0], dict) else v
    return v


def read_glb(data: bytes) -> Tuple[dict, bytes]:
    """(JSON document, BIN chunk) of a GLB, read by the spec's container layout."""
    import struct
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2 and length == len(data)
    n, kind = struct.unpack_from("<II", data, 12)
    assert kind == 0x4E4F534A and n % 4 == 0
    doc = json.loads(data[20:20 + n].decode("utf-8"))
    off = 20 + n
    blob = b""
    if off < len(data):
        m, kind = struct.unpack_from("<II", data, off)
        assert kind == 0x004E4942 and m % 4 == 0 and off + 8 + m == len(data)
        blob = data[off + 8:off + 8 + m]
    return doc, blob


class GltfFile:
    """A glTF/GLB file re-read either with pygltflib (``loader="pygltflib"``, the library
    engines' tooling uses) or with ``json`` and the container spec (fast, for the big
    files: pygltflib takes ~15 s to decode 70,000 animation objects)."""

    def __init__(self, path: Path, loader: str = "pygltflib") -> None:
        self.path = Path(path)
        if loader == "pygltflib":
            self.gltf = pygltflib.GLTF2().load(str(path))
            blob = self.gltf.binary_blob()
            uri = self.gltf.buffers[0].uri
        else:
            data = self.path.read_bytes()
            if data[:4] == b"glTF":
                doc, blob = read_glb(data)
            else:
                doc, blob = json.loads(data.decode("utf-8")), None
            self.gltf = _Obj(doc)
            uri = doc["buffers"][0].get("uri")
        if blob is None and uri is not None and not uri.startswith("data:"):   # export --separate
            blob = (self.path.parent / uri).read_bytes()
        if blob is None:
            assert uri.startswith("data:"), "exports must be self-contained"
            blob = base64.b64decode(uri.split(",", 1)[1])
        self.blob = bytes(blob)

    def accessor(self, index: int) -> np.ndarray:
        acc = self.gltf.accessors[index]
        view = self.gltf.bufferViews[acc.bufferView]
        assert view.byteStride in (None, 0), "tests expect tightly packed data"
        k = _NCOMP[acc.type]
        dt = np.dtype(_CTYPES[acc.componentType])
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        n = acc.count * k
        assert start + n * dt.itemsize <= (view.byteOffset or 0) + view.byteLength
        a = np.frombuffer(self.blob, dtype=dt, count=n, offset=start)
        return a.reshape(acc.count, k) if k > 1 else a.copy()

    def node_trs(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Static (rest) translation (N,3), rotation xyzw (N,4), scale (N,3) of every node."""
        nodes = self.gltf.nodes
        t = np.array([n.translation or [0, 0, 0] for n in nodes], float)
        r = np.array([n.rotation or [0, 0, 0, 1] for n in nodes], float)
        s = np.array([n.scale or [1, 1, 1] for n in nodes], float)
        return t, r, s

    def parents(self) -> np.ndarray:
        p = -np.ones(len(self.gltf.nodes), int)
        for i, n in enumerate(self.gltf.nodes):
            for c in n.children or []:
                p[c] = i
        return p


def quat_xyzw_to_matrix(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def trs_matrix(t: np.ndarray, r_xyzw: np.ndarray, s: np.ndarray) -> np.ndarray:
    m = np.zeros(np.shape(t)[:-1] + (4, 4))
    m[..., :3, :3] = quat_xyzw_to_matrix(r_xyzw) * np.asarray(s)[..., None, :]
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def world_matrices(parents: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Node world matrices from local ones, in any node order (walks up to the root)."""
    n = len(parents)
    out: List[Optional[np.ndarray]] = [None] * n
    for i in range(n):
        chain = []
        j = i
        while j >= 0 and out[j] is None:
            chain.append(j)
            j = parents[j]
        m = np.eye(4) if j < 0 else out[j]
        for k in reversed(chain):
            m = m @ local[k]
            out[k] = m
    return np.stack(out)


def slerp_xyzw(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """The glTF spec's shortest-path slerp."""
    d = float(np.dot(a, b))
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a + t * (b - a)
    else:
        th = np.arccos(min(d, 1.0))
        q = (np.sin((1 - t) * th) * a + np.sin(t * th) * b) / np.sin(th)
    return q / np.linalg.norm(q)


def sample_channel(times: np.ndarray, values: np.ndarray, t: float, path: str) -> np.ndarray:
    """LINEAR glTF sampling at ``t`` (clamped to the first / last key)."""
    if t <= times[0]:
        return values[0].astype(float)
    if t >= times[-1]:
        return values[-1].astype(float)
    i = int(np.searchsorted(times, t, side="right") - 1)
    u = (t - times[i]) / (times[i + 1] - times[i])
    a, b = values[i].astype(float), values[i + 1].astype(float)
    if path == "rotation":
        return slerp_xyzw(a, b, u)
    return a + u * (b - a)


def animation_world(f: GltfFile, anim_index: int, t: float) -> np.ndarray:
    """(N,4,4) world matrices of every node at time ``t`` of animation ``anim_index``."""
    tr, rot, sc = f.node_trs()
    tr, rot, sc = tr.copy(), rot.copy(), sc.copy()
    anim = f.gltf.animations[anim_index]
    for ch in anim.channels:
        s = anim.samplers[ch.sampler]
        assert s.interpolation == "LINEAR"
        v = sample_channel(f.accessor(s.input), f.accessor(s.output), t, ch.target.path)
        {"translation": tr, "rotation": rot, "scale": sc}[ch.target.path][ch.target.node] = v
    return world_matrices(f.parents(), trs_matrix(tr, rot, sc))


# ---------------------------------------------------------------------------------------
# the runtime's answer
# ---------------------------------------------------------------------------------------
def runtime_pose(ch, pose_id: int, t: float, scale: float = None, space: str = "gltf"):
    """(world rotations (N,4) wxyz, world positions (N,3)) at ``t`` s into pose ``pose_id``,
    as ``meteor-anim sample --space SPACE`` gives them."""
    try:
        from meteor_anim.play.character import sample_world
    except ImportError:
        sample_world = None
    if sample_world is not None:
        rot, pos = sample_world(ch, space=space, scale=scale, pose=pose_id, time=t)
        return np.asarray(rot, float), np.asarray(pos, float)
    from meteor_anim.runtime.jobs import local_to_model, sample
    from meteor_anim.spaces import convert_positions, convert_rotations
    clip = ch.clip(pose_id)
    ka, kb, al = clip.locate(np.array([t]))
    lr, lt = sample(clip.rotations, clip.translations, ka, kb, al.astype(np.float32))
    wr, wp, _ = local_to_model(ch.skeleton.parents, np.asarray(lr), np.asarray(lt))
    wr, wp = np.asarray(wr[0], float), np.asarray(wp[0], float)
    if space == "native":
        return wr, wp
    return (np.asarray(convert_rotations(wr, "native", space), float),
            np.asarray(convert_positions(wp, "native", space, scale), float))


def runtime_world(ch, pose_id: int, t: float, scale: float, space: str = "gltf") -> np.ndarray:
    """World positions (N,3) of every node (``sample --space gltf``)."""
    return runtime_pose(ch, pose_id, t, scale, space)[1]


def character_height(positions: np.ndarray) -> float:
    return float(np.ptp(positions, axis=0).max())


# ---------------------------------------------------------------------------------------
# BVH parsing (independent of the writer)
# ---------------------------------------------------------------------------------------
class Bvh:
    def __init__(self, text: str) -> None:
        tok = text.split()
        self.names: List[str] = []
        self.parents: List[int] = []
        self.offsets: List[np.ndarray] = []
        self.channels: List[List[str]] = []
        self.end_sites: Dict[int, np.ndarray] = {}
        i = 0
        assert tok[i] == "HIERARCHY"
        i += 1
        stack: List[int] = []
        current = -1
        while tok[i] != "MOTION":
            w = tok[i]
            if w in ("ROOT", "JOINT"):
                self.names.append(tok[i + 1])
                self.parents.append(stack[-1] if stack else -1)
                self.offsets.append(np.zeros(3))
                self.channels.append([])
                current = len(self.names) - 1
                i += 2
            elif w == "End":
                assert tok[i + 1] == "Site" and tok[i + 2] == "{" and tok[i + 3] == "OFFSET"
                self.end_sites[stack[-1]] = np.array([float(x) for x in tok[i + 4:i + 7]])
                assert tok[i + 7] == "}"
                i += 8
            elif w == "{":
                stack.append(current)
                i += 1
            elif w == "}":
                stack.pop()
                i += 1
            elif w == "OFFSET":
                self.offsets[current] = np.array([float(x) for x in tok[i + 1:i + 4]])
                i += 4
            elif w == "CHANNELS":
                k = int(tok[i + 1])
                self.channels[current] = tok[i + 2:i + 2 + k]
                i += 2 + k
            else:
                raise AssertionError(f"unexpected token {w!r}")
        assert not stack
        assert tok[i + 1] == "Frames:" and tok[i + 3] == "Frame" and tok[i + 4] == "Time:"
        self.frames = int(tok[i + 2])
        self.frame_time = float(tok[i + 5])
        data = np.array(tok[i + 6:], dtype=float)
        width = sum(len(c) for c in self.channels)
        assert data.size == width * self.frames
        self.motion = data.reshape(self.frames, width)

    def world_positions(self, frame: int) -> np.ndarray:
        """(J,3) joint positions: a position channel replaces OFFSET (Blender's reading);
        rotations compose in the order the channels are listed."""
        row = self.motion[frame]
        col = 0
        n = len(self.names)
        local = np.zeros((n, 4, 4))
        for j in range(n):
            t = self.offsets[j].copy()
            r = np.eye(3)
            for c in self.channels[j]:
                v = row[col]
                col += 1
                axis = c[0].upper()
                if c.lower().endswith("position"):
                    t["XYZ".index(axis)] = v
                else:
                    r = r @ _axis_matrix(axis, np.radians(v))
            local[j, :3, :3] = r
            local[j, :3, 3] = t
            local[j, 3, 3] = 1
        w = world_matrices(np.array(self.parents), local)
        return w[:, :3, 3]


def _axis_matrix(axis: str, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ---------------------------------------------------------------------------------------
# the Khronos validator
# ---------------------------------------------------------------------------------------
def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def _unavailable(reason: str) -> None:
    if in_ci():
        pytest.fail(reason + " (CI=true: the validator must run in CI)")
    pytest.skip(reason)


def validator_command() -> List[str]:
    node = shutil.which("node")
    if node is None:
        _unavailable("node is not installed: the Khronos glTF-Validator (npm gltf-validator) cannot run")
    if not (VALIDATOR_DIR / "node_modules" / "gltf-validator").is_dir():
        npm = shutil.which("npm")
        if npm is not None:
            subprocess.run([npm, "ci", "--silent", "--no-audit", "--no-fund"], cwd=VALIDATOR_DIR,
                           capture_output=True, timeout=300)
        if not (VALIDATOR_DIR / "node_modules" / "gltf-validator").is_dir():
            _unavailable(f"gltf-validator is not installed: run `npm ci` in {VALIDATOR_DIR}")
    return [node, str(VALIDATOR_DIR / "validate.mjs")]


def validate(paths: Sequence[Path], external: bool = False) -> List[dict]:
    """The Khronos validator's report of each file; ``external``: a .gltf may name files
    beside it (``export --separate``), which are then read and checked too."""
    cmd = validator_command() + (["--external"] if external else []) + [str(p) for p in paths]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)
