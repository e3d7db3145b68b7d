"""A skinned mesh made elsewhere (a glTF/GLB, the Blender add-on's mesh) into a ``.skc``.

:func:`build_skc` is the one place that turns arrays in native space into the game's
skins: vertices, UVs (the ``.skc``'s bottom-left origin), triangles with their material,
and influences on the skeleton's bones, at most :data:`GAME_MAX_INFLUENCES` a vertex
(the smallest dropped, the rest renormalised, with a note saying how many vertices lost
weight).  The ``.skc`` stores no normals; the game and this project compute them from
the triangles.  Values are rounded to the file's decimals when they are that close to them
(a GLB keeps float32), so an exported mesh comes back as the numbers it was.

``meteor-anim import-mesh`` is :func:`.gltf_mesh.import_mesh_files`: it reads the mesh,
builds the ``.skc`` here, checks it reads back and writes it atomically.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from ..errors import FormatError, MeteorError, OutputError
from ..formats.skc import MAX_INFLUENCES, Material, SkcFile, Skin
from ..formats.skc_json import material_from_dict, material_to_dict
from ..model.skeleton import Skeleton

__all__ = ["GAME_MAX_INFLUENCES", "MeshArrays", "SkinLayout", "build_skc",
           "material_from_dict", "material_to_dict"]

#: The most influences a vertex of the game's meshes has: "Influence counts up to 5 per
#: vertex occur in the game's meshes" (shared/docs/format-notes.md, line 91; docs/formats.md
#: section 6).  The shipped p0*/p1* use 3 and 4.
GAME_MAX_INFLUENCES = 5
#: decimals the game's files write (docs/formats.md section 5, "Exact layout")
_POS_DECIMALS, _UV_DECIMALS, _WEIGHT_DECIMALS = 5, 3, 5
#: a value this close to its rounding to the file's decimals is written rounded
_SNAP = 1e-5
#: the header the game's exporter writes (every shipped mesh has it)
DEFAULT_HEADER = ["# Character Skin Export for Interserv", "#\t\t\t\tPerng Kuo-Luen"]


@dataclass
class SkinLayout:
    """How a merged mesh splits into the ``.skc``'s skins: name and counts of each, in
    order (vertices, triangles and materials are contiguous per skin, as
    :func:`meteor_anim.model.mesh.build_mesh` merges them)."""

    name: str
    vertices: int
    triangles: int
    materials: int


@dataclass(eq=False)
class MeshArrays:
    """A mesh in native space, game units, ready for :func:`build_skc`."""

    positions: np.ndarray            # (V,3)
    uvs: np.ndarray                  # (V,2), bottom-left origin (the .skc's)
    triangles: np.ndarray            # (T,3)
    triangle_materials: np.ndarray   # (T,)
    joints: np.ndarray               # (V,K) skeleton node indices
    weights: np.ndarray              # (V,K)
    materials: List[Material]
    skins: Optional[List[SkinLayout]] = None
    header: Optional[List[str]] = None
    notes: List[str] = field(default_factory=list)


def _snap(a: np.ndarray, decimals: int) -> np.ndarray:
    """Values within :data:`_SNAP` of their rounding to ``decimals`` rounded, others kept."""
    a = np.asarray(a, np.float64)
    r = np.round(a, decimals)
    return np.where(np.abs(a - r) <= _SNAP, r, a)


def _bone_index(skeleton: Skeleton) -> np.ndarray:
    """(N,) node -> .bnc bone index, -1 for dummies."""
    out = -np.ones(skeleton.num_nodes, np.int64)
    out[skeleton.bone_nodes] = np.arange(skeleton.num_bones)
    return out


def _influences(skeleton: Skeleton, joints: np.ndarray, weights: np.ndarray, max_influences: int, where: str
                ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, List[str]]:
    """(counts (V,), bones (V,K), weights (V,K), notes): duplicates merged, zeros dropped,
    sorted by weight, at most ``max_influences``, renormalised, rounded to 5 decimals with
    the rounding put on the largest weight (rows sum to 1 as in the game's files)."""
    v = len(joints)
    j = np.asarray(joints, np.int64).reshape(v, -1)
    w = np.asarray(weights, np.float64).reshape(v, -1)
    if j.shape != w.shape:
        raise MeteorError(f"{where}: joints {j.shape} and weights {w.shape} differ")
    if not np.isfinite(w).all():
        raise MeteorError(f"{where}: vertex {int(np.argmin(np.isfinite(w).all(axis=1)))} has a weight that is not a number")
    w = np.where(w > 0, w, 0.0)
    n = skeleton.num_nodes
    bad = (w > 0) & ((j < 0) | (j >= n))
    if bad.any():
        raise MeteorError(f"{where}: vertex {int(np.argmax(bad.any(axis=1)))} is weighted to a joint that is not "
                          f"a node of the skeleton")
    bones = _bone_index(skeleton)[np.clip(j, 0, n - 1)]
    dummy = (w > 0) & (bones < 0)
    if dummy.any():
        k = int(np.argmax(dummy.any(axis=1)))
        node = skeleton.names[int(j[k][dummy[k]][0])]
        raise MeteorError(f"{where}: vertex {k} is weighted to {node!r}, a dummy; the game skins to bones only")
    k = j.shape[1]
    for a in range(k):
        for b in range(a + 1, k):
            same = (bones[:, b] == bones[:, a]) & (w[:, b] > 0) & (w[:, a] > 0)
            if same.any():
                w[same, a] += w[same, b]
                w[same, b] = 0.0
    order = np.argsort(-w, axis=1, kind="stable")
    bones = np.take_along_axis(bones, order, axis=1)
    w = np.take_along_axis(w, order, axis=1)
    counts = (w > 0).sum(axis=1)
    if v and counts.min() == 0:
        raise MeteorError(f"{where}: vertex {int(np.argmin(counts))} has no weight on any bone of the skeleton")
    notes: List[str] = []
    over = counts > max_influences
    if over.any():
        lost = w[:, max_influences:].sum(axis=1)[over]
        notes.append(f"{where}: {int(over.sum())} vertices had more than {max_influences} influences (the game's "
                     f"most); the smallest were dropped (up to {float(lost.max()):.4f} of a vertex's weight) and "
                     "the rest renormalised")
        counts = np.minimum(counts, max_influences)
    kk = int(max(1, counts.max())) if v else 1
    bones, w = bones[:, :kk], w[:, :kk]
    w = np.where(np.arange(kk)[None] < counts[:, None], w, 0.0)
    w = w / w.sum(axis=1, keepdims=True).clip(1e-300)
    w = np.round(w, _WEIGHT_DECIMALS)
    w[:, 0] = np.round(w[:, 0] + (1.0 - w.sum(axis=1)), _WEIGHT_DECIMALS)
    bones = np.where(w > 0, bones, 0)
    counts = np.maximum((w > 0).sum(axis=1), 1)
    return counts.astype(np.int32), bones.astype(np.int32), w, notes


def build_skc(skeleton: Skeleton, mesh: MeshArrays, *, max_influences: int = GAME_MAX_INFLUENCES,
              where: str = "mesh") -> Tuple[SkcFile, List[str]]:
    """The ``.skc`` of ``mesh`` bound to ``skeleton`` and the notes (weights dropped)."""
    if not 1 <= int(max_influences) <= MAX_INFLUENCES:
        raise MeteorError(f"max influences {max_influences} is outside 1..{MAX_INFLUENCES}")
    pos = np.asarray(mesh.positions, np.float64).reshape(-1, 3)
    v = len(pos)
    uv = np.asarray(mesh.uvs, np.float64).reshape(-1, 2)
    tri = np.asarray(mesh.triangles, np.int64).reshape(-1, 3)
    tm = np.asarray(mesh.triangle_materials, np.int64).reshape(-1)
    if v == 0 or len(tri) == 0:
        raise MeteorError(f"{where}: the mesh has no {'vertices' if v == 0 else 'triangles'}")
    if len(uv) != v or len(tm) != len(tri):
        raise MeteorError(f"{where}: {v} vertices but {len(uv)} UVs, {len(tri)} triangles but {len(tm)} materials")
    if not (np.isfinite(pos).all() and np.isfinite(uv).all()) or np.abs(pos).max() > 1e9:
        raise MeteorError(f"{where}: positions or UVs are not finite numbers")
    if tri.min() < 0 or tri.max() >= v:
        raise MeteorError(f"{where}: a triangle names vertex {int(tri.max())}; the mesh has {v}")
    mats = list(mesh.materials) or [Material("NULL")]
    if tm.min() < 0 or tm.max() >= len(mats):
        raise MeteorError(f"{where}: a triangle uses material {int(tm.max())}; the mesh has {len(mats)}")
    counts, bones, w, notes = _influences(skeleton, mesh.joints, mesh.weights, int(max_influences), where)
    notes = list(mesh.notes) + notes
    layout = mesh.skins
    if layout is not None and (sum(s.vertices for s in layout) != v or sum(s.triangles for s in layout) != len(tri)
                               or sum(s.materials for s in layout) != len(mats)):
        notes.append(f"{where}: the mesh no longer matches its {len(layout)} recorded skins (edited); written as one")
        layout = None
    if layout is None:
        layout = [SkinLayout("S_01", v, len(tri), len(mats))]
    pos = _snap(pos, _POS_DECIMALS)
    uv = _snap(uv, _UV_DECIMALS)
    skins: List[Skin] = []
    v0 = t0 = m0 = 0
    for s in layout:
        vs, ts, ms = slice(v0, v0 + s.vertices), slice(t0, t0 + s.triangles), slice(m0, m0 + s.materials)
        t = tri[ts] - v0
        tmat = tm[ts] - m0
        if len(t) and (t.min() < 0 or t.max() >= s.vertices or tmat.min() < 0 or tmat.max() >= s.materials):
            notes.append(f"{where}: a triangle crosses its recorded skin (edited); written as one skin")
            return build_skc(skeleton, MeshArrays(mesh.positions, mesh.uvs, mesh.triangles, mesh.triangle_materials,
                                                  mesh.joints, mesh.weights, mesh.materials, None, mesh.header),
                             max_influences=max_influences, where=where)
        skins.append(Skin(s.name, mats[ms], pos[vs], uv[vs], counts[vs], bones[vs], w[vs], t, tmat))
        v0, t0, m0 = v0 + s.vertices, t0 + s.triangles, m0 + s.materials
    header = DEFAULT_HEADER if mesh.header is None else list(mesh.header)
    return SkcFile(skins, header=header), notes
