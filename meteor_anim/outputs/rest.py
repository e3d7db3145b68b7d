"""The rest (bind) pose of a skeleton as both writers want it: glTF space, at one scale.

glTF and BVH both write every node's local rest transform converted to glTF's Y-up metres,
and both need the converted rest pose's world transforms (glTF: inverse bind matrices;
both: the character's height, which scales the "did it move" thresholds).  This is that
forward kinematics, done once per skeleton and scale through the runtime's own
``local_to_model`` (so a joint's world transform in a file equals
``meteor-anim sample --space gltf``).
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Dict, List

import numpy as np

from ..model.skeleton import Skeleton
from ..runtime.local_to_model import local_to_model
from ..spaces import convert_positions, convert_rotations

__all__ = ["RestPose", "rest_pose"]


@dataclass(frozen=True, eq=False)
class RestPose:
    """``rotations`` (N,4) unit w x y z and ``translations`` (N,3): local, glTF space, float64;
    ``world`` (N,4,4) float64 model-space matrices; ``height`` the largest extent of the
    world positions; ``children`` per node and ``roots`` in node order."""

    rotations: np.ndarray
    translations: np.ndarray
    world: np.ndarray
    height: float
    children: List[List[int]]
    roots: List[int]


_CACHE: "weakref.WeakKeyDictionary[Skeleton, Dict[float, RestPose]]" = weakref.WeakKeyDictionary()


def _unit(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / np.where(n > 0, n, 1.0)


def rest_pose(skeleton: Skeleton, scale: float) -> RestPose:
    """The rest pose of ``skeleton`` in glTF space at ``scale`` metres per game unit (kept)."""
    per = _CACHE.setdefault(skeleton, {})
    hit = per.get(float(scale))
    if hit is not None:
        return hit
    n = skeleton.num_nodes
    rot = _unit(convert_rotations(skeleton.rest_rotations.astype(np.float64), "native", "gltf"))
    pos = np.asarray(convert_positions(skeleton.rest_translations.astype(np.float64), "native", "gltf", scale),
                     np.float64)
    _, _, mats = local_to_model(skeleton.parents, rot.astype(np.float32)[None], pos.astype(np.float32)[None],
                                want_matrices=True)
    assert mats is not None    # want_matrices=True
    world = np.asarray(mats[0], dtype=np.float64)
    height = float(np.ptp(world[:, :3, 3], axis=0).max()) if n else 1.0
    parents = np.asarray(skeleton.parents, dtype=np.int64)
    children: List[List[int]] = [[] for _ in range(n)]
    for i in range(n):
        if parents[i] >= 0:
            children[int(parents[i])].append(i)
    roots = [i for i in range(n) if parents[i] < 0]
    out = per[float(scale)] = RestPose(rot, pos, world, height, children, roots)
    return out
