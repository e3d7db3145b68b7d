"""Root motion: what happens to the travel of the ``d_base`` dummy in a clip's keys.

The game moves a character by the motion of ``d_base``; an exporter or a player either
keeps it in the keys, moves it onto the body with the root held (``bake``), or drops it.
:func:`root_displacements` measures the travel itself, whatever the mode.

The player shows the skeleton with ``d_base`` held at rest (``drop``) and drives the
character by the track (:func:`track`: position and turn about Z per key), with the per-tick
rules :func:`tick_delta` (the change between the previous and the current sample; across a
loop wrap ``(end - previous) + (current - loop start)``, so looping motion never steps back)
and :func:`to_world` (times a move scale, turned by the facing).
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..errors import MeteorError
from ..model.clip import Clip
from ..model.skeleton import Skeleton
from ..runtime import quat
from ..spaces import convert_positions
from .modes import ROOT_MOTION_MODES

__all__ = ["ROOT_MOTION_MODES", "apply_root_motion", "root_displacements", "track", "twist_z", "sample_track",
           "tick_delta", "to_world"]

#: what to do with the motion of the ``d_base`` dummy (see :func:`apply_root_motion`)


def apply_root_motion(skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray, mode: str
                      ) -> Tuple[np.ndarray, np.ndarray]:
    """Local keys (K,N,·) with the root-motion ``mode`` applied (new arrays; inputs untouched).

    - ``keep``: ``d_base`` moves exactly as in the frames.
    - ``drop``: ``d_base`` is held at its rest transform; the travel is discarded (in place).
    - ``bake``: ``d_base`` is held at its rest transform and its motion relative to the
      clip's first key is moved onto its children: ``C'(k) = D(0)^-1 D(k) C(k)``.  The
      body travels as in the game, starting from where the rest pose stands, while the
      armature's root stays put.
    """
    rm = skeleton.root_motion_node
    if mode == "keep" or rm is None:
        return rotations, translations
    rot = np.array(rotations, dtype=np.float32, copy=True)
    trans = np.array(translations, dtype=np.float32, copy=True)
    if mode == "bake":
        d_rot = rot[:, rm].astype(np.float64)
        d_pos = trans[:, rm].astype(np.float64)
        inv0 = quat.conj(d_rot[0])
        e_rot = quat.mul(np.broadcast_to(inv0, d_rot.shape), d_rot)                 # D(0)^-1 D(k)
        e_pos = quat.rotate(np.broadcast_to(inv0, d_rot.shape), d_pos - d_pos[0])
        kids = np.nonzero(np.asarray(skeleton.parents) == rm)[0]
        for c in kids:
            c_rot = rot[:, c].astype(np.float64)
            c_pos = trans[:, c].astype(np.float64)
            rot[:, c] = quat.normalize(quat.mul(e_rot, c_rot))
            trans[:, c] = e_pos + quat.rotate(e_rot, c_pos)
    elif mode != "drop":
        raise MeteorError(f"unknown root-motion mode {mode!r}")
    rot[:, rm] = skeleton.rest_rotations[rm]
    trans[:, rm] = skeleton.rest_translations[rm]
    return rot, trans


def root_displacements(clips: Sequence[Clip], skeleton: Skeleton, scale: float) -> Dict[int, List[float]]:
    """How far ``d_base`` travels over each clip's pose in the game (glTF space, metres):
    its translation at the last frame minus at the first, by pose id.  Engines that drive
    the character from root motion can use it whatever ``--root-motion`` mode a file was
    written with."""
    rm = skeleton.root_motion_node
    if rm is None or not clips:
        return {}
    raw = np.stack([c.translations[-1, rm] - c.translations[0, rm] for c in clips])
    conv = convert_positions(raw.astype(np.float64), "native", "gltf", scale)
    return {c.pose_id: [float(v) for v in conv[i]] for i, c in enumerate(clips)}


# ---------------------------------------------------------------------------------------
# the player's per-tick rules
# ---------------------------------------------------------------------------------------
def twist_z(q: np.ndarray) -> np.ndarray:
    """Angle (radians) of the turn about the vertical (Z) axis in rotations ``q (..., 4)``
    (the twist of a swing-twist split: ``2 atan2(z, w)``)."""
    q = np.asarray(q, dtype=np.float64)
    return 2.0 * np.arctan2(q[..., 3], q[..., 0])


def track(rotations: np.ndarray, translations: np.ndarray, node: Optional[int]) -> np.ndarray:
    """(K,4) float64 root-motion track of one clip's keys: ``d_base`` x, y, z and its turn
    about Z, unwrapped along the keys so a turn through 180 degrees does not jump.  Zero
    when the skeleton has no ``d_base``."""
    k = rotations.shape[0]
    out = np.zeros((k, 4), dtype=np.float64)
    if node is None:
        return out
    out[:, :3] = translations[:, node]
    out[:, 3] = np.unwrap(twist_z(rotations[:, node]))
    return out


def sample_track(tr: np.ndarray, key_a: np.ndarray, key_b: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(C,4) track values between two keys (lerp, as the game lerps d_base's position)."""
    a = np.take(tr, key_a, axis=0)            # take: the rows tr[key_a] at a fraction of the cost
    w = np.asarray(alpha, dtype=np.float64)[:, None]
    return a + w * (np.take(tr, key_b, axis=0) - a)


def tick_delta(prev: np.ndarray, cur: np.ndarray, wrapped: np.ndarray, loop_end: np.ndarray,
               loop_start: np.ndarray) -> np.ndarray:
    """(C,4) change of the track over one tick: ``cur - prev``, or across a loop wrap
    ``(loop_end - prev) + (cur - loop_start)``: the loop's last stretch and the new cycle's
    first, never the jump back (the remake takes the naive difference)."""
    w = np.asarray(wrapped, dtype=bool)[:, None]
    return np.where(w, (loop_end - prev) + (cur - loop_start), cur - prev)


def to_world(delta: np.ndarray, facing: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(C,3) world displacement: the track's (x, y, z) change times the move scale, turned
    about Z by the facing (radians, counter-clockwise seen from above)."""
    c, s = np.cos(facing), np.sin(facing)
    d = delta[:, :3] * np.asarray(scale, dtype=np.float64)[:, None]
    out = np.empty_like(d)
    out[:, 0] = c * d[:, 0] - s * d[:, 1]
    out[:, 1] = s * d[:, 0] + c * d[:, 1]
    out[:, 2] = d[:, 2]
    return out
