"""The weapon and its trail in the CPU previews (``render`` stills, sheets, GIF, MP4).

The weapon's drawn parts become extra triangles of the preview's mesh, moved each frame by
the holders' transforms (:mod:`meteor_anim.play.weapons`); a trail is a translucent ribbon
(:mod:`meteor_anim.play.trails`) drawn after everything solid.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..errors import MeteorError
from ..play.trails import TRAIL_ALPHA, TrailSpec, ribbon_at, sample_times, trail_spec
from ..play.weapons import HeldWeapon, trail_segments, weapon_world
from ..runtime import quat

__all__ = ["WeaponMesh", "weapon_mesh", "place_weapon", "Trail", "pose_trail", "sequence_trail"]


@dataclass(eq=False)
class WeaponMesh:
    """Every drawn part of a held weapon as one vertex list in the holders' frames."""

    hand: np.ndarray          #: (V,) int64 which holder each vertex follows
    positions: np.ndarray     #: (V,3) float64, holder frame
    normals: np.ndarray       #: (V,3) float64
    uvs: np.ndarray           #: (V,2)
    triangles: np.ndarray     #: (T,3) int64 into these vertices
    tri_image: np.ndarray     #: (T,) int64 into images
    images: List[Optional[np.ndarray]]   #: RGBA textures (None: grey)
    notes: List[str]

    @property
    def num_vertices(self) -> int:
        return len(self.positions)


def weapon_mesh(held: HeldWeapon, textured: bool = True) -> WeaponMesh:
    from ..formats.texture import read_texture
    hands, pos, nrm, uvs, tris, timg = [], [], [], [], [], []
    images: List[Optional[np.ndarray]] = []
    cache: Dict[Optional[Path], int] = {}
    notes: List[str] = []
    v0 = 0
    for h, model in enumerate(held.models):
        mat_img = []
        for mm in model.materials:
            path = mm.texture_path if textured else None
            if path not in cache:
                img = None
                if path is not None:
                    try:
                        img = read_texture(path).rgba
                    except MeteorError as e:
                        notes.append(f"{model.name}: texture {mm.texture}: {e}; drawn grey")
                images.append(img)
                cache[path] = len(images) - 1
            mat_img.append(cache[path])
        if None not in cache:
            images.append(None)
            cache[None] = len(images) - 1
        for part in model.drawn:
            n = part.num_vertices
            hands.append(np.full(n, h, np.int64))
            pos.append(part.positions.astype(np.float64))
            nrm.append(part.normals.astype(np.float64))
            uvs.append(part.uvs.astype(np.float64))
            tris.append(part.triangles.astype(np.int64) + v0)
            sh = part.triangle_shaders.astype(np.int64)
            ok = (sh >= 0) & (sh < len(mat_img))
            lut = np.asarray(mat_img + [cache[None]], np.int64)
            timg.append(lut[np.where(ok, sh, len(mat_img))])
            v0 += n
    if not pos:
        z = np.zeros((0, 3))
        return WeaponMesh(np.zeros(0, np.int64), z, z, np.zeros((0, 2)), np.zeros((0, 3), np.int64),
                          np.zeros(0, np.int64), images, notes)
    return WeaponMesh(np.concatenate(hands), np.concatenate(pos), np.concatenate(nrm), np.concatenate(uvs),
                      np.concatenate(tris), np.concatenate(timg), images, notes)


def place_weapon(wm: WeaponMesh, held: HeldWeapon, world_rot: np.ndarray, world_pos: np.ndarray
                 ) -> Tuple[np.ndarray, np.ndarray]:
    """(F,V,3) positions and normals of the weapon's vertices for skeleton world poses (F,N,·)."""
    r, p = weapon_world(held, world_rot, world_pos)
    h = len(held.sides)
    hr = r[:, :h].astype(np.float64)[:, wm.hand]          # (F,V,4)
    hp = p[:, :h].astype(np.float64)[:, wm.hand]
    return hp + quat.rotate(hr, wm.positions[None]), quat.rotate(hr, wm.normals[None])


@dataclass(eq=False)
class Trail:
    """Trail points of one render: times (K,), segments (K,H,2,3), the window, the colour."""

    times: np.ndarray
    segments: np.ndarray
    spec: TrailSpec

    def at(self, t: float) -> Tuple[np.ndarray, np.ndarray]:
        """All hands' ribbons at ``t`` as one (vertices, triangles)."""
        vs, ts, n = [], [], 0
        for v, tri in ribbon_at(self.times, self.segments, t, self.spec):
            vs.append(v)
            ts.append(tri + n)
            n += len(v)
        if not vs:
            return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
        return np.concatenate(vs), np.concatenate(ts)

    @property
    def rgba(self) -> np.ndarray:
        c = self.spec.color
        return np.array([[[c[0], c[1], c[2], int(round(255 * TRAIL_ALPHA))]]], np.uint8)


def pose_trail(ch, held: HeldWeapon, pose_id: int, frame_times: Sequence[float]) -> Optional[Trail]:
    """The trail of pose ``pose_id`` for frames at ``frame_times`` (None without a window)."""
    from ..runtime.local_to_model import local_to_model
    from ..runtime.sample import sample
    pose = ch.pose(pose_id)
    spec = trail_spec(pose, ch.timing(pose))
    if spec is None:
        return None
    ts = sample_times(spec, frame_times)
    if not len(ts):
        return None
    clip = ch.clip(pose_id)
    ka, kb, al = clip.locate(ts)
    rot, trans = sample(clip.rotations, clip.translations, ka, kb, al)
    w = local_to_model(ch.skeleton.parents, rot, trans)
    return Trail(ts, trail_segments(held, w.rot, w.pos), spec)


def sequence_trail(held: HeldWeapon, world_rot: np.ndarray, world_pos: np.ndarray, times: np.ndarray,
                   open_: np.ndarray, spec: TrailSpec) -> Trail:
    """The trail of a sequence of ticks (an action player's): a point per tick whose window is
    open (``open_`` (F,) bool), world poses (F,N,·) already placed in the world."""
    seg = trail_segments(held, world_rot, world_pos)
    keep = np.asarray(open_, bool)
    # a tick's window is the tick itself: the spec's t0/t1 span every kept tick
    return Trail(np.asarray(times, np.float64)[keep], seg[keep],
                 TrailSpec(-np.inf, np.inf, spec.life, spec.color))
