"""The sample character's generated weapon: a sword in all three weapon formats.

``weapon_files(seed)`` returns the bytes of ``weapons/w0_90.gmb``, ``weapons/w0_90.gmc``
(the text copy the game would prefer), ``weapons/w0_90.des`` and its texture, written by
the project's own writers.  Like the game's weapons (``w1_5``: the blade along +Y, ``w7_15``
along -Y), the model is drawn in the holder's frame: the grip at the origin, the blade
along -Y (the character's forward in the T-pose), a hidden hit box ``atBox``
(``visible=0``) around the blade and the trail dummies ``d_wpnRS`` (blade root) and
``d_wpnRE`` (tip).  Type 0 (sword) by its name; 90 is no sword of the game's table, so
the sample never poses as a game weapon.
"""
from __future__ import annotations

import io
from typing import Dict, List, Tuple

import numpy as np

from ..formats import des as des_fmt, gmb as gmb_fmt, gmc as gmc_fmt
from ..formats._geometry import GeoObject, Shader

__all__ = ["SAMPLE_WEAPON", "WEAPON_TEXTURE", "BLADE", "TRAIL", "weapon_files", "build_weapon"]

#: The sample weapon's model name (``meteor-anim export SAMPLE --weapon w0_90``).
SAMPLE_WEAPON = "w0_90"
WEAPON_TEXTURE = "w0_90.tga"
#: Blade from its root (y = -3) to its tip (y = -27), native units in the holder's frame.
BLADE = (-3.0, -27.0)
#: (d_wpnRS, d_wpnRE) positions: where the trail starts and ends.
TRAIL = ((0.0, -4.0, 0.0), (0.0, -26.0, 0.0))

#: (name, lo corner, hi corner, v band) of the boxes the sword is made of (tip separate)
_BOXES = (("grip", (-0.35, -0.6, -0.35), (0.35, 3.0, 0.35), (0.0, 0.3)),
          ("guard", (-1.8, -1.2, -0.45), (1.8, -0.6, 0.45), (0.3, 0.5)),
          ("blade", (-0.7, BLADE[1] + 2.5, -0.12), (0.7, BLADE[0] + 1.8, 0.12), (0.5, 1.0)))


def _box(lo, hi, v0: float, v1: float, base: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """8 corners, 12 CCW-outward triangles, uvs along the box's y."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    pos = lo + c * (hi - lo)
    uv = np.stack([c[:, 0] * 0.5 + c[:, 2] * 0.5, v0 + c[:, 1] * (v1 - v0)], axis=1)
    quads = ((0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5))
    tri = [t for a, b, c_, d in quads for t in ((a, b, c_), (a, c_, d))]
    return pos, uv, np.asarray(tri, np.int64) + base


def _sword() -> GeoObject:
    pos: List[np.ndarray] = []
    uvs: List[np.ndarray] = []
    tris: List[np.ndarray] = []
    n = 0
    for _, lo, hi, (v0, v1) in _BOXES:
        p, u, t = _box(lo, hi, v0, v1, n)
        pos.append(p)
        uvs.append(u)
        tris.append(t)
        n += len(p)
    # the tip: a pyramid from the blade's end face to the point
    y0 = BLADE[1] + 2.5
    base = np.array([[-0.7, y0, -0.12], [0.7, y0, -0.12], [0.7, y0, 0.12], [-0.7, y0, 0.12]])
    pos.append(np.vstack([base, [[0.0, BLADE[1], 0.0]]]))
    uvs.append(np.array([[0, 0.5], [1, 0.5], [1, 0.5], [0, 0.5], [0.5, 0.45]]))
    tris.append(np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]) + n)
    P = np.vstack(pos)
    T = np.vstack(tris).astype(np.int32)
    return _object("wpnSample", P, np.vstack(uvs), T)


def _object(name: str, P: np.ndarray, uv: np.ndarray, T: np.ndarray) -> GeoObject:
    from ..model.mesh import vertex_normals
    P = np.round(P, 4)
    N = np.round(vertex_normals(P.astype(np.float32), T).astype(np.float64), 4)
    fn = np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]])
    fn = np.round(fn / np.linalg.norm(fn, axis=1, keepdims=True), 4)
    return GeoObject(name, P, N, np.full((len(P), 4), 255), np.round(uv, 4), np.zeros(len(T)), T, fn)


def _hit_box() -> GeoObject:
    p, u, t = _box((-0.9, BLADE[1], -0.3), (0.9, BLADE[0], 0.3), 0.5, 1.0, 0)
    return _object("atBox", p, u, t.astype(np.int32))


def build_weapon() -> Tuple[gmb_fmt.GmbFile, gmc_fmt.GmcFile, des_fmt.DesFile]:
    """The sample sword as format objects: (.gmb, .gmc, .des)."""
    objs = [_sword(), _hit_box()]
    shaders = [Shader(0, "NORMAL", 0, "DISABLE 1 0", 1.0)]
    g = gmb_fmt.GmbFile.new([WEAPON_TEXTURE], shaders, objs, dummies=2)
    c = gmc_fmt.GmcFile([WEAPON_TEXTURE], shaders, objs, uv_words=["t", "t"])
    ident = (-1.0, 0.0, 0.0, 0.0)     # the game writes identity as -1 0 0 0
    items = [des_fmt.DesItem("wpnSample", (0.0, 0.0, 0.0), ident),
             des_fmt.DesItem("atBox", (0.0, 0.0, 0.0), ident, custom=["visible=0"]),
             des_fmt.DesItem("d_wpnRS", TRAIL[0], ident), des_fmt.DesItem("d_wpnRE", TRAIL[1], ident)]
    return g, c, des_fmt.DesFile(items, (2, 2))


def texture_bytes() -> bytes:
    """A 32x32 RGB TGA: steel blade (top), gold guard, dark leather grip (bottom)."""
    from PIL import Image
    s = 32
    img = np.zeros((s, s, 3), np.uint8)
    yy = np.mgrid[0:s, 0:s][0]
    v = 1 - (yy + 0.5) / s                  # v = 0 is the bottom row (uvs are not flipped)
    img[v >= 0.5] = (200, 208, 220)
    img[(v >= 0.5) & (np.arange(s)[None, :] % 16 == 8)] = (240, 244, 250)   # an edge highlight
    img[(v >= 0.3) & (v < 0.5)] = (200, 160, 60)
    img[v < 0.3] = (70, 40, 25)
    buf = io.BytesIO()
    Image.fromarray(img, "RGB").save(buf, format="TGA")
    return buf.getvalue()


def weapon_files() -> Dict[str, bytes]:
    """Relative path -> bytes of the sample weapon's files (the same every run)."""
    g, c, d = build_weapon()
    return {f"weapons/{SAMPLE_WEAPON}.gmb": gmb_fmt.serialize(g),
            f"weapons/{SAMPLE_WEAPON}.gmc": gmc_fmt.serialize(c),
            f"weapons/{SAMPLE_WEAPON}.des": des_fmt.serialize(d),
            f"textures/{WEAPON_TEXTURE}": texture_bytes()}
