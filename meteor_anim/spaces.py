"""The one place that converts between coordinate spaces.

Everything in meteor-anim stays in the files' own space until an output needs another;
then it comes here.  Nothing else in the project may flip axes or rescale units.

Spaces (``SPACES``):

``"native"``
    The files (3ds Max): right-handed, Z up, game units (a standing character is
    about 37 units tall).  Quaternions ``w x y z``, Hamilton product.
``"gltf"``
    Right-handed, Y up, metres.  A *proper rotation* of native, -90 degrees about X:
    ``(x, y, z) -> (x, z, -y)``, times a scale, :data:`DEFAULT_GLTF_SCALE` = 0.05 metres
    per game unit (37 units -> 1.85 m).
``"unity"``
    The seed article's left-handed, Y-up convention: the *mirror* ``(x, y, z) -> (x, z, y)``,
    quaternions ``(w, x, y, z) -> (w, -x, -z, -y)``; scale :data:`DEFAULT_UNITY_SCALE` = 1.
``"blender"``
    The Blender add-on's scene (``meteor_anim.blender``): Blender is right-handed and Z up
    like the files, so the axes stay; metres at the glTF scale (0.05 per game unit), which is
    also what Blender's glTF importer makes of an export (its Y-up to Z-up turn undoes ours).

Every space is ``p_space = s * A @ p_native`` for an orthogonal 3x3 ``A`` (the
:func:`basis` from native) and a length scale ``s``.  Converting ``src -> dst`` therefore is
``p_dst = (s_dst / s_src) * B @ p_src`` with ``B = A_dst @ A_src.T``; a rotation ``R``
becomes ``B R B.T`` (scale-free), i.e. for quaternions ``(w, P v)`` where ``P = det(B) B``
is the proper part of B (a mirror and its negation conjugate rotations alike).  Because
this is a similarity transform it commutes with forward kinematics: converting local
poses and then running ``local_to_model`` equals running it and converting the world
pose.  A mirror (``det B = -1``) reverses triangle winding; :func:`convert_triangles`
undoes that so front faces stay front faces.

``scale`` arguments: ``None`` uses each space's default; a float is the units-per-game-unit
of whichever side is not native (``convert_positions(p, "native", "gltf", 0.1)`` and back with
the same 0.1 is the identity); a ``(src_scale, dst_scale)`` pair sets both explicitly
(needed between two non-native spaces).
"""
from __future__ import annotations

from typing import Dict, Optional, Sequence, Tuple, Union, cast

import numpy as np

__all__ = ["SPACES", "DEFAULT_GLTF_SCALE", "DEFAULT_UNITY_SCALE", "DEFAULT_SCALES", "basis", "flips_handedness",
           "length_factor", "convert_positions", "convert_directions", "convert_rotations", "convert_matrices",
           "convert_pose", "convert_triangles", "convert_mesh", "check_space"]

SPACES: Tuple[str, ...] = ("native", "gltf", "unity", "blender")

#: metres per game unit for glTF: a standing character (~37 units) becomes ~1.85 m
DEFAULT_GLTF_SCALE = 0.05
#: Unity units per game unit (the article keeps game units)
DEFAULT_UNITY_SCALE = 1.0
DEFAULT_SCALES: Dict[str, float] = {"native": 1.0, "gltf": DEFAULT_GLTF_SCALE, "unity": DEFAULT_UNITY_SCALE,
                                    "blender": DEFAULT_GLTF_SCALE}

# A: native -> space, p_space = s * A @ p_native
_FROM_NATIVE: Dict[str, np.ndarray] = {
    "native": np.eye(3),
    "gltf": np.array([[1.0, 0.0, 0.0],
                      [0.0, 0.0, 1.0],
                      [0.0, -1.0, 0.0]]),   # (x, y, z) -> (x, z, -y): -90 deg about X
    "unity": np.array([[1.0, 0.0, 0.0],
                       [0.0, 0.0, 1.0],
                       [0.0, 1.0, 0.0]]),   # (x, y, z) -> (x, z, y): a mirror
    "blender": np.eye(3),                   # Z up, right-handed, like the files
}

ScaleArg = Union[None, float, Tuple[float, float], Sequence[float]]


def check_space(name: str) -> str:
    """``name`` if it is a known space, else ValueError naming the valid ones."""
    if name not in _FROM_NATIVE:
        raise ValueError(f"unknown space {name!r}; valid spaces: {', '.join(SPACES)}")
    return name


def basis(src: str, dst: str) -> np.ndarray:
    """3x3 orthogonal matrix ``B`` with ``direction_dst = B @ direction_src`` (float64)."""
    return _FROM_NATIVE[check_space(dst)] @ _FROM_NATIVE[check_space(src)].T


def flips_handedness(src: str, dst: str) -> bool:
    """True when ``src -> dst`` is a mirror (determinant -1): triangle winding must be reversed."""
    return bool(np.linalg.det(basis(src, dst)) < 0)


def _scales(src: str, dst: str, scale: ScaleArg) -> Tuple[float, float]:
    check_space(src)
    check_space(dst)
    if scale is None:
        return DEFAULT_SCALES[src], DEFAULT_SCALES[dst]
    if isinstance(scale, (tuple, list, np.ndarray)):
        if len(scale) != 2:
            raise ValueError(f"scale must be a float or a (src_scale, dst_scale) pair, got {scale!r}")
        s_src, s_dst = float(scale[0]), float(scale[1])
    else:
        f = float(cast(float, scale))    # pairs were handled above
        if src == "native" and dst != "native":
            s_src, s_dst = 1.0, f
        elif dst == "native" and src != "native":
            s_src, s_dst = f, 1.0
        elif src == dst:
            s_src = s_dst = f
        else:
            raise ValueError(f"converting {src} -> {dst}: a single scale is ambiguous; "
                             "pass (src_scale, dst_scale) in units per game unit")
    for s in (s_src, s_dst):
        if not (np.isfinite(s) and s > 0):
            raise ValueError(f"scale must be finite and > 0, got {scale!r}")
    return s_src, s_dst


def length_factor(src: str, dst: str, scale: ScaleArg = None) -> float:
    """How much lengths grow from ``src`` to ``dst`` (``s_dst / s_src``)."""
    s_src, s_dst = _scales(src, dst, scale)
    return s_dst / s_src


def _float(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    return a if a.dtype.kind == "f" else a.astype(np.float64)


def _apply(b: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``b @ v`` over the last axis, in v's float dtype (B is a signed permutation: exact)."""
    return np.einsum("ij,...j->...i", b.astype(v.dtype), v)


def convert_positions(p: np.ndarray, src: str, dst: str, scale: ScaleArg = None) -> np.ndarray:
    """Points ``(..., 3)``: rotated/mirrored and scaled."""
    p = _float(p)
    if p.shape[-1:] != (3,):
        raise ValueError(f"positions must have shape (..., 3), got {p.shape}")
    f = length_factor(src, dst, scale)
    out = _apply(basis(src, dst), p)
    return out * out.dtype.type(f) if f != 1.0 else out


def convert_directions(v: np.ndarray, src: str, dst: str) -> np.ndarray:
    """Directions and normals ``(..., 3)``: rotated/mirrored, never scaled."""
    v = _float(v)
    if v.shape[-1:] != (3,):
        raise ValueError(f"directions must have shape (..., 3), got {v.shape}")
    return _apply(basis(src, dst), v)


def convert_rotations(q: np.ndarray, src: str, dst: str) -> np.ndarray:
    """Quaternions ``(..., 4)`` (w x y z): ``R -> B R B^T``, i.e. ``(w, v) -> (w, P v)``.

    ``P = det(B) B`` is the proper rotation that conjugates like ``B``; for the Unity
    mirror this is the article's ``(w, -x, -z, -y)``."""
    q = _float(q)
    if q.shape[-1:] != (4,):
        raise ValueError(f"rotations must have shape (..., 4) (w x y z), got {q.shape}")
    b = basis(src, dst)
    p = np.linalg.det(b) * b
    out = np.empty_like(q)
    out[..., 0] = q[..., 0]
    out[..., 1:] = _apply(p, q[..., 1:])
    return out


def convert_matrices(m: np.ndarray, src: str, dst: str, scale: ScaleArg = None) -> np.ndarray:
    """Affine 4x4 transforms ``(..., 4, 4)`` (column vectors): ``S M S^-1`` with ``S = [f B, 0; 0, 1]``.

    The 3x3 part becomes ``B R B^T`` and the translation ``f B t``; a conversion's scale
    does not leak into the rotation part."""
    m = _float(m)
    if m.shape[-2:] != (4, 4):
        raise ValueError(f"matrices must have shape (..., 4, 4), got {m.shape}")
    b = basis(src, dst).astype(m.dtype)
    f = m.dtype.type(length_factor(src, dst, scale))
    out = np.array(m, copy=True)
    out[..., :3, :3] = b @ m[..., :3, :3] @ b.T
    out[..., :3, 3] = f * _apply(b, m[..., :3, 3])
    out[..., 3, :3] = m[..., 3, :3] @ b.T / f
    return out


def convert_pose(rot: np.ndarray, pos: np.ndarray, src: str, dst: str,
                 scale: ScaleArg = None) -> Tuple[np.ndarray, np.ndarray]:
    """A pose (local or world): rotations ``(..., 4)`` and positions/translations ``(..., 3)``."""
    return convert_rotations(rot, src, dst), convert_positions(pos, src, dst, scale)


def convert_triangles(triangles: np.ndarray, src: str, dst: str) -> np.ndarray:
    """Triangles ``(T, 3)`` vertex indices: winding reversed when the conversion mirrors.

    A mirror turns counter-clockwise faces clockwise, so front faces would render as
    back faces; swapping two corners restores the winding (same vertices, new order)."""
    tri = np.asarray(triangles)
    if tri.ndim != 2 or tri.shape[1] != 3:
        raise ValueError(f"triangles must have shape (T, 3), got {tri.shape}")
    return tri[:, [0, 2, 1]] if flips_handedness(src, dst) else tri.copy()


def convert_mesh(positions: np.ndarray, normals: Optional[np.ndarray], triangles: Optional[np.ndarray],
                 src: str, dst: str, scale: ScaleArg = None
                 ) -> Tuple[np.ndarray, Optional[np.ndarray], Optional[np.ndarray]]:
    """Positions (scaled), normals (rotated/mirrored, never scaled) and triangles (kept front-facing)."""
    pos = convert_positions(positions, src, dst, scale)
    nrm = None
    if normals is not None:
        nrm = convert_directions(normals, src, dst)
    tri = None if triangles is None else convert_triangles(triangles, src, dst)
    return pos, nrm, tri
