"""What the Blender add-on puts into a scene, as plain numpy (no ``bpy`` here, so it is
tested without Blender): the armature's rest bones, a pose's keys as Blender's pose-bone
channels, and the way back from those channels to the game's local pose.

Blender space is ``spaces`` ``"blender"``: the files' axes (Z up, right-handed) in metres,
0.05 per game unit.  Every node (bone or dummy) becomes one Blender bone whose rest matrix
is the node's world rest transform, unrotated: the bone's own axes are the node's.  Then a
pose bone's channels (``matrix_basis``) are the node's local transform relative to its
local rest, ``B = L_rest^-1 L``: rotation ``q_rest* q`` and location ``q_rest* (t - t_rest)``
(in metres), which Blender composes back into ``W_parent L`` exactly.
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from .. import spaces
from ..model.skeleton import Skeleton
from ..runtime import quat

__all__ = ["SPACE", "FIRST_FRAME", "scale_of", "rest_world", "bone_length", "basis_from_local",
           "local_from_basis", "continuous", "key_frames"]

SPACE = "blender"
#: the scene frame an action's first key is on (Blender's default frame_start)
FIRST_FRAME = 1


def _rest_rot(skeleton: Skeleton) -> np.ndarray:
    """Rest rotations as unit quaternions in float64 (float32 ones are unit to ~1e-7, and a
    rotation by a quaternion a hair off unit length scales what it turns)."""
    return np.asarray(quat.normalize(skeleton.rest_rotations.astype(np.float64)), np.float64)


def scale_of(scale: Optional[float] = None) -> float:
    """Metres per game unit (default the glTF scale, 0.05)."""
    return spaces.length_factor("native", SPACE, scale)


def rest_world(skeleton: Skeleton, scale: Optional[float] = None) -> Tuple[np.ndarray, np.ndarray]:
    """(N,4) rotations and (N,3) positions (metres) of every node at rest, in Blender space."""
    n = skeleton.num_nodes
    lr = _rest_rot(skeleton)
    lt = skeleton.rest_translations.astype(np.float64)
    wr, wp = np.empty((n, 4)), np.empty((n, 3))
    for i, p in enumerate(skeleton.parents.tolist()):       # parents first (Skeleton's order)
        if p < 0:
            wr[i], wp[i] = lr[i], lt[i]
        else:
            wr[i] = quat.mul(wr[p], lr[i])
            wp[i] = wp[p] + quat.rotate(wr[p], lt[i])
    rot, pos = spaces.convert_pose(wr, wp, "native", SPACE, scale)
    return rot, pos


def bone_length(skeleton: Skeleton, scale: Optional[float] = None) -> np.ndarray:
    """(N,) display length of each bone: a third of the distance to its farthest child, at
    least 2 game units (a bone's length changes nothing in the pose: its axes are the node's)."""
    _, pos = rest_world(skeleton, scale)
    f = scale_of(scale)
    out = np.full(skeleton.num_nodes, 2.0 * f)
    for c, p in enumerate(skeleton.parents.tolist()):
        if p >= 0:
            out[p] = max(out[p], float(np.linalg.norm(pos[c] - pos[p])) / 3.0)
    return out


def continuous(q: np.ndarray) -> np.ndarray:
    """(K,N,4) quaternions with each key's sign chosen nearest the key before it, so that
    Blender's component-wise interpolation between keys takes the short way."""
    q = np.array(q, np.float64, copy=True)
    for k in range(1, len(q)):
        flip = np.einsum("ni,ni->n", q[k], q[k - 1]) < 0
        q[k, flip] *= -1
    return q


def basis_from_local(skeleton: Skeleton, rot: np.ndarray, trans: np.ndarray,
                     scale: Optional[float] = None) -> Tuple[np.ndarray, np.ndarray]:
    """Pose-bone channels (rotation_quaternion (K,N,4) w x y z, location (K,N,3) metres)
    from local keys in native space (K,N,4)/(K,N,3)."""
    f = scale_of(scale)
    rr = _rest_rot(skeleton)
    rt = skeleton.rest_translations.astype(np.float64)
    inv = quat.conj(rr)
    qb = quat.mul(np.broadcast_to(inv, rot.shape), np.asarray(rot, np.float64))
    tb = quat.rotate(np.broadcast_to(inv, rot.shape), np.asarray(trans, np.float64) - rt) * f
    return continuous(np.asarray(quat.normalize(qb), np.float64)), np.asarray(tb, np.float64)


def local_from_basis(skeleton: Skeleton, qb: np.ndarray, tb: np.ndarray,
                     scale: Optional[float] = None) -> Tuple[np.ndarray, np.ndarray]:
    """The inverse of :func:`basis_from_local`: local (K,N,4)/(K,N,3) in native space."""
    f = scale_of(scale)
    rr = np.broadcast_to(_rest_rot(skeleton), np.shape(qb))
    rt = skeleton.rest_translations.astype(np.float64)
    q = np.asarray(quat.normalize(quat.mul(rr, np.asarray(qb, np.float64))), np.float64)
    t = np.asarray(quat.rotate(rr, np.asarray(tb, np.float64) / f), np.float64) + rt
    return q, t


def key_frames(key_times: np.ndarray, fps: float = 30.0) -> np.ndarray:
    """Scene frames (float: a key between frames is a subframe key) of key times in seconds."""
    return FIRST_FRAME + np.asarray(key_times, np.float64) * float(fps)
