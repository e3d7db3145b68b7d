"""A weapon in a character's hands, placed exactly as the remake places it.

The remake (``WeaponLoader.cs`` ``Init``, about lines 105-125, called from
``MeteorUnit.Init`` while the skeleton is still at its ``.bnc`` rest pose) makes a holder
per hand with **world rotation identity**, then parents it to the hand dummy (``d_wpnR`` /
``d_wpnL``) keeping that world pose, and sets its local position to zero.  So the holder's
local rotation under the hand is ``inverse(hand rest rotation)`` and, at any moment::

    holder rotation = hand rotation(t) x inverse(hand rest rotation)
    holder position = hand position(t)

(not the hand's own frame: on P1 the two differ by about 8 degrees; game behaviour notes
section 10).  The weapon's meshes sit at identity under the holder (scale 1:
``EquipWeapon`` passes 1.0), its dummies at their floored ``.des`` placement.  Everything
here is in the character's model space (native); the trail segment of a hand is its
``d_wpn?S`` -> ``d_wpn?E`` dummies' world positions.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, List, Optional, Tuple

import numpy as np

from ..errors import MeteorError
from ..model.skeleton import Skeleton
from ..model.weapon import HANDS, TRAIL_DUMMIES, GameModel, Weapon
from ..runtime import quat
from ..runtime.local_to_model import local_to_model

__all__ = ["HeldWeapon", "hold", "weapon_world", "holder_matrices", "trail_segments", "node_names", "CrowdWeapon"]


@dataclass(eq=False)
class HeldWeapon:
    """A weapon bound to one skeleton: per hand the hand node and the holder's offset, and
    the nodes the weapon adds (holders, then each hand's dummies)."""

    weapon: Weapon
    sides: List[str]                 #: "R"/"L" per held model
    models: List[GameModel]
    hand_nodes: np.ndarray           #: (H,) int32 skeleton node of each hand
    offsets: np.ndarray              #: (H,4) float32 inverse(hand rest world rotation)
    #: per added node: which holder it hangs under (its own index for a holder)
    node_holder: np.ndarray          #: (W,) int32
    node_rot: np.ndarray             #: (W,4) float32 local rotation under the holder (identity for holders)
    node_pos: np.ndarray             #: (W,3) float32 local position under the holder
    names: List[str]                 #: (W,) names: "weapon_R", then "weapon_R/d_wpnRS", ...
    trail_nodes: np.ndarray          #: (H,2) int32 added-node index of (start, end), -1 when absent

    @property
    def num_nodes(self) -> int:
        return len(self.names)


def hold(skeleton: Skeleton, weapon: Weapon) -> HeldWeapon:
    """Bind ``weapon`` to ``skeleton``'s hand dummies (MeteorError when a hand is missing)."""
    rest = local_to_model(skeleton.parents, skeleton.rest_rotations, skeleton.rest_translations)
    sides, models, hands, offs = [], [], [], []
    for side, model in weapon.hands():
        try:
            node = skeleton.index(HANDS[side])
        except KeyError:
            raise MeteorError(f"the skeleton has no {HANDS[side]} dummy to hold {model.name}") from None
        sides.append(side)
        models.append(model)
        hands.append(node)
        offs.append(quat.inverse(quat.normalize(rest.rot[node])))
    h = len(sides)
    holder, rot, pos, names = list(range(h)), [quat.identity((), np.float32)] * h, [np.zeros(3, np.float32)] * h, \
        [f"weapon_{s}" for s in sides]
    trail = -np.ones((h, 2), np.int32)
    for i, (side, model) in enumerate(zip(sides, models)):
        for d in model.dummies:
            for j, want in enumerate(TRAIL_DUMMIES[side]):
                if d.name.lower() == want.lower() and trail[i, j] < 0:
                    trail[i, j] = len(names)
            holder.append(i)
            rot.append(d.rotation)
            pos.append(d.position)
            names.append(f"weapon_{side}/{d.name}")
    return HeldWeapon(weapon, sides, models, np.asarray(hands, np.int32),
                      np.asarray(offs, np.float32).reshape(h, 4), np.asarray(holder, np.int32),
                      np.asarray(rot, np.float32).reshape(-1, 4), np.asarray(pos, np.float32).reshape(-1, 3),
                      names, trail)


def weapon_world(held: HeldWeapon, world_rot: np.ndarray, world_pos: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """World rotations (..., W, 4) and positions (..., W, 3) of the weapon's nodes for
    skeleton world poses (..., N, 4)/(..., N, 3)."""
    hr = np.asarray(world_rot, np.float32)[..., held.hand_nodes, :]
    hp = np.asarray(world_pos, np.float32)[..., held.hand_nodes, :]
    holder_rot = quat.normalize(quat.mul(hr, held.offsets))          # (..., H, 4)
    r = holder_rot[..., held.node_holder, :]
    p = hp[..., held.node_holder, :]
    rot = quat.normalize(quat.mul(r, held.node_rot))
    pos = p + quat.rotate(r, held.node_pos)
    return rot.astype(np.float32), pos.astype(np.float32)


def holder_matrices(held: HeldWeapon, model_matrices: np.ndarray, out: Optional[np.ndarray] = None) -> np.ndarray:
    """(C, H, 4, 4) model matrices of the weapon holders (the meshes' matrices) from the
    skeleton's (C, N, 4, 4): ``hand matrix x offset``, one batched matmul."""
    m = np.asarray(model_matrices)
    off = np.zeros((len(held.sides), 4, 4), m.dtype)
    off[:, :3, :3] = quat.to_matrix(held.offsets)
    off[:, 3, 3] = 1
    return np.matmul(m[:, held.hand_nodes], off, out=out)


def trail_segments(held: HeldWeapon, world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """(..., H, 2, 3) world positions of each hand's trail start and end (NaN when absent)."""
    _, pos = weapon_world(held, world_rot, world_pos)
    out = np.full(pos.shape[:-2] + (len(held.sides), 2, 3), np.nan, np.float32)
    for i in range(len(held.sides)):
        for j in range(2):
            k = held.trail_nodes[i, j]
            if k >= 0:
                out[..., i, j, :] = pos[..., k, :]
    return out


class CrowdWeapon:
    """One weapon for every character of a crowd: the holders' model matrices (C,H,4,4) and
    trail points (C,H,2,3), recomputed from the skeletons' matrices in one batched matmul."""

    def __init__(self, skeleton: Skeleton, weapon: Any, count: int) -> None:
        self.held = weapon if isinstance(weapon, HeldWeapon) else hold(skeleton, weapon)
        h = len(self.held.sides)
        self.mat = np.zeros((count, h, 4, 4), np.float32)
        off = np.zeros((h, 4, 4), np.float32)
        off[:, :3, :3] = quat.to_matrix(self.held.offsets)
        off[:, 3, 3] = 1
        self._offset = off
        # trail points in the holders' frames (homogeneous), NaN where a hand has none
        pts = np.full((h, 2, 4), np.nan, np.float32)
        for i in range(h):
            for j in range(2):
                k = self.held.trail_nodes[i, j]
                if k >= 0:
                    pts[i, j, :3] = self.held.node_pos[k]
                    pts[i, j, 3] = 1
        self._trail_local = pts
        self.trail = np.full((count, h, 2, 3), np.nan, np.float32)

    def update(self, world_mat: np.ndarray, rows: Optional[np.ndarray]) -> None:
        """Recompute rows ``rows`` (None: all) from the skeletons' (C,N,4,4) matrices.  One
        (C*4,4) x (4,4) product per hand: numpy's batched matmul of 4x4 stacks costs ~0.35 us
        a matrix (1,000 characters: ~0.4 ms), a flat product ~10 us."""
        for h, node in enumerate(self.held.hand_nodes.tolist()):
            hand = world_mat[:, node] if rows is None else world_mat[rows, node]      # (c,4,4)
            m = (hand.reshape(-1, 4) @ self._offset[h]).reshape(-1, 4, 4)
            pts = (m[:, :3, :].reshape(-1, 4) @ self._trail_local[h].T).reshape(-1, 3, 2)
            if rows is None:
                self.mat[:, h] = m
                self.trail[:, h] = pts.transpose(0, 2, 1)
            else:
                self.mat[rows, h] = m
                self.trail[rows, h] = pts.transpose(0, 2, 1)


def node_names(held: Optional[HeldWeapon]) -> List[str]:
    return [] if held is None else list(held.names)
