"""glTF 2.0 / GLB export of a character: skinned mesh, skeleton with dummies, one animation per pose.

The document is built from :mod:`pygltflib` objects; all binary data (vertex attributes,
inverse bind matrices, every animation's keys, the textures) is laid out with numpy into
one buffer.  Conversion to glTF's Y-up metres happens on every node's local transform and
on the mesh, through :mod:`meteor_anim.spaces` only, so a joint's world transform in the
file equals ``meteor-anim sample --space gltf`` and no scaled wrapper node is needed.

Layout decisions (see docs/export.md for the whole contract):

- node ``i`` is skeleton node ``i`` (parents first), the skin's joints are all nodes in
  that order, so a ``JOINTS_0`` value is a skeleton node index;
- each pose is an animation named ``"{id} {name}"`` with one LINEAR key per frame at the
  game's key times (model/timing.py), ending at the key time of ``End``; loops are
  described in extras (glTF cannot say "snap back to LoopStart");
- every animation has the same channels: rotation for each node that turns in any
  exported pose, translation for each node that moves in any, so switching actions in an
  engine never leaves a node posed by the previous one.

Speed (480 animations = ~70,000 accessor/sampler/channel objects): pygltflib's own
``to_json`` walks every object with ``deepcopy`` and takes seconds, so
:func:`document_json` serialises the same objects with the same rules (drop null, empty
and false values) in one ``json.dumps``; the animation objects are "lean" subclasses of
pygltflib's classes that hold only the fields they set (:func:`_lean`).
"""
from __future__ import annotations

import base64
import dataclasses
import io
import json
import os
import struct
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import pygltflib as G

from .. import __version__
from ..errors import MeteorError
from .. import _atomic
from ..formats.texture import read_texture
from ..spaces import convert_directions, convert_positions, convert_rotations
from .pose_table import clips_table
from .prepare import ExportClip
from .rest import rest_pose

if TYPE_CHECKING:
    from ..model.character import Character
    from ..model.mesh import MeshMaterial
    from ..play.weapons import HeldWeapon

__all__ = ["build_gltf", "export_gltf", "gltf_bytes", "document_json", "GltfBuild", "texture_image"]

GENERATOR = f"meteor-anim {__version__} (pygltflib {G.__version__})"
#: a node turns when a key differs from rest by more than this in some component, in the
#: shortest-arc sense (~2e-6 rad; the files store 5 decimals)
ROT_EPS = 1e-6
#: translations closer than this fraction of the character's height count as equal
POS_EPS = 1e-6

_GLB_MAGIC = b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942


# ---------------------------------------------------------------------------------------
# one binary buffer
# ---------------------------------------------------------------------------------------
class _Blob:
    """Byte chunks appended 4-byte aligned, each becoming one bufferView."""

    def __init__(self, gltf: G.GLTF2) -> None:
        self.gltf = gltf
        self.parts: List[bytes] = []
        self.size = 0

    def view(self, data: bytes, target: Optional[int] = None, name: Optional[str] = None) -> int:
        pad = -self.size % 4
        if pad:
            self.parts.append(b"\0" * pad)
            self.size += pad
        self.gltf.bufferViews.append(G.BufferView(buffer=0, byteOffset=self.size, byteLength=len(data),
                                                  target=target, name=name))
        self.parts.append(data)
        self.size += len(data)
        return len(self.gltf.bufferViews) - 1

    def bytes(self) -> bytes:
        pad = -self.size % 4
        return b"".join(self.parts) + b"\0" * pad


def _accessor(gltf: G.GLTF2, view: int, array: np.ndarray, ctype: int, atype: str, *, offset: int = 0,
              count: Optional[int] = None, minmax: bool = False, normalized: bool = False) -> int:
    acc = G.Accessor(bufferView=view, byteOffset=offset, componentType=ctype,
                     count=int(len(array) if count is None else count), type=atype)
    if normalized:
        acc.normalized = True
    if minmax:
        a = np.asarray(array, dtype=np.float64).reshape(len(array), -1)
        acc.min = [float(x) for x in a.min(axis=0)]
        acc.max = [float(x) for x in a.max(axis=0)]
    gltf.accessors.append(acc)
    return len(gltf.accessors) - 1


# ---------------------------------------------------------------------------------------
# textures
# ---------------------------------------------------------------------------------------
def texture_image(path: Path) -> Tuple[bytes, str]:
    """(bytes, mime type) of a texture as glTF wants it: JPEG and PNG files as they are
    (after they decoded completely), anything else Pillow reads (the game's TGA, BMP, DDS)
    converted to PNG.  Decoding, bounds and errors (a FormatError naming the file) are
    :func:`meteor_anim.formats.texture.read_texture`'s."""
    tex = read_texture(path)
    if tex.mime is not None:
        return tex.data, tex.mime
    hit = _PNG_CACHE.get(tex.path)
    if hit is not None and hit[0] is tex:
        return hit[1], "image/png"
    from PIL import Image
    buf = io.BytesIO()
    pixels = tex.rgba if tex.has_alpha else np.ascontiguousarray(tex.rgba[..., :3])
    Image.fromarray(pixels, "RGBA" if tex.has_alpha else "RGB").save(buf, format="PNG", compress_level=6)
    if len(_PNG_CACHE) > 64:
        _PNG_CACHE.clear()
    _PNG_CACHE[tex.path] = (tex, buf.getvalue())
    return buf.getvalue(), "image/png"


_PNG_CACHE: Dict[str, Tuple[Any, bytes]] = {}


# ---------------------------------------------------------------------------------------
# math helpers (array plumbing only; conversions go through meteor_anim.spaces)
# ---------------------------------------------------------------------------------------
def _continuous(q: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Flip quaternion signs along the key axis (axis 1 of (R,K,4)) so each key is in the
    hemisphere of the previous one within each clip (clips begin at ``starts``): engines
    that interpolate without the shortest-arc test then turn the way the game does."""
    if q.shape[1] < 2:
        return q
    d = np.einsum("rki,rki->rk", q[:, 1:], q[:, :-1])
    s = np.ones(q.shape[:2], np.float32)
    s[:, 1:] = np.where(d < 0, -1.0, 1.0)
    s[:, starts] = 1.0
    c = np.cumprod(s, axis=1)
    c *= np.repeat(c[:, starts], np.diff(np.append(starts, q.shape[1])), axis=1)
    return q * c[..., None]


def _increasing(t: np.ndarray) -> np.ndarray:
    """float32 key times strictly increasing (the validator rejects equal neighbours; a
    very fast segment late in a long clip could round two keys to one float32)."""
    t = t.astype(np.float32)
    bad = np.nonzero(np.diff(t) <= 0)[0]
    for i in bad:  # rare: only when rounding collides
        if t[i + 1] <= t[i]:
            t[i + 1] = np.nextafter(t[i], np.float32(np.inf))
    return t


def _skin_arrays(joints: np.ndarray, weights: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Influences as glTF wants them: one entry per joint (duplicates merged), sorted by
    weight, padded to a multiple of 4, unused slots joint 0 / weight 0, rows summing to 1
    in float32."""
    v, k = joints.shape
    j = joints.astype(np.int64)
    w = np.where(weights > 0, weights.astype(np.float64), 0.0)
    # merge duplicate joints of a vertex into the first slot naming it
    for a in range(k):
        for b in range(a + 1, k):
            same = (j[:, b] == j[:, a]) & (w[:, b] > 0) & (w[:, a] > 0)
            if same.any():
                w[same, a] += w[same, b]
                w[same, b] = 0.0
    order = np.argsort(-w, axis=1, kind="stable")
    j = np.take_along_axis(j, order, axis=1)
    w = np.take_along_axis(w, order, axis=1)
    used = int(max(1, (w > 0).sum(axis=1).max())) if v else 1
    width = max(4, -(-used // 4) * 4)
    jj = np.zeros((v, width), np.int64)
    ww = np.zeros((v, width), np.float64)
    jj[:, :min(k, width)] = j[:, :width]
    ww[:, :min(k, width)] = w[:, :width]
    tot = ww.sum(axis=1, keepdims=True)
    none = tot[:, 0] <= 0
    ww = np.where(tot > 0, ww / np.where(tot > 0, tot, 1.0), 0.0)
    ww[none, 0] = 1.0
    jj[ww <= 0] = 0
    w32 = ww.astype(np.float32)
    # put the float32 rounding error on the largest weight so each row sums to 1
    w32[:, 0] += (np.float32(1.0) - w32.sum(axis=1, dtype=np.float32))
    jj[w32 <= 0] = 0   # weights too small for float32 vanish with their joint
    w32[w32 < 0] = 0
    return jj, w32


# ---------------------------------------------------------------------------------------
# the document
# ---------------------------------------------------------------------------------------
class GltfBuild:
    """A built document: the pygltflib object, its binary buffer and what was noticed."""

    def __init__(self, gltf: G.GLTF2, blob: bytes, warnings: List[str], stats: Dict[str, Any]) -> None:
        self.gltf = gltf
        self.blob = blob
        self.warnings = warnings
        self.stats = stats


def build_gltf(character: "Character", clips: Sequence[ExportClip], *, scale: float, root_motion: str = "keep",
               alpha: str = "mask", weapon: Optional["HeldWeapon"] = None) -> GltfBuild:
    """The glTF document of ``character`` with one animation per clip (see module doc).
    ``alpha``: "mask" writes "ALPHA" materials as ``MASK`` with cutoff 0.5 (their texture
    alpha is 0 or 255, and ``BLEND`` would turn off depth writes, so back faces such as the
    back of the hair would cover the face); "blend" keeps ``BLEND``.  ``weapon``: a weapon
    bound to the skeleton, written as rigid meshes under the hand nodes (outputs/weapon_gltf.py)."""
    sk = character.skeleton
    n = sk.num_nodes
    warnings: List[str] = []
    gltf = G.GLTF2(asset=G.Asset(generator=GENERATOR, version="2.0"))
    blob = _Blob(gltf)

    # skeleton: node i = skeleton node i, local rest transforms converted -------------
    rest = rest_pose(sk, scale)
    rest_rot, rest_pos, children, roots = rest.rotations, rest.translations, rest.children, rest.roots
    for i in range(n):
        x, y, z, w = rest_rot[i, 1], rest_rot[i, 2], rest_rot[i, 3], rest_rot[i, 0]
        gltf.nodes.append(G.Node(name=sk.names[i], rotation=[float(x), float(y), float(z), float(w)],
                                 translation=[float(v) for v in rest_pos[i]], children=children[i],
                                 extras={"kind": sk.kinds[i]}))
    scene_nodes = list(roots)
    skeleton_root: Optional[int] = roots[0] if len(roots) == 1 else None
    if len(roots) > 1:  # joints need one common root
        gltf.nodes.append(G.Node(name="root", children=list(roots)))
        skeleton_root = len(gltf.nodes) - 1
        scene_nodes = [skeleton_root]
    # world bind matrices from the converted rest pose (the same FK the runtime uses)
    bind, height = rest.world, rest.height

    # mesh ----------------------------------------------------------------------------
    mesh = character.mesh
    n_prims = 0
    if mesh is not None and mesh.num_vertices:
        mesh_node = _add_mesh(gltf, blob, character, scale, warnings, alpha)
        if mesh_node is not None:
            ibm = np.linalg.inv(bind).astype(np.float32)
            view = blob.view(np.ascontiguousarray(ibm.transpose(0, 2, 1)).tobytes(), name="inverse bind matrices")
            gltf.skins.append(G.Skin(name=f"p{character.number}", joints=list(range(n)),
                                     inverseBindMatrices=_accessor(gltf, view, ibm, G.FLOAT, G.MAT4),
                                     skeleton=skeleton_root))
            gltf.nodes[mesh_node].skin = 0
            scene_nodes.append(mesh_node)
            n_prims = len(gltf.meshes[0].primitives)

    # weapon (rigid, under the hand nodes) ------------------------------------------------
    weapon_info = None
    if weapon is not None:
        from .weapon_gltf import add_weapon
        weapon_info = add_weapon(gltf, blob, weapon, scale, warnings, accessor=_accessor, texture_image=texture_image)

    # animations ----------------------------------------------------------------------
    channels = _add_animations(gltf, blob, character, clips, height, scale)

    table = clips_table(character, clips, fmt="gltf", scale=scale, root_motion=root_motion)
    table["weapon"] = weapon_info
    by_id = {e["id"]: e for e in table["poses"]}
    for i, c in enumerate(clips):
        gltf.animations[i].extras = {"meteor_anim": by_id[c.pose.id]}
    gltf.extras = {"meteor_anim": table}
    # also on the scene: Blender's importer keeps scene extras (as scene custom properties)
    # but drops root and animation extras
    gltf.scenes.append(G.Scene(name=f"p{character.number}", nodes=scene_nodes, extras={"meteor_anim": table}))
    gltf.scene = 0
    data = blob.bytes()
    gltf.buffers.append(G.Buffer(byteLength=len(data)))
    stats = {"nodes": n, "joints": n if gltf.skins else 0, "primitives": n_prims,
             "materials": len(gltf.materials), "images": len(gltf.images), "animations": len(gltf.animations),
             "channels": channels, "buffer_bytes": len(data),
             "weapon": None if weapon_info is None else weapon_info["name"]}
    return GltfBuild(gltf, data, warnings, stats)


def _add_mesh(gltf: G.GLTF2, blob: _Blob, character: "Character", scale: float, warnings: List[str],
              alpha: str = "mask") -> Optional[int]:
    """Vertex attributes, one primitive per material with triangles, materials and
    textures.  Returns the mesh node's index (the caller adds the skin)."""
    mesh = character.mesh
    assert mesh is not None    # the caller adds a mesh only when there is one
    v = mesh.num_vertices
    pos = np.asarray(convert_positions(mesh.positions.astype(np.float64), "native", "gltf", scale), np.float32)
    nrm = np.asarray(convert_directions(mesh.normals.astype(np.float64), "native", "gltf"), np.float64)
    ln = np.linalg.norm(nrm, axis=1, keepdims=True)
    nrm = np.where(ln > 1e-12, nrm / np.where(ln > 1e-12, ln, 1.0), np.array([0.0, 1.0, 0.0])).astype(np.float32)
    uv = mesh.uvs.astype(np.float32).copy()
    uv[:, 1] = 1.0 - uv[:, 1]   # the .skc keeps 3ds Max's bottom-left UV origin; glTF's is top-left
    joints, weights = _skin_arrays(mesh.joints, mesh.weights)
    n_nodes = character.skeleton.num_nodes
    jtype, jdt = (G.UNSIGNED_BYTE, np.uint8) if n_nodes <= 256 else (G.UNSIGNED_SHORT, np.uint16)

    attrs: Dict[str, int] = {}
    vw = blob.view(np.ascontiguousarray(pos).tobytes(), G.ARRAY_BUFFER, "POSITION")
    attrs["POSITION"] = _accessor(gltf, vw, pos, G.FLOAT, G.VEC3, minmax=True)
    vw = blob.view(np.ascontiguousarray(nrm).tobytes(), G.ARRAY_BUFFER, "NORMAL")
    attrs["NORMAL"] = _accessor(gltf, vw, nrm, G.FLOAT, G.VEC3)
    vw = blob.view(np.ascontiguousarray(uv).tobytes(), G.ARRAY_BUFFER, "TEXCOORD_0")
    attrs["TEXCOORD_0"] = _accessor(gltf, vw, uv, G.FLOAT, G.VEC2)
    for s in range(joints.shape[1] // 4):
        jd = np.ascontiguousarray(joints[:, 4 * s:4 * s + 4].astype(jdt))
        vw = blob.view(jd.tobytes(), G.ARRAY_BUFFER, f"JOINTS_{s}")
        attrs[f"JOINTS_{s}"] = _accessor(gltf, vw, jd, jtype, G.VEC4)
        wd = np.ascontiguousarray(weights[:, 4 * s:4 * s + 4])
        vw = blob.view(wd.tobytes(), G.ARRAY_BUFFER, f"WEIGHTS_{s}")
        attrs[f"WEIGHTS_{s}"] = _accessor(gltf, vw, wd, G.FLOAT, G.VEC4)

    tri = np.asarray(mesh.triangles, dtype=np.int64)
    tmat = np.asarray(mesh.triangle_materials, dtype=np.int64)
    itype, idt, isz = (G.UNSIGNED_SHORT, np.uint16, 2) if v < 65535 else (G.UNSIGNED_INT, np.uint32, 4)
    order = np.argsort(tmat, kind="stable")
    counts = np.bincount(tmat, minlength=len(mesh.materials)) if len(tmat) else np.zeros(len(mesh.materials), np.int64)
    idx_view = blob.view(np.ascontiguousarray(tri[order].astype(idt)).tobytes(), G.ELEMENT_ARRAY_BUFFER, "indices")
    images: Dict[str, Optional[int]] = {}
    prims = []
    first = 0
    for m, mm in enumerate(mesh.materials):
        cnt = int(counts[m]) if m < len(counts) else 0
        if cnt == 0:
            continue
        acc = _accessor(gltf, idx_view, tri[order][first:first + cnt].reshape(-1), itype, G.SCALAR,
                        offset=first * 3 * isz, count=cnt * 3)
        first += cnt
        mat = _material(gltf, blob, character, m, mm, images, warnings, alpha)
        prims.append(G.Primitive(attributes=G.Attributes(**attrs), indices=acc, material=mat, mode=G.TRIANGLES))
    if not prims:
        warnings.append(f"character {character.number}: mesh has no triangles; no mesh written")
        return None
    from ..formats.skc_json import material_to_dict, run_lengths
    # what import-mesh needs to give back the same .skc: the whole material table (unused
    # ones too), the skins, the header, and the triangles' material order (the primitives
    # group them by material)
    skc_extras = {"header": list(mesh.header), "materials": [material_to_dict(mm.material) for mm in mesh.materials],
                  "skins": [{"name": n, "vertices": a, "triangles": b, "materials": c} for n, a, b, c in mesh.skins],
                  "triangle_materials": run_lengths(tmat)}
    gltf.meshes.append(G.Mesh(name=f"p{character.number}", primitives=prims,
                              extras={"meteor_anim": {"skc": skc_extras}}))
    gltf.nodes.append(G.Node(name=f"p{character.number}_mesh", mesh=0))
    return len(gltf.nodes) - 1


def _material(gltf: G.GLTF2, blob: _Blob, character: "Character", index: int, mm: "MeshMaterial",
              images: Dict[str, Optional[int]],
              warnings: List[str], alpha: str = "mask") -> int:
    m = mm.material
    d = [float(c) for c in m.diffuse]
    pbr = G.PbrMetallicRoughness(baseColorFactor=[d[0], d[1], d[2], float(min(max(m.opacity, 0.0), 1.0))],
                                 metallicFactor=0.0, roughnessFactor=1.0)
    if m.has_texture:
        if mm.texture_path is None:
            warnings.append(f"character {character.number}: texture {m.texture} not found; material {index} "
                            "written without it")
        else:
            key = str(mm.texture_path)
            img = images.get(key)
            if img is None and key not in images:
                try:
                    data, mime = texture_image(Path(mm.texture_path))
                except (OSError, MeteorError) as e:
                    # once per file, not per material; the error names the file
                    warnings.append(f"character {character.number}: texture {m.texture}: {e}; "
                                    "materials using it written without it")
                    images[key] = None
                    data = None
                if data is not None:
                    vw = blob.view(data, name=Path(key).name)
                    gltf.images.append(G.Image(name=Path(key).stem, mimeType=mime, bufferView=vw))
                    if not gltf.samplers:
                        gltf.samplers.append(G.Sampler(magFilter=G.LINEAR, minFilter=G.LINEAR_MIPMAP_LINEAR,
                                                       wrapS=G.REPEAT, wrapT=G.REPEAT))
                    gltf.textures.append(G.Texture(sampler=0, source=len(gltf.images) - 1, name=Path(key).stem))
                    img = images[key] = len(gltf.textures) - 1
            if img is not None:
                pbr.baseColorTexture = G.TextureInfo(index=img)
    if pbr.baseColorFactor[3] < 1.0 or (mm.alpha_blend and alpha == "blend"):
        mode, cutoff = G.BLEND, None        # see-through as a whole: blended
    elif mm.alpha_blend:
        mode, cutoff = G.MASK, 0.5          # cut-out texture (alpha 0 or 255): alpha test
    else:
        mode, cutoff = G.OPAQUE, None
    mat = G.Material(name=f"{index} {m.texture}", pbrMetallicRoughness=pbr,
                     emissiveFactor=[float(min(max(c, 0.0), 1.0)) for c in m.emissive],
                     alphaMode=mode, alphaCutoff=cutoff, doubleSided=bool(mm.double_sided),
                     extras={"meteor_anim": {"texture": m.texture, "option": m.option, "two_side": bool(m.two_side),
                                             "color_key": list(m.color_key), "ambient": list(m.ambient),
                                             "specular": list(m.specular), "opacity": float(m.opacity)}})
    gltf.materials.append(mat)
    return len(gltf.materials) - 1


def _lean(cls: type) -> type:
    """A subclass of a pygltflib class whose unset fields read as None from the class, so
    an instance holds only the fields it sets: creating it is one dict, and its
    ``__dict__`` is already its JSON object.  Still an instance of ``cls`` for pygltflib
    (``dataclasses.fields``/``getattr`` work).  Used for the tens of thousands of
    animation objects, where per-object cost is the export's cost."""
    return type(f"Lean{cls.__name__}", (cls,), {f.name: None for f in dataclasses.fields(cls)})


_LeanAccessor = _lean(G.Accessor)
_LeanSampler = _lean(G.AnimationSampler)
_LeanChannel = _lean(G.AnimationChannel)
_LeanTarget = _lean(G.AnimationChannelTarget)
_LEAN = frozenset((_LeanAccessor, _LeanSampler, _LeanChannel, _LeanTarget))


def _new(cls: type, fields: Dict[str, Any]) -> Any:
    """An instance of a :func:`_lean` class holding exactly ``fields`` (no None values)."""
    o: Any = object.__new__(cls)
    o.__dict__ = fields
    return o


def _moving_nodes(rot: np.ndarray, trans: np.ndarray, rest_rot: np.ndarray, rest_trans: np.ndarray,
                  height: float) -> Tuple[np.ndarray, np.ndarray]:
    """Nodes whose local rotation / translation differs from rest in some key (native
    space, node-major float32 keys (N,K,.)): only they get channels."""
    n = rot.shape[0]
    rr = rest_rot.astype(np.float32)[:, None, :]
    dq = np.minimum(np.abs(rot - rr).reshape(n, -1).max(axis=1, initial=0.0),
                    np.abs(rot + rr).reshape(n, -1).max(axis=1, initial=0.0))
    dp = np.abs(trans - rest_trans.astype(np.float32)[:, None, :]).reshape(n, -1).max(axis=1, initial=0.0)
    return np.nonzero(dq > ROT_EPS)[0], np.nonzero(dp > POS_EPS * max(height, 1e-9))[0]


def _add_animations(gltf: G.GLTF2, blob: _Blob, character: "Character", clips: Sequence[ExportClip], height: float,
                    scale: float) -> int:
    """All clips' keys gathered node-major into one array (node, key, .), converted in one
    call, and written as two bufferViews in which each (clip, node) channel is one
    contiguous accessor slice.  Returns the channel count."""
    if not clips:
        return 0
    sk = character.skeleton
    n = sk.num_nodes
    counts = np.array([c.clip.num_keys for c in clips], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    total = int(counts.sum())
    rot = np.empty((n, total, 4), np.float32)
    trans = np.empty((n, total, 3), np.float32)
    times = np.empty(total, np.float64)
    for s0, c in zip(starts.tolist(), clips):   # one key per frame, at the game's key times
        k = c.clip.num_keys
        rot[:, s0:s0 + k] = c.rotations.transpose(1, 0, 2)
        trans[:, s0:s0 + k] = c.translations.transpose(1, 0, 2)
        times[s0:s0 + k] = c.clip.key_times
    rot_nodes, trans_nodes = _moving_nodes(rot, trans, sk.rest_rotations, sk.rest_translations,
                                           height / max(scale, 1e-30))

    # inputs: one time accessor per clip
    t32 = np.concatenate([_increasing(times[s:s + c]) for s, c in zip(starts, counts)])
    tview = blob.view(t32.tobytes(), name="animation times")
    # outputs in glTF space, node-major: channel (clip c, node r) is rows starts[c].. of node r
    rv = tv = None
    if len(rot_nodes):
        q = np.asarray(convert_rotations(rot[rot_nodes], "native", "gltf"), np.float32)
        q /= np.linalg.norm(q, axis=-1, keepdims=True)
        q = _continuous(q, starts)
        rv = blob.view(np.ascontiguousarray(q[..., [1, 2, 3, 0]], np.float32).tobytes(), name="animation rotations")
    if len(trans_nodes):
        tr = np.asarray(convert_positions(trans[trans_nodes], "native", "gltf", scale), np.float32)
        tv = blob.view(np.ascontiguousarray(tr, np.float32).tobytes(), name="animation translations")

    accessors = gltf.accessors
    A, S, C, T = _LeanAccessor, _LeanSampler, _LeanChannel, _LeanTarget
    FLOAT, VEC4, VEC3, SCALAR = G.FLOAT, G.VEC4, G.VEC3, G.SCALAR
    rot_list = [int(x) for x in rot_nodes]
    trans_list = [int(x) for x in trans_nodes]
    n_ch = 0
    for ci, c in enumerate(clips):
        s0, cnt = int(starts[ci]), int(counts[ci])
        tin = len(accessors)
        accessors.append(_new(A, {"bufferView": tview, "byteOffset": 4 * s0, "componentType": FLOAT, "count": cnt,
                                  "type": SCALAR, "min": [float(t32[s0])], "max": [float(t32[s0 + cnt - 1])]}))
        samplers: List[Any] = []
        chans: List[Any] = []
        for plist, view, size, atype, path in ((rot_list, rv, 16, VEC4, "rotation"),
                                               (trans_list, tv, 12, VEC3, "translation")):
            for ri, node in enumerate(plist):
                out = len(accessors)
                accessors.append(_new(A, {"bufferView": view, "byteOffset": size * (ri * total + s0),
                                          "componentType": FLOAT, "count": cnt, "type": atype}))
                chans.append(_new(C, {"sampler": len(samplers), "target": _new(T, {"node": node, "path": path})}))
                samplers.append(_new(S, {"input": tin, "output": out, "interpolation": "LINEAR"}))
        n_ch += len(chans)
        name = f"{c.pose.id} {c.pose.name}" if c.pose.name else f"{c.pose.id}"
        gltf.animations.append(G.Animation(name=name, samplers=samplers, channels=chans))
    return n_ch


# ---------------------------------------------------------------------------------------
# serialisation
# ---------------------------------------------------------------------------------------
_KEEP_FALSY = (int, float, str)   # 0, 0.0 and "" are values; None, False, [] and {} are absent


def _fields(o: Any) -> Dict[str, Any]:
    """One pygltflib object as a dict, with pygltflib's own rule: fields that are None,
    empty lists or empty dicts are left out (and ``false``, which is every boolean's
    default in glTF except ``doubleSided``, written when true).  Lean animation objects
    hold only set fields: their ``__dict__`` is the answer."""
    if type(o) in _LEAN:
        return o.__dict__
    return {k: v for k, v in o.__dict__.items()
            if (v or (v is not None and type(v) in _KEEP_FALSY)) and k[0] != "_"}


def document_json(gltf: G.GLTF2) -> bytes:
    """UTF-8 JSON of the document (names stay readable: 刀輕右揮, not \\u escapes).

    The encoder walks the pygltflib objects itself and asks :func:`_fields` for each one,
    which is ~20x faster than ``GLTF2.to_json`` (a ``deepcopy`` of every leaf) on a file
    with 20,000 animation channels and gives the same document."""
    return json.dumps(gltf, default=_fields, ensure_ascii=False, separators=(",", ":"),
                      allow_nan=False).encode("utf-8")


def gltf_bytes(build: GltfBuild, binary: bool = True) -> bytes:
    """The file: GLB (JSON chunk + BIN chunk), or .gltf JSON with the buffer as a data URI."""
    gltf = build.gltf
    if binary:
        gltf.buffers[0].uri = None
        js = document_json(gltf)
        js += b" " * (-len(js) % 4)
        bin_ = build.blob + b"\0" * (-len(build.blob) % 4)
        total = 12 + 8 + len(js) + (8 + len(bin_) if bin_ else 0)
        out = [_GLB_MAGIC, struct.pack("<II", 2, total), struct.pack("<II", len(js), _CHUNK_JSON), js]
        if bin_:
            out += [struct.pack("<II", len(bin_), _CHUNK_BIN), bin_]
        return b"".join(out)
    gltf.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(build.blob).decode("ascii")
    try:
        return document_json(gltf)
    finally:
        gltf.buffers[0].uri = None


def export_gltf(character: "Character", clips: Sequence[ExportClip], path: os.PathLike, *, scale: float,
                root_motion: str = "keep", binary: Optional[bool] = None, overwrite: bool = False,
                on_built: Optional[Callable[[], None]] = None, alpha: str = "mask",
                weapon: Optional["HeldWeapon"] = None) -> Dict[str, Any]:
    """Build and write ``path`` atomically (GLB unless it ends in ``.gltf``); returns stats.
    ``on_built()`` is called between building and writing (progress bars)."""
    path = Path(path)
    if binary is None:
        binary = path.suffix.lower() != ".gltf"
    build = build_gltf(character, clips, scale=scale, root_motion=root_motion, alpha=alpha, weapon=weapon)
    data = gltf_bytes(build, binary)
    if on_built is not None:
        on_built()
    _atomic.atomic_write_bytes(path, data, overwrite=overwrite)
    return {**build.stats, "bytes": len(data), "warnings": build.warnings, "path": str(path)}
