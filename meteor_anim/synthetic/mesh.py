"""The sample character's skinned mesh and its generated texture.

One low-poly prism per body segment (joint to child joint), CCW-outward triangles like
the game's meshes, each ring weighted between the segment's bone and its neighbour so
joints bend smoothly (two influences per vertex).  The texture is a 64x64 TGA of colour
bands (skin, cloth, trousers, boots) with a checker so twisting is visible.
"""
from __future__ import annotations

import io
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..formats.skc import Material, SkcFile, Skin
from .skeleton import PARENTS, SampleSkeleton

#: File name of the texture, as the .skc names it.
TEXTURE_NAME = "sample01.tga"
TEXTURE_SIZE = 64

#: (bone, end node or None for "along the parent", radius at start, radius at end, band)
_SEGMENTS: Tuple[Tuple[str, Optional[str], float, float, str], ...] = (
    ("bad_Pelvis", "bau_Spine", 3.0, 3.2, "trousers"),
    ("bau_Spine", "bau_Spine1", 3.2, 3.4, "cloth"),
    ("bau_Spine1", "bau_Neck", 3.4, 2.6, "cloth"),
    ("bau_Neck", "bau_Head", 1.0, 1.1, "skin"),
    ("bau_Head", "d_top", 2.0, 1.6, "skin"),
    ("bad_L_Thigh", "bad_L_Calf", 1.9, 1.5, "trousers"), ("bad_R_Thigh", "bad_R_Calf", 1.9, 1.5, "trousers"),
    ("bad_L_Calf", "bad_L_Foot", 1.5, 1.1, "trousers"), ("bad_R_Calf", "bad_R_Foot", 1.5, 1.1, "trousers"),
    ("bad_L_Foot", "bbd_L_Toe0", 1.1, 0.9, "boots"), ("bad_R_Foot", "bbd_R_Toe0", 1.1, 0.9, "boots"),
    ("bbd_L_Toe0", None, 0.9, 0.6, "boots"), ("bbd_R_Toe0", None, 0.9, 0.6, "boots"),
    ("bau_L_Clavicle", "bau_L_UpperArm", 1.2, 1.2, "cloth"), ("bau_R_Clavicle", "bau_R_UpperArm", 1.2, 1.2, "cloth"),
    ("bau_L_UpperArm", "bau_L_Forearm", 1.2, 1.0, "cloth"), ("bau_R_UpperArm", "bau_R_Forearm", 1.2, 1.0, "cloth"),
    ("bau_L_Forearm", "bau_L_Hand", 1.0, 0.8, "skin"), ("bau_R_Forearm", "bau_R_Hand", 1.0, 0.8, "skin"),
    ("bau_L_Hand", "bbu_L_Finger1", 0.8, 0.7, "skin"), ("bau_R_Hand", "bbu_R_Finger1", 0.8, 0.7, "skin"),
    ("bbu_L_Finger1", "bbu_L_Finger11", 0.6, 0.5, "skin"), ("bbu_R_Finger1", "bbu_R_Finger11", 0.6, 0.5, "skin"),
    ("bbu_L_Finger11", None, 0.5, 0.3, "skin"), ("bbu_R_Finger11", None, 0.5, 0.3, "skin"),
    ("bbu_L_Finger0", "bbu_L_Finger01", 0.4, 0.35, "skin"), ("bbu_R_Finger0", "bbu_R_Finger01", 0.4, 0.35, "skin"),
)
#: Vertical texture band (v range) of each material region.
_BANDS = {"skin": (0.0, 0.25), "cloth": (0.25, 0.5), "trousers": (0.5, 0.75), "boots": (0.75, 1.0)}
_SIDES = 6


def _ring_frame(axis: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to ``axis`` (right-handed with it)."""
    ref = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([0.0, -1.0, 0.0])
    u = np.cross(axis, ref)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    return u, v


def _bone_parent(name: str) -> Optional[str]:
    p = PARENTS[name]
    return p if p is not None and not p.startswith("d_") else None


def _first_bone_child(sk: SampleSkeleton, name: str, end: Optional[str]) -> Optional[str]:
    if end is not None and not end.startswith("d_"):
        return end
    return None


def build_skin(sk: SampleSkeleton) -> Skin:
    """Vertices (T-pose, native space), UVs, two influences per vertex, triangles."""
    wp = sk.world_pos
    verts: List[np.ndarray] = []
    uvs: List[Tuple[float, float]] = []
    infl: List[List[Tuple[int, float]]] = []
    tris: List[Tuple[int, int, int]] = []
    for bone, end, r0, r1, band in _SEGMENTS:
        i = sk.index(bone)
        a = wp[i]
        if end is None:
            par = PARENTS[bone]
            assert par is not None
            d = wp[i] - wp[sk.index(par)]
            b = a + 0.6 * d
        else:
            b = wp[sk.index(end)]
        axis = (b - a) / np.linalg.norm(b - a)
        u, v = _ring_frame(axis)
        par_bone = _bone_parent(bone)
        child = _first_bone_child(sk, bone, end)
        w_start = [(i, 0.6), (sk.index(par_bone), 0.4)] if par_bone else [(i, 1.0)]
        w_end = [(i, 0.7), (sk.index(child), 0.3)] if child else [(i, 1.0)]
        v0, v1 = _BANDS[band]
        base = len(verts)
        for ring, (c, r, w, tv) in enumerate(((a, r0, w_start, v0 + 0.02), (b, r1, w_end, v1 - 0.02))):
            for k in range(_SIDES):
                ang = 2 * np.pi * k / _SIDES
                verts.append(c + r * (np.cos(ang) * u + np.sin(ang) * v))
                uvs.append(((k + 0.5) / _SIDES, tv))
                infl.append(w)
        verts.append(a - 0.3 * r0 * axis)                # cap centres, slightly outside
        uvs.append((0.5, v0 + 0.02))
        infl.append(w_start)
        verts.append(b + 0.3 * r1 * axis)
        uvs.append((0.5, v1 - 0.02))
        infl.append(w_end)
        cap0, cap1 = base + 2 * _SIDES, base + 2 * _SIDES + 1
        for k in range(_SIDES):
            k1 = (k + 1) % _SIDES
            a0, a1, b0, b1 = base + k, base + k1, base + _SIDES + k, base + _SIDES + k1
            # (u, v, axis) is right-handed: CCW seen from outside is a0 -> a1 -> b1
            tris += [(a0, a1, b1), (a0, b1, b0), (cap0, a1, a0), (cap1, b0, b1)]
    n = len(verts)
    k = max(len(w) for w in infl)
    bones = np.zeros((n, k), np.int32)
    weights = np.zeros((n, k), np.float64)
    for j, w in enumerate(infl):
        for m, (bi, wt) in enumerate(w):
            bones[j, m], weights[j, m] = bi, wt
    mat = Material(TEXTURE_NAME, option="NONE", two_side=False)
    return Skin("sample_body", [mat], np.round(np.array(verts), 5) + 0.0, np.round(np.array(uvs), 3) + 0.0,
                np.array([len(w) for w in infl], np.int32), bones, weights,
                np.array(tris, np.int32), np.zeros(len(tris), np.int32))


def build_skc(sk: SampleSkeleton) -> SkcFile:
    return SkcFile([build_skin(sk)], header=["# meteor-anim sample character (generated; not game data)"],
                   static_count=1, dynamic_count=0)


def texture_bytes(seed: int = 0) -> bytes:
    """A 64x64 RGB TGA: four colour bands (skin, cloth, trousers, boots), each with a
    checker of two shades and a seam line, colours drawn from ``seed``."""
    from PIL import Image

    rng = np.random.default_rng([seed, 2])
    base: Dict[str, np.ndarray] = {
        "skin": np.array([224, 182, 150]),
        "cloth": rng.integers(40, 200, 3),
        "trousers": rng.integers(30, 120, 3),
        "boots": np.array([70, 50, 35]),
    }
    s = TEXTURE_SIZE
    img = np.zeros((s, s, 3), np.uint8)
    yy, xx = np.mgrid[0:s, 0:s]
    checker = ((xx // 8 + yy // 8) % 2).astype(bool)
    for name, (v0, v1) in _BANDS.items():
        # v = 0 is the bottom row of the image (the game's UVs are not flipped)
        rows = (yy >= int(round((1 - v1) * s))) & (yy < int(round((1 - v0) * s)))
        c = base[name].astype(np.int64)
        img[rows & checker] = np.clip(c, 0, 255)
        img[rows & ~checker] = np.clip(c * 4 // 5, 0, 255)
    img[:, :2] = (20, 20, 20)                       # a seam along u = 0, where rings close
    buf = io.BytesIO()
    Image.fromarray(img, "RGB").save(buf, format="TGA")
    return buf.getvalue()
