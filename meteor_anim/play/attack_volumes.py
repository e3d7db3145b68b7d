"""Which volumes strike while an Attack window is open, and where they are.

The remake (``MeteorUnit.ChangeAttack``, about lines 2191-2247) turns on, for the Attack
block that is open, the character's hurt box of every bone the block names and, when it
names ``weapon``, the weapon's hit boxes (``WeaponLoader.ChangeAttack`` 924-938: the
``visible=0`` parts and parts named ``...Box``, BoxColliders fitted to their mesh).  The
remake's body boxes come from a serialized table it ships (``CharacterLoader.cs`` 81-99,
not public); here a bone's box is the bound, in the bone's own frame, of the mesh vertices
it moves most (the same kind of box; sizes measured, not the game's table).  Weapon boxes
are their parts' bounds in the holder's frame.  Volumes are reported as world axis-aligned
boxes (the 8 corners of each oriented box, transformed and bounded).
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..model.character import Character
from .weapons import HeldWeapon

__all__ = ["AttackVolumes", "WEAPON_BONE"]

#: the Attack block's word for "the weapon's hit boxes"
WEAPON_BONE = "weapon"
_CORNERS = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], np.float64)


def _box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.c_[lo + _CORNERS * (hi - lo), np.ones(8)]        # (8,4) homogeneous


class AttackVolumes:
    """The boxes a character (and its weapon) can strike with, built once."""

    def __init__(self, character: Character, held: Optional[HeldWeapon] = None) -> None:
        sk = character.skeleton
        self.skeleton = sk
        self.bone_boxes: Dict[int, np.ndarray] = {}          # node -> (8,4) corners in the bone frame
        mesh = character.mesh
        if mesh is not None and mesh.num_vertices:
            dominant = mesh.joints[np.arange(mesh.num_vertices), np.argmax(mesh.weights, axis=1)]
            inv = sk.inverse_bind_matrices().astype(np.float64)
            pos = np.c_[mesh.positions.astype(np.float64), np.ones(mesh.num_vertices)]
            for node in np.unique(dominant).tolist():
                local = pos[dominant == node] @ inv[node].T
                self.bone_boxes[int(node)] = _box_corners(local[:, :3].min(axis=0), local[:, :3].max(axis=0))
        self.weapon_boxes: List[Tuple[int, str, np.ndarray]] = []   # (hand, name, corners in the holder frame)
        if held is not None:
            for h, model in enumerate(held.models):
                for part in model.parts:
                    b = part.bounds()
                    if part.hit_box and b is not None:
                        self.weapon_boxes.append((h, f"{model.name}/{part.name}",
                                                  _box_corners(b[0].astype(np.float64), b[1].astype(np.float64))))

    def live(self, bones: Sequence[str], world_mat: np.ndarray, weapon_mat: Optional[np.ndarray] = None,
             position: Sequence[float] = (0.0, 0.0, 0.0), facing_deg: float = 0.0) -> List[Dict[str, Any]]:
        """The live volumes of an open Attack block naming ``bones``, as world boxes: the
        skeleton's model matrices (N,4,4), the weapon holders' (H,4,4), and the character's
        placement (turned by ``facing_deg`` about +Z, moved to ``position``)."""
        a = np.radians(float(facing_deg))
        place = np.eye(4)
        place[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        place[:3, 3] = np.asarray(position, np.float64)
        out: List[Dict[str, Any]] = []

        def add(kind: str, name: str, m: np.ndarray, corners: Optional[np.ndarray]) -> None:
            mm = place @ np.asarray(m, np.float64)
            pts = (corners @ mm.T)[:, :3] if corners is not None else mm[None, :3, 3]
            out.append({"kind": kind, "name": name, "min": [round(float(v), 6) + 0.0 for v in pts.min(axis=0)],
                        "max": [round(float(v), 6) + 0.0 for v in pts.max(axis=0)]})

        for bone in bones:
            if bone == WEAPON_BONE:
                if weapon_mat is not None:
                    for h, name, corners in self.weapon_boxes:
                        add("weapon", name, weapon_mat[h], corners)
                continue
            try:
                node = self.skeleton.index(bone)
            except KeyError:
                continue                                       # "effect", or a bone this skeleton lacks
            add("bone", self.skeleton.names[node], world_mat[node], self.bone_boxes.get(node))
        return out
