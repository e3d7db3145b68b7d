"""The weapon in an exported glTF: rigid textured meshes under the hand dummy nodes.

Per hand (``d_wpnR`` / ``d_wpnL``) one holder node ``weapon_R`` / ``weapon_L`` is a child
of the hand's node with the local rotation the remake gives it (``inverse(hand rest
rotation)``, :mod:`meteor_anim.play.weapons`) and no translation; under it one node per
``.des`` object (a mesh when drawn; ``visible=0`` helpers as empty nodes whose extras give
their box) at identity, and one node per dummy (``d_wpnRS``/``d_wpnRE`` ...) at its
floored ``.des`` placement.  The meshes are not skinned: they follow the hand through the
node tree, so every engine plays them with the skeleton's animations and no channel is
added.  Converted to glTF space by :mod:`meteor_anim.spaces`, like everything else.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np
import pygltflib as G

from ..errors import MeteorError
from ..model.weapon import GameModel, ModelMaterial, ModelPart
from ..play.weapons import HeldWeapon
from ..spaces import convert_directions, convert_positions, convert_rotations

__all__ = ["add_weapon", "add_model_meshes"]


def _q_gltf(q: np.ndarray) -> List[float]:
    g = np.asarray(convert_rotations(np.asarray(q, np.float64)[None], "native", "gltf"), np.float64)[0]
    g /= np.linalg.norm(g)
    return [float(g[1]), float(g[2]), float(g[3]), float(g[0])]


class _Parts:
    """The glTF writer's buffer helpers, handed in by :func:`meteor_anim.outputs.gltf.build_gltf`
    (this module is imported by it, so it does not import it back)."""

    accessor: Any = None
    texture_image: Any = None


def _model_material(gltf: G.GLTF2, blob: Any, mm: ModelMaterial, images: Dict[str, Optional[int]],
                    warnings: List[str], label: str) -> int:
    texture_image = _Parts.texture_image
    pbr = G.PbrMetallicRoughness(baseColorFactor=[1.0, 1.0, 1.0, float(min(max(mm.shader.opaque, 0.0), 1.0))],
                                 metallicFactor=0.0, roughnessFactor=1.0)
    if mm.texture and mm.texture_path is None:
        warnings.append(f"{label}: texture {mm.texture} not found; drawn without it (grey)")
        pbr.baseColorFactor = [0.6, 0.6, 0.6, pbr.baseColorFactor[3]]
    elif mm.texture_path is not None:
        key = str(mm.texture_path)
        if key not in images:
            try:
                data, mime = texture_image(Path(key))
            except (OSError, MeteorError) as e:
                warnings.append(f"{label}: texture {mm.texture}: {e}; drawn without it")
                images[key] = None
            else:
                vw = blob.view(data, name=Path(key).name)
                gltf.images.append(G.Image(name=Path(key).stem, mimeType=mime, bufferView=vw))
                if not gltf.samplers:
                    gltf.samplers.append(G.Sampler(magFilter=G.LINEAR, minFilter=G.LINEAR_MIPMAP_LINEAR,
                                                   wrapS=G.REPEAT, wrapT=G.REPEAT))
                gltf.textures.append(G.Texture(sampler=0, source=len(gltf.images) - 1, name=Path(key).stem))
                images[key] = len(gltf.textures) - 1
        if images.get(key) is not None:
            pbr.baseColorTexture = G.TextureInfo(index=images[key])
    mode = G.BLEND if pbr.baseColorFactor[3] < 1.0 else G.OPAQUE
    gltf.materials.append(G.Material(
        name=f"{label} {mm.texture or 'untextured'}", pbrMetallicRoughness=pbr, alphaMode=mode,
        doubleSided=bool(mm.shader.two_side),
        extras={"meteor_anim": {"texture": mm.texture, "mode": mm.shader.mode, "blend": mm.shader.blend}}))
    return len(gltf.materials) - 1


def _part_mesh(gltf: G.GLTF2, blob: Any, model: GameModel, part: ModelPart, scale: float,
               mat_cache: Dict[int, int], images: Dict[str, Optional[int]], warnings: List[str]) -> Optional[int]:
    _accessor = _Parts.accessor
    if not part.num_vertices or not len(part.triangles):
        return None
    pos = np.asarray(convert_positions(part.positions.astype(np.float64), "native", "gltf", scale), np.float32)
    nrm = np.asarray(convert_directions(part.normals.astype(np.float64), "native", "gltf"), np.float32)
    uv = part.uvs.astype(np.float32).copy()
    uv[:, 1] = 1.0 - uv[:, 1]        # bottom-left origin in the file (as .skc), top-left in glTF
    attrs: Dict[str, int] = {}
    for key, arr, atype, mm in (("POSITION", pos, G.VEC3, True), ("NORMAL", nrm, G.VEC3, False),
                                ("TEXCOORD_0", uv, G.VEC2, False)):
        vw = blob.view(np.ascontiguousarray(arr).tobytes(), G.ARRAY_BUFFER, f"{model.name}/{part.name} {key}")
        attrs[key] = _accessor(gltf, vw, arr, G.FLOAT, atype, minmax=mm)
    shaders = np.asarray(part.triangle_shaders, np.int64)
    n_sh = len(model.materials)
    shaders = np.where((shaders >= 0) & (shaders < n_sh), shaders, -1)
    prims = []
    for sh in sorted(set(shaders.tolist())):
        tri = np.ascontiguousarray(part.triangles[shaders == sh].astype(np.uint32).reshape(-1))
        vw = blob.view(tri.tobytes(), G.ELEMENT_ARRAY_BUFFER, f"{model.name}/{part.name} indices")
        acc = _accessor(gltf, vw, tri, G.UNSIGNED_INT, G.SCALAR)
        if sh not in mat_cache:
            if sh < 0:
                gltf.materials.append(G.Material(name=f"{model.name} untextured", pbrMetallicRoughness=G.PbrMetallicRoughness(
                    baseColorFactor=[0.6, 0.6, 0.6, 1.0], metallicFactor=0.0, roughnessFactor=1.0)))
                mat_cache[sh] = len(gltf.materials) - 1
            else:
                mat_cache[sh] = _model_material(gltf, blob, model.materials[sh], images, warnings, model.name)
        prims.append(G.Primitive(attributes=G.Attributes(**attrs), indices=acc, material=mat_cache[sh],
                                 mode=G.TRIANGLES))
    gltf.meshes.append(G.Mesh(name=f"{model.name}/{part.name}", primitives=prims))
    return len(gltf.meshes) - 1


def add_model_meshes(gltf: G.GLTF2, blob: Any, model: GameModel, scale: float, warnings: List[str],
                     images: Optional[Dict[str, Optional[int]]] = None) -> List[int]:
    """Nodes for a model's parts (meshes when drawn, empty nodes for helpers) and dummies,
    at their model-local placement; returns the new node indices (children of the caller's)."""
    images = {} if images is None else images
    mat_cache: Dict[int, int] = {}
    out: List[int] = []
    for part in model.parts:
        mesh = _part_mesh(gltf, blob, model, part, scale, mat_cache, images, warnings) if part.visible else None
        extras: Dict[str, Any] = {"kind": "weapon_part", "visible": part.visible, "hit_box": part.hit_box}
        b = part.bounds()
        if b is not None:
            lo = np.asarray(convert_positions(np.array(b, np.float64), "native", "gltf", scale))
            extras["box_min"] = [float(x) for x in lo.min(axis=0)]
            extras["box_max"] = [float(x) for x in lo.max(axis=0)]
        gltf.nodes.append(G.Node(name=f"{model.name}/{part.name}", mesh=mesh, extras=extras))
        out.append(len(gltf.nodes) - 1)
    for d in model.dummies:
        t = np.asarray(convert_positions(d.position.astype(np.float64)[None], "native", "gltf", scale))[0]
        gltf.nodes.append(G.Node(name=f"{model.name}/{d.name}", translation=[float(x) for x in t],
                                 rotation=_q_gltf(d.rotation), extras={"kind": "weapon_dummy"}))
        out.append(len(gltf.nodes) - 1)
    return out


def add_weapon(gltf: G.GLTF2, blob: Any, held: HeldWeapon, scale: float, warnings: List[str], *,
               accessor: Any, texture_image: Any) -> Dict[str, Any]:
    """Add the weapon's nodes under the hand nodes (skeleton node i = glTF node i);
    ``accessor``/``texture_image``: the writer's helpers."""
    _Parts.accessor, _Parts.texture_image = accessor, texture_image
    images: Dict[str, Optional[int]] = {}
    holders = []
    for i, (side, model) in enumerate(zip(held.sides, held.models)):
        kids = add_model_meshes(gltf, blob, model, scale, warnings, images)
        gltf.nodes.append(G.Node(name=f"weapon_{side}", rotation=_q_gltf(held.offsets[i]), children=kids,
                                 extras={"kind": "weapon", "model": model.name, "hand": side}))
        h = len(gltf.nodes) - 1
        hand = int(held.hand_nodes[i])
        gltf.nodes[hand].children = list(gltf.nodes[hand].children or []) + [h]
        holders.append(h)
    return {**held.weapon.describe(), "nodes": holders}
