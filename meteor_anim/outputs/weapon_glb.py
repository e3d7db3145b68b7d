"""A weapon (or scene object) alone as a GLB: what the viewer loads to put a weapon in the
hands of the character it shows, and to show an object on its own.

The scene holds one group per hand, ``weapon_R`` / ``weapon_L`` at identity (the page puts it
under the hand with the holder's rotation, :mod:`meteor_anim.play.weapons`), each with its
parts (meshes; helpers as empty nodes) and dummies, as in an exported character
(:mod:`.weapon_gltf`).  A scene object is one group ``object``.
"""
from __future__ import annotations

from typing import List, Optional

import pygltflib as G

from ..model.weapon import GameModel, Weapon
from ..spaces import DEFAULT_GLTF_SCALE
from .gltf import GENERATOR, GltfBuild, _accessor, _Blob, gltf_bytes, texture_image
from .weapon_gltf import _Parts, add_model_meshes

__all__ = ["weapon_glb", "model_glb"]


def _document(groups: List[tuple], scale: float) -> bytes:
    gltf = G.GLTF2(asset=G.Asset(generator=GENERATOR, version="2.0"))
    blob = _Blob(gltf)
    _Parts.accessor, _Parts.texture_image = _accessor, texture_image
    warnings: List[str] = []
    roots = []
    images: dict = {}
    for name, model, extras in groups:
        kids = add_model_meshes(gltf, blob, model, scale, warnings, images)
        gltf.nodes.append(G.Node(name=name, children=kids, extras=extras))
        roots.append(len(gltf.nodes) - 1)
    gltf.scenes.append(G.Scene(name="weapon", nodes=roots, extras={"meteor_anim": {"warnings": warnings}}))
    gltf.scene = 0
    data = blob.bytes()
    gltf.buffers.append(G.Buffer(byteLength=len(data)))
    return gltf_bytes(GltfBuild(gltf, data, warnings, {}), binary=True)


def weapon_glb(weapon: Weapon, scale: Optional[float] = None) -> bytes:
    """The weapon's models as a GLB, one group ``weapon_R`` / ``weapon_L`` per hand."""
    s = float(DEFAULT_GLTF_SCALE if scale is None else scale)
    return _document([(f"weapon_{side}", m, {"kind": "weapon", "model": m.name, "hand": side})
                      for side, m in weapon.hands()], s)


def model_glb(model: GameModel, scale: Optional[float] = None) -> bytes:
    """One model (a scene object such as ``BBox01``) as a GLB, under a group ``object``."""
    s = float(DEFAULT_GLTF_SCALE if scale is None else scale)
    return _document([("object", model, {"kind": "object", "model": model.name})], s)
