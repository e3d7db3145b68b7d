"""The sample character's skeleton: the game's 30 bone names and 6 dummies, own proportions.

Names and hierarchy are those every game character uses (a fact needed so the player,
the pose tables' bone lists and the exporters see a familiar rig); every number here is
generated: a T-pose about 37 units tall, facing native -Y, Z up, left limbs on +X.
Each bone's local X axis points along the bone (as 3ds Max Biped does), so rest
rotations are not identities and the math downstream is exercised for real.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..formats.bnc import BncFile
from ..runtime import quat

#: Bone names in file order (the index used by .skc weights and .amb rotations).
BONE_NAMES: Tuple[str, ...] = (
    "b", "bad_Pelvis", "bau_Spine",
    "bad_L_Thigh", "bad_L_Calf", "bad_L_Foot", "bbd_L_Toe0",
    "bad_R_Thigh", "bad_R_Calf", "bad_R_Foot", "bbd_R_Toe0",
    "bau_Spine1", "bau_Neck", "bau_Head",
    "bau_L_Clavicle", "bau_L_UpperArm", "bau_L_Forearm", "bau_L_Hand",
    "bbu_L_Finger0", "bbu_L_Finger01", "bbu_L_Finger1", "bbu_L_Finger11",
    "bau_R_Clavicle", "bau_R_UpperArm", "bau_R_Forearm", "bau_R_Hand",
    "bbu_R_Finger0", "bbu_R_Finger01", "bbu_R_Finger1", "bbu_R_Finger11",
)
#: Dummy names in file order; ``d_base`` (root motion) first, as in every game skeleton.
DUMMY_NAMES: Tuple[str, ...] = ("d_base", "d_top", "d_wpnL", "d_wpnLP", "d_wpnR", "d_wpnRP")

#: Parent of every node by name (None: scene root), the game's hierarchy.
PARENTS: Dict[str, Optional[str]] = {
    "b": "d_base", "bad_Pelvis": "b", "bau_Spine": "bad_Pelvis",
    "bad_L_Thigh": "bau_Spine", "bad_L_Calf": "bad_L_Thigh", "bad_L_Foot": "bad_L_Calf",
    "bbd_L_Toe0": "bad_L_Foot",
    "bad_R_Thigh": "bau_Spine", "bad_R_Calf": "bad_R_Thigh", "bad_R_Foot": "bad_R_Calf",
    "bbd_R_Toe0": "bad_R_Foot",
    "bau_Spine1": "bau_Spine", "bau_Neck": "bau_Spine1", "bau_Head": "bau_Neck",
    "bau_L_Clavicle": "bau_Neck", "bau_L_UpperArm": "bau_L_Clavicle", "bau_L_Forearm": "bau_L_UpperArm",
    "bau_L_Hand": "bau_L_Forearm", "bbu_L_Finger0": "bau_L_Hand", "bbu_L_Finger01": "bbu_L_Finger0",
    "bbu_L_Finger1": "bau_L_Hand", "bbu_L_Finger11": "bbu_L_Finger1",
    "bau_R_Clavicle": "bau_Neck", "bau_R_UpperArm": "bau_R_Clavicle", "bau_R_Forearm": "bau_R_UpperArm",
    "bau_R_Hand": "bau_R_Forearm", "bbu_R_Finger0": "bau_R_Hand", "bbu_R_Finger01": "bbu_R_Finger0",
    "bbu_R_Finger1": "bau_R_Hand", "bbu_R_Finger11": "bbu_R_Finger1",
    "d_base": None, "d_top": "bau_Head", "d_wpnL": "d_wpnLP", "d_wpnLP": "bau_L_Hand",
    "d_wpnR": "d_wpnRP", "d_wpnRP": "bau_R_Hand",
}

#: T-pose joint positions (native units, before the seed's scale) of the left side and the
#: centre line; the right side mirrors x.  Our own proportions: 37 units from sole to top.
_JOINTS_LEFT: Dict[str, Tuple[float, float, float]] = {
    "b": (0.0, 0.0, 20.0), "bad_Pelvis": (0.0, 0.0, 20.0), "bau_Spine": (0.0, 0.0, 21.2),
    "bad_L_Thigh": (2.4, 0.0, 19.6), "bad_L_Calf": (2.4, 0.0, 10.6), "bad_L_Foot": (2.4, 0.0, 1.6),
    "bbd_L_Toe0": (2.4, -3.0, 0.4),
    "bau_Spine1": (0.0, 0.0, 25.2), "bau_Neck": (0.0, 0.0, 30.4), "bau_Head": (0.0, 0.0, 31.8),
    "bau_L_Clavicle": (0.8, 0.0, 30.0), "bau_L_UpperArm": (3.6, 0.0, 30.0),
    "bau_L_Forearm": (9.2, 0.0, 30.0), "bau_L_Hand": (14.2, 0.0, 30.0),
    "bbu_L_Finger0": (14.9, -0.9, 30.0), "bbu_L_Finger01": (15.7, -1.3, 30.0),
    "bbu_L_Finger1": (16.2, 0.0, 30.0), "bbu_L_Finger11": (17.4, 0.0, 30.0),
    "d_base": (0.0, 0.0, 0.0), "d_top": (0.0, 0.0, 37.0),
    "d_wpnLP": (15.4, 0.0, 30.0), "d_wpnL": (15.4, 0.0, 30.0),
}
#: Where a bone's X axis points when it has no child to point at (a leaf): along its parent.
_HEAD_TIP = "d_top"
#: Bones whose second axis is taken from world +Z rather than world -Y (feet and toes lie
#: almost along -Y).
_FLAT = ("bad_L_Foot", "bbd_L_Toe0", "bad_R_Foot", "bbd_R_Toe0")


def _mirror(name: str) -> Optional[str]:
    if "_L_" in name:
        return name.replace("_L_", "_R_")
    if name.endswith("L") and name.startswith("d_wpn"):
        return name[:-1] + "R"
    if name.endswith("LP"):
        return name[:-2] + "RP"
    return None


def joint_positions(scale: float = 1.0) -> Dict[str, np.ndarray]:
    """World T-pose position of every node (our proportions times ``scale``)."""
    out: Dict[str, np.ndarray] = {}
    for name, p in _JOINTS_LEFT.items():
        v = np.array(p, dtype=np.float64) * scale
        out[name] = v
        m = _mirror(name)
        if m is not None:
            out[m] = v * np.array([-1.0, 1.0, 1.0])
    return out


def _frame(x_dir: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Rotation (w x y z) whose X axis is ``x_dir`` and whose Z axis leans to ``ref``."""
    x = x_dir / np.linalg.norm(x_dir)
    z = ref - np.dot(ref, x) * x
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    return quat.canonical(quat.from_matrix(np.stack([x, y, z], axis=1)))


def _children(names: Sequence[str]) -> Dict[str, List[str]]:
    ch: Dict[str, List[str]] = {n: [] for n in names}
    for n in names:
        p = PARENTS[n]
        if p is not None:
            ch[p].append(n)
    return ch


def rest_world_rotations(joints: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
    """World rest rotation of every node: bones point their X axis at their first bone
    child (a leaf along its parent; the head at ``d_top``); dummies: identity, except the
    weapon mounts, whose X points forward (-Y)."""
    ch = _children(BONE_NAMES + DUMMY_NAMES)
    out: Dict[str, np.ndarray] = {}
    for n in BONE_NAMES:
        kids = [c for c in ch[n] if c in BONE_NAMES]
        if n == "bau_Head":
            d = joints[_HEAD_TIP] - joints[n]
        elif n in ("b", "bad_Pelvis"):
            d = joints["bau_Neck"] - joints[n]            # up the body
        elif n == "bau_Spine":
            d = joints["bau_Spine1"] - joints[n]
        elif n.endswith("_Hand"):
            d = joints[n.replace("bau_", "bbu_").replace("_Hand", "_Finger1")] - joints[n]
        elif kids:
            d = joints[kids[0]] - joints[n]
        else:
            d = joints[n] - joints[PARENTS[n] or n]
        ref = np.array([0.0, 0.0, 1.0]) if n in _FLAT else np.array([0.0, -1.0, 0.0])
        out[n] = _frame(d, ref)
    for n in DUMMY_NAMES:
        if n in ("d_wpnL", "d_wpnR"):
            out[n] = _frame(np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0]))
        else:
            out[n] = np.array([1.0, 0.0, 0.0, 0.0])
    return out


@dataclass(frozen=True)
class SampleSkeleton:
    """The written skeleton plus what the other generators need from it."""

    bnc: BncFile
    #: World rest rotation (w x y z) and position of every node, computed from the written
    #: (rounded) local values, in file node order (bones, then dummies).
    world_rot: np.ndarray
    world_pos: np.ndarray

    def index(self, name: str) -> int:
        return self.bnc.index(name)


def _fk(bnc: BncFile) -> Tuple[np.ndarray, np.ndarray]:
    """World rest transforms of ``bnc``'s nodes (file order), from its local values."""
    n = bnc.num_nodes
    rot = np.zeros((n, 4))
    pos = np.zeros((n, 3))
    done = np.zeros(n, bool)
    local_r = quat.normalize(bnc.rotations.astype(np.float64))

    def visit(i: int) -> None:
        if done[i]:
            return
        p = int(bnc.parents[i])
        if p < 0:
            rot[i], pos[i] = local_r[i], bnc.translations[i]
        else:
            visit(p)
            rot[i] = quat.mul(rot[p], local_r[i])
            pos[i] = pos[p] + quat.rotate(rot[p], bnc.translations[i])
        done[i] = True

    for i in range(n):
        visit(i)
    return rot, pos


def build_skeleton(seed: int = 0) -> SampleSkeleton:
    """The sample's ``.bnc``: our proportions scaled by a seed-dependent factor in
    [0.95, 1.05], local values rounded to what the file holds (3 / 5 decimals)."""
    rng = np.random.default_rng([seed, 1])
    scale = float(np.round(rng.uniform(0.95, 1.05), 3))
    joints = joint_positions(scale)
    wrot = rest_world_rotations(joints)
    names = list(BONE_NAMES) + list(DUMMY_NAMES)
    index = {n: i for i, n in enumerate(names)}
    parents, trans, rots = [], [], []
    for n in names:
        p = PARENTS[n]
        if p is None:
            parents.append(-1)
            trans.append(joints[n])
            rots.append(wrot[n])
            continue
        parents.append(index[p])
        inv = quat.conj(wrot[p])
        trans.append(quat.rotate(inv, joints[n] - joints[p]))
        rots.append(quat.canonical(quat.mul(inv, wrot[n])))
    t = np.round(np.array(trans), 3) + 0.0           # + 0.0: no "-0.000" in the file
    r = np.round(np.array(rots), 5) + 0.0
    header = ["# meteor-anim sample character (generated; not game data)", "#\tskeleton"]
    bnc = BncFile.build(BONE_NAMES, DUMMY_NAMES, parents, t, r, header=header)
    wr, wp = _fk(bnc)
    return SampleSkeleton(bnc, wr, wp)
