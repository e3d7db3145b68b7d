"""The skinned mesh as the runtime and exporters want it.

Built from an ``.skc`` skin: positions, computed normals (the files store none), UVs,
influences remapped from ``.bnc`` bone indices to skeleton node indices with weights
normalised, and materials with their texture resolved to a file on disk.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, List, Optional, Tuple

import numpy as np

from ..errors import FormatError
from ..formats.skc import Material, SkcFile, check_bones
from ..runtime.skin import SkinWeights, prepare_weights
from .skeleton import Skeleton


@dataclass(eq=False)
class MeshMaterial:
    """A ``.skc`` material plus the texture file found for it (None: no texture / not found)."""

    material: Material
    texture_path: Optional[Path]

    @property
    def alpha_blend(self) -> bool:
        return self.material.option.upper() == "ALPHA"

    @property
    def double_sided(self) -> bool:
        return bool(self.material.two_side)


@dataclass(eq=False)
class Mesh:
    positions: np.ndarray           # (V,3) float32, native space
    normals: np.ndarray             # (V,3) float32
    uvs: np.ndarray                 # (V,2) float32 as in the file
    joints: np.ndarray              # (V,K) int32 skeleton node indices
    weights: np.ndarray             # (V,K) float32, rows sum to 1
    triangles: np.ndarray           # (T,3) int32
    triangle_materials: np.ndarray  # (T,) int32
    materials: List[MeshMaterial]
    _influences: Optional[SkinWeights] = field(default=None, repr=False)
    #: the file's skins in merge order, (name, vertices, triangles, materials) each, and its
    #: header lines: what a mesh sent back needs to be the same .skc (inputs.mesh)
    skins: List[Tuple[str, int, int, int]] = field(default_factory=list)
    header: List[str] = field(default_factory=list)

    @property
    def influences(self) -> SkinWeights:
        """Joints and weights prepared once for the skin job (by :func:`build_mesh`, or here
        on first use for a mesh made by hand)."""
        if self._influences is None:
            self._influences = prepare_weights(self.joints, self.weights)
        return self._influences

    @property
    def num_vertices(self) -> int:
        return len(self.positions)

    @property
    def max_influences(self) -> int:
        return self.joints.shape[1]


def vertex_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals; vertices on no triangle get +Z."""
    p = positions.astype(np.float64)
    tri = triangles.astype(np.int64)
    n = np.zeros_like(p)
    if len(tri):
        fn = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
        for j in range(3):
            np.add.at(n, tri[:, j], fn)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    out = np.where(ln > 1e-12, n / np.where(ln > 1e-12, ln, 1), np.array([0.0, 0.0, 1.0]))
    return out.astype(np.float32)


def build_mesh(skc: SkcFile, skeleton: Skeleton, resolve_texture: Callable[[str], Optional[Path]],
               path: Optional[Path] = None) -> Mesh:
    """Merge the file's skins into one mesh bound to ``skeleton``."""
    check_bones(skc, skeleton.num_bones, path)
    skins = skc.skins
    if not skins:
        raise FormatError("mesh file holds no skin", path)
    k = max(max(1, s.max_influences) for s in skins)
    pos, uv, jn, wt, tri, tmat = [], [], [], [], [], []
    mats: List[MeshMaterial] = []
    v0 = m0 = 0
    for s in skins:
        n = s.num_vertices
        j = np.zeros((n, k), np.int64)
        w = np.zeros((n, k), np.float64)
        kk = s.influence_bones.shape[1]
        j[:, :kk] = s.influence_bones
        w[:, :kk] = s.influence_weights
        pos.append(s.vertices)
        uv.append(s.uvs)
        jn.append(j)
        wt.append(w)
        tri.append(s.triangles.astype(np.int64) + v0)
        tmat.append(s.triangle_materials.astype(np.int64) + m0)
        mats.extend(MeshMaterial(m, resolve_texture(m.texture) if m.has_texture else None) for m in s.materials)
        v0 += n
        m0 += len(s.materials)
    positions = np.concatenate(pos).astype(np.float32)
    joints_file = np.concatenate(jn)
    joints = skeleton.bone_nodes[joints_file] if skeleton.num_bones else joints_file
    influences = prepare_weights(joints, np.concatenate(wt))    # normalised here, once
    triangles = np.concatenate(tri).astype(np.int32)
    return Mesh(positions, vertex_normals(positions, triangles), np.concatenate(uv).astype(np.float32),
                joints.astype(np.int32), influences.weights, triangles,
                np.concatenate(tmat).astype(np.int32), mats, influences,
                [(s.name, s.num_vertices, s.num_triangles, len(s.materials)) for s in skins], list(skc.header))
