"""Root motion: what happens to the travel of the ``d_base`` dummy in a clip's keys.

The game moves a character by the motion of ``d_base``; an exporter or a player either
keeps it in the keys, moves it onto the body with the root held (``bake``), or drops it.
:func:`root_displacements` measures the travel itself, whatever the mode.
"""
from __future__ import annotations

from typing import Dict, List, Sequence, Tuple

import numpy as np

from ..errors import MeteorError
from ..model.clip import Clip
from ..model.skeleton import Skeleton
from ..runtime import quat
from ..spaces import convert_positions

__all__ = ["ROOT_MOTION_MODES", "apply_root_motion", "root_displacements"]

#: what to do with the motion of the ``d_base`` dummy (see :func:`apply_root_motion`)
ROOT_MOTION_MODES = ("keep", "bake", "drop")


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
