"""Joints of another file onto the Meteor skeleton: name matching, bone maps, and the
transfer of each frame into native local keys.

Names match case- and separator-insensitively (``bau_L_Hand`` = ``Bau L Hand`` =
``BAU-L-HAND``); a bone map (JSON object ``{"source joint": "skeleton node" | null}``)
goes first and may also drop a source joint (``null``).

Two ways to move a joint, chosen from the file (see docs/authoring.md):

``local``
    the source joint's local frame *is* the skeleton node's: its local rotation (and, for
    the nodes the ``.amb`` stores a position of, its local translation) is copied.  A BVH
    whose joint offsets are the skeleton's rest translations (the project's own export,
    or Blender's re-export of it) is read this way.
``rest``
    the source rig's rest pose is the skeleton's rest pose, with other joint frames: each
    mapped node turns in the world as its source joint turns from its rest,
    ``W(t) = S(t) S0^-1 W0``, and moves by the same world displacement.  glTF files (rest
    = the nodes' own TRS) and other BVH rigs (rest = every channel zero) are read so.

All of it happens in native space: the source is converted first, through
:mod:`meteor_anim.spaces` only.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Tuple, Union

import numpy as np

from ..errors import FormatError, MeteorError
from ..model.skeleton import Skeleton
from ..runtime import quat
from .source import SourceMotion

__all__ = ["normalize_name", "load_bone_map", "JointMap", "map_joints", "retarget", "Retargeted"]

_SEP = re.compile(r"[\s_\-.:|/\\]+")
#: BVH offsets within this fraction of the skeleton's height count as the skeleton's
_OFFSET_TOL = 1e-3
#: travel of the hips smaller than this fraction of the height is not root motion
_TRAVEL_EPS = 1e-6

BoneMapArg = Union[None, str, Path, Mapping[str, Optional[str]]]


def normalize_name(name: str) -> str:
    """``"Bau L-Hand"`` -> ``"baulhand"``: what two joint names must share to match."""
    return _SEP.sub("", str(name)).casefold()


def load_bone_map(arg: BoneMapArg) -> Tuple[Dict[str, Optional[str]], Optional[str]]:
    """(source name -> skeleton name or None, where it came from) from a JSON file or a mapping."""
    if arg is None:
        return {}, None
    if isinstance(arg, Mapping):
        doc: object = dict(arg)
        where = "bone map"
    else:
        p = Path(arg)
        where = str(p)
        from ..formats import read_bytes
        raw = read_bytes(p, 16 << 20)
        try:
            doc = json.loads(raw.decode("utf-8-sig"))
        except UnicodeDecodeError as e:
            raise FormatError(f"not UTF-8 (byte {e.start})", p) from None
        except json.JSONDecodeError as e:
            raise FormatError(f"JSON: {e.msg} (column {e.colno})", p, line=e.lineno) from None
        except ValueError as e:  # e.g. an integer of 5,000 digits
            raise FormatError(f"JSON: {str(e)[:120]}", p) from None
        except RecursionError:
            raise FormatError("JSON nests too deeply", p) from None
    if not isinstance(doc, dict):
        raise FormatError('a bone map is a JSON object {"source joint": "skeleton node" or null}', where)
    out: Dict[str, Optional[str]] = {}
    for k, v in doc.items():
        if not isinstance(k, str) or not (v is None or isinstance(v, str)):
            raise FormatError(f"entry {str(k)[:40]!r}: values must be skeleton node names or null", where)
        out[k] = v
    return out, where


@dataclass(eq=False)
class JointMap:
    """``source_of[i]``: the source joint moving skeleton node ``i`` (-1: keeps its rest)."""

    source_of: np.ndarray
    unmapped: List[str]           # skeleton nodes left at rest
    unused: List[str]             # source joints that move nothing
    warnings: List[str] = field(default_factory=list)

    def pairs(self, skeleton: Skeleton, src: SourceMotion) -> Dict[str, str]:
        return {skeleton.names[i]: src.names[j] for i, j in enumerate(self.source_of.tolist()) if j >= 0}


def map_joints(skeleton: Skeleton, src: SourceMotion, bone_map: BoneMapArg = None) -> JointMap:
    """Match source joints to skeleton nodes (bone map first, then names)."""
    bmap, where = load_bone_map(bone_map)
    n = skeleton.num_nodes
    tgt_by: Dict[str, int] = {}
    for i, nm in enumerate(skeleton.names):
        tgt_by.setdefault(normalize_name(nm), i)
    src_by: Dict[str, List[int]] = {}
    for j, nm in enumerate(src.names):
        src_by.setdefault(normalize_name(nm), []).append(j)
    for lst in src_by.values():      # skin joints first
        lst.sort(key=lambda j: (not bool(src.preferred[j]), j))
    source_of = -np.ones(n, np.int64)
    used = np.zeros(len(src.names), bool)
    warns: List[str] = []
    for k, v in bmap.items():
        js = src_by.get(normalize_name(k))
        if not js:
            warns.append(f"{where}: {k!r} is not a joint of {Path(src.path).name}; entry ignored")
            continue
        j = js[0]
        used[j] = True               # claimed, even when mapped to null
        if v is None:
            continue
        hit = tgt_by.get(normalize_name(v))
        if hit is None:
            raise FormatError(f"entry {k!r}: the skeleton has no node {v!r}", where)
        i = hit
        if source_of[i] >= 0:
            raise FormatError(f"entry {k!r}: node {skeleton.names[i]!r} is already moved by "
                              f"{src.names[int(source_of[i])]!r}", where)
        source_of[i] = j
    for i, nm in enumerate(skeleton.names):
        if source_of[i] >= 0:
            continue
        for j in src_by.get(normalize_name(nm), []):
            if not used[j]:
                source_of[i] = j
                used[j] = True
                break
    if not (source_of >= 0).any():
        shown = ", ".join(src.names[:8]) + (" ..." if len(src.names) > 8 else "")
        raise MeteorError(f"{src.path}: no joint matches a node of the skeleton (joints: {shown}); "
                          "name them like the .bnc or pass --bone-map")
    unmapped = [skeleton.names[i] for i in range(n) if source_of[i] < 0]
    unused = [src.names[j] for j in range(len(src.names)) if not used[j]]
    return JointMap(source_of, unmapped, unused, warns)


# ---------------------------------------------------------------------------------------
# kinematics (float64, uniform scales)
# ---------------------------------------------------------------------------------------
def _fk(parents: np.ndarray, rot: np.ndarray, pos: np.ndarray, scale: np.ndarray
        ) -> Tuple[np.ndarray, np.ndarray]:
    """World rotations and positions of (F,J,·) local transforms with uniform scales (F,J)."""
    wr = np.empty_like(rot)
    wp = np.empty_like(pos)
    ws = np.empty_like(scale)
    for j, p in enumerate(parents.tolist()):
        if p < 0:
            wr[:, j], wp[:, j], ws[:, j] = rot[:, j], pos[:, j], scale[:, j]
        else:
            wr[:, j] = quat.mul(wr[:, p], rot[:, j])
            wp[:, j] = wp[:, p] + ws[:, p, None] * quat.rotate(wr[:, p], pos[:, j])
            ws[:, j] = ws[:, p] * scale[:, j]
    return wr, wp


def _height(world_pos: np.ndarray) -> float:
    """Extent along native Z (up) of a pose's joints."""
    return float(np.ptp(world_pos[:, 2])) if len(world_pos) else 0.0


def translation_nodes(skeleton: Skeleton) -> np.ndarray:
    """(N,) bool: the nodes whose position the ``.amb`` stores (bone 0 and every dummy)."""
    m = np.zeros(skeleton.num_nodes, bool)
    if skeleton.num_bones:
        m[skeleton.bone_nodes[0]] = True
    m[skeleton.dummy_nodes] = True
    return m


@dataclass(eq=False)
class Retargeted:
    rotations: np.ndarray       # (F,N,4) float64, native local
    translations: np.ndarray    # (F,N,3)
    mode: str                   # "local" | "rest"
    unit_scale: float           # source units per game unit
    root_motion: bool           # d_base travels
    warnings: List[str] = field(default_factory=list)


def _offsets_match(skeleton: Skeleton, src: SourceMotion, jm: JointMap, height: float) -> Optional[float]:
    """The scale at which the BVH's offsets are the skeleton's rest translations, or None."""
    from ..spaces import convert_positions
    rest = np.asarray(convert_positions(skeleton.rest_translations.astype(np.float64), "native", src.space, 1.0))
    pairs = [(i, j) for i, j in enumerate(jm.source_of.tolist())
             if j >= 0 and src.parents[j] >= 0 and np.linalg.norm(rest[i]) > 1e-4 * height]
    if len(pairs) < 2:
        return None
    r = np.array([rest[i] for i, _ in pairs])
    o = np.array([src.rest_pos[j] for _, j in pairs])
    s = float(np.median(np.linalg.norm(o, axis=1) / np.linalg.norm(r, axis=1)))
    if not s > 0:
        return None
    return s if np.abs(o - s * r).max() <= _OFFSET_TOL * s * height else None


def retarget(skeleton: Skeleton, src: SourceMotion, jm: JointMap, unit_scale: Optional[float] = None
             ) -> Retargeted:
    """Native local keys (F,N,·) of the skeleton following ``src`` (see the module doc)."""
    from ..spaces import DEFAULT_GLTF_SCALE, convert_positions, convert_rotations
    n = skeleton.num_nodes
    f = src.num_frames
    warns: List[str] = []
    t_parents = np.asarray(skeleton.parents, np.int64)
    t_rest_r = skeleton.rest_rotations.astype(np.float64)
    t_rest_p = skeleton.rest_translations.astype(np.float64)
    w0r, w0p = _fk(t_parents, t_rest_r[None], t_rest_p[None], np.ones((1, n)))
    height = max(_height(w0p[0]), 1e-9)
    mode = "rest"
    unit = unit_scale if unit_scale is not None else src.unit_scale
    if src.format in ("bvh", "blender"):     # the add-on's armature is the skeleton itself
        fit = _offsets_match(skeleton, src, jm, height)
        if fit is not None:
            mode = "local"
            unit = unit if unit is not None else fit
    if unit is None:
        if src.format == "gltf":
            unit = DEFAULT_GLTF_SCALE                  # glTF is metres; the project's metres per unit
        else:                                          # BVH has no unit: the rigs' heights say it
            hs = src.rest_height
            if hs is None:
                zr, zp = _fk(src.parents, src.rest_rot[None], src.rest_pos[None], src.rest_scale[None])
                hs = _height(np.asarray(convert_positions(zp[0], src.space, "native", 1.0)))
            unit = hs / height if hs > 1e-12 else DEFAULT_GLTF_SCALE
    if not (np.isfinite(unit) and unit > 0):
        raise MeteorError(f"{src.path}: cannot tell the length unit (scale {unit!r})")
    rot = np.asarray(convert_rotations(src.rot, src.space, "native"), np.float64)
    pos = np.asarray(convert_positions(src.pos, src.space, "native", unit), np.float64)
    r0 = np.asarray(convert_rotations(src.rest_rot, src.space, "native"), np.float64)
    p0 = np.asarray(convert_positions(src.rest_pos, src.space, "native", unit), np.float64)
    carries = translation_nodes(skeleton)
    out_r = np.broadcast_to(t_rest_r, (f, n, 4)).copy()
    out_p = np.broadcast_to(t_rest_p, (f, n, 3)).copy()
    so = jm.source_of
    if mode == "local":
        for i in range(n):
            j = int(so[i])
            if j >= 0:
                out_r[:, i] = rot[:, j]
                if carries[i]:
                    out_p[:, i] = pos[:, j]
    else:
        sr, sp = _fk(src.parents, rot, pos, src.scale)
        s0r, s0p = _fk(src.parents, r0[None], p0[None], src.rest_scale[None])
        wr = np.empty((f, n, 4))
        wp = np.empty((f, n, 3))
        for i in range(n):
            p = int(t_parents[i])
            j = int(so[i])
            pr = wr[:, p] if p >= 0 else np.broadcast_to(np.array([1.0, 0, 0, 0]), (f, 4))
            pp = wp[:, p] if p >= 0 else np.zeros((f, 3))
            if j >= 0:
                r = quat.mul(sr[:, j], quat.mul(quat.conj(s0r[0, j]), w0r[0, i]))
                out_r[:, i] = quat.mul(quat.conj(pr), r)
            else:
                r = quat.mul(pr, out_r[:, i])
            if j >= 0 and carries[i]:
                w_pos = w0p[0, i] + (sp[:, j] - s0p[0, j])
                out_p[:, i] = quat.rotate(quat.conj(pr), w_pos - pp)
            else:
                w_pos = pp + quat.rotate(pr, out_p[:, i])
            wr[:, i], wp[:, i] = r, w_pos
    moved = _root_motion(skeleton, out_r, out_p, so, height, src.root_motion_mode == "bake")
    out_r = np.asarray(quat.normalize(out_r), np.float64)
    _continuous(out_r)
    if not (np.all(np.isfinite(out_r)) and np.all(np.isfinite(out_p))):
        raise MeteorError(f"{src.path}: the transferred pose is not finite (degenerate rig?)")
    return Retargeted(out_r, out_p, mode, float(unit), moved, warns)


def _root_motion(skeleton: Skeleton, rot: np.ndarray, pos: np.ndarray, source_of: np.ndarray,
                 height: float, baked: bool = False) -> bool:
    """When ``d_base`` has no source joint, or the export's markers say its motion was baked
    onto the hips (``--root-motion bake``), and the hips travel, ``d_base`` takes the travel
    over the ground (native X, Y; relative to the first frame) and its children keep their
    world pose, so the game's root motion works.  A ``d_base`` the file has and holds still
    stays still: the game's own poses shift the hips by several units over a still
    ``d_base`` (P0 poses 20, 140, 150), and that is motion in place.  Returns whether
    ``d_base`` moves."""
    rm = skeleton.root_motion_node
    if rm is None:
        return False
    d = pos[:, rm] - pos[:1, rm]
    turn = quat.angle_between(rot[:, rm], rot[:1, rm])
    if np.abs(d).max(initial=0.0) > _TRAVEL_EPS * height or np.max(turn, initial=0.0) > 1e-6:
        return True                                   # d_base is animated: it carries the motion
    if source_of[rm] >= 0 and not baked:
        return False
    kids = [i for i in range(skeleton.num_nodes) if skeleton.parents[i] == rm and source_of[i] >= 0]
    if not kids:
        return False
    hips = kids[0]
    # travel of the hips in d_base's (rest) frame, projected on the ground plane
    r_d = rot[:, rm]
    world = quat.rotate(r_d, pos[:, hips])
    delta = world - world[:1]
    delta[:, 2] = 0.0
    if not np.abs(delta).max(initial=0.0) > _TRAVEL_EPS * height:
        return False
    par = int(skeleton.parents[rm])
    # d_base is the root in every game file; under a parent the step is in its frame
    step = delta if par < 0 else quat.rotate(quat.conj(_world_rot(skeleton, rot, par)), delta)
    pos[:, rm] = pos[:, rm] + step
    back = quat.rotate(quat.conj(r_d), delta)
    for c in range(skeleton.num_nodes):
        if skeleton.parents[c] == rm:
            pos[:, c] = pos[:, c] - back
    return True


def _world_rot(skeleton: Skeleton, rot: np.ndarray, node: int) -> np.ndarray:
    chain = []
    while node >= 0:
        chain.append(node)
        node = int(skeleton.parents[node])
    r = rot[:, chain[-1]]
    for k in reversed(chain[:-1]):
        r = quat.mul(r, rot[:, k])
    return r


def _continuous(q: np.ndarray) -> None:
    """Flip signs in place so each frame's quaternion is in the previous one's hemisphere."""
    if len(q) < 2:
        return
    d = np.einsum("fni,fni->fn", q[1:], q[:-1])
    s = np.cumprod(np.where(d < 0, -1.0, 1.0), axis=0)
    q[1:] *= s[..., None]
