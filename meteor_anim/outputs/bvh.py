"""BVH export: the skeleton (bones and dummies) and the chosen poses at a fixed frame rate.

Layout (the contract; docs/export.md has the details):

- Space: glTF's, right-handed **Y up**, metres (``--scale``), converted through
  :mod:`meteor_anim.spaces`.  Blender's BVH importer defaults (Forward ``-Z``, Up ``Y``)
  read it the right way up.
- Hierarchy: every skeleton node, parents first, with its rest translation as ``OFFSET``.
  One root (``d_base`` in the game's files) is the ``ROOT``; several roots are wrapped in
  a ``ROOT root`` that never moves.
- Channels: the root has ``Xposition Yposition Zposition Zrotation Xrotation Yrotation``;
  other joints ``Zrotation Xrotation Yrotation``, plus the three position channels first
  when the joint's local translation changes in the exported frames (bone ``b``, the
  hips, always does).  A position channel holds the joint's whole local translation (it
  replaces ``OFFSET``, which is the rest value), as Blender's importer reads it.
- Rotations: the node's whole local rotation (BVH joints have no rest orientation),
  as ``R = Rz Rx Ry`` in degrees, unwrapped along each pose so curves do not jump by 360.
- Motion: every chosen pose resampled on a ``1/fps`` grid (default 30 fps) with the
  pose's own clock (segment speeds, loops), the poses one after the other in one file.
  Which frames belong to which pose is in the sidecar ``p{N}.bvh.json``.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .. import _atomic
from ..runtime import quat
from ..runtime.sample import sample
from ..spaces import convert_positions, convert_rotations
from .pose_table import clips_table
from .prepare import ExportClip
from .rest import rest_pose

if TYPE_CHECKING:
    from ..model.character import Character

__all__ = ["build_bvh", "export_bvh", "BvhBuild", "euler_zxy", "sidecar_path", "BVH_FPS"]

#: frames per second of the written motion (the game's own rate)
BVH_FPS = 30
#: decimals written: degrees and metres (1e-4 degree, 1e-6 m)
ROT_DECIMALS = 4
POS_DECIMALS = 6
#: translation changes smaller than this fraction of the height do not earn position channels
POS_EPS = 1e-6


def sidecar_path(path: os.PathLike) -> Path:
    """``OUT/p0.bvh`` -> ``OUT/p0.bvh.json``."""
    p = Path(path)
    return p.with_name(p.name + ".json")


def euler_zxy(m: np.ndarray) -> np.ndarray:
    """Angles (z, x, y) in radians with ``m = Rz(z) @ Rx(x) @ Ry(y)`` for rotation matrices
    (..., 3, 3).

    ``x`` comes from ``atan2`` (well conditioned at the poles, unlike ``asin``), ``y`` from
    the third row, and ``z`` from what is left, ``m @ Ry(y)^T @ Rx(x)^T``: near the pole
    (x = +-90 degrees) y is poorly determined, but any y is then matched by the z it
    implies, so the angles always rebuild ``m``."""
    m = np.asarray(m, dtype=np.float64)
    x = np.arctan2(m[..., 2, 1], np.hypot(m[..., 2, 0], m[..., 2, 2]))
    y = np.arctan2(-m[..., 2, 0], m[..., 2, 2])
    cy, sy = np.cos(y), np.sin(y)
    # Rz(z) = m Ry(y)^T Rx(x)^T, whose first column is m @ (cy, 0, sy) (Rx leaves x alone)
    a00 = m[..., 0, 0] * cy + m[..., 0, 2] * sy
    a10 = m[..., 1, 0] * cy + m[..., 1, 2] * sy
    z = np.arctan2(a10, a00)
    return np.stack([z, x, y], axis=-1)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    return np.asarray(quat.to_matrix(np.asarray(q, dtype=np.float64)), dtype=np.float64)


class BvhBuild:
    """The BVH text, the sidecar document and the layout facts."""

    def __init__(self, text: bytes, sidecar: Dict[str, Any], stats: Dict[str, Any]) -> None:
        self.text = text
        self.sidecar = sidecar
        self.stats = stats


def _sample_clip(c: ExportClip, fps: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local pose of ``c`` at ``j / fps`` for every j with ``j / fps <= duration``: one pass
    on the game's clock (``PoseTiming.locate``), the loop not repeated."""
    n = int(math.floor(c.duration * fps + 1e-6)) + 1
    t = np.arange(n, dtype=np.float64) / fps
    ka, kb, alpha = c.clip.locate(t, looping=False)
    rot, trans = sample(np.ascontiguousarray(c.rotations, np.float32), np.ascontiguousarray(c.translations, np.float32),
                        ka, kb, alpha.astype(np.float32))
    return t, np.asarray(rot), np.asarray(trans)


def build_bvh(character: "Character", clips: Sequence[ExportClip], *, scale: float, root_motion: str = "keep",
              fps: int = BVH_FPS, name: Optional[str] = None) -> BvhBuild:
    """The BVH of ``character`` with ``clips`` one after the other (see module doc)."""
    sk = character.skeleton
    n = sk.num_nodes
    rest = rest_pose(sk, scale)
    rest_pos, rest_rot, height, children, roots = (rest.translations, rest.rotations, rest.height, rest.children,
                                                   rest.roots)

    # frames -----------------------------------------------------------------------
    ranges: List[Tuple[int, int]] = []
    rots, poss = [], []
    first = 0
    for c in clips:
        _, r, p = _sample_clip(c, fps)
        rots.append(r)
        poss.append(p)
        ranges.append((first, len(r)))
        first += len(r)
    if rots:
        rot = np.concatenate(rots).astype(np.float64)
        pos = np.concatenate(poss).astype(np.float64)
    else:  # no pose: one frame of the rest pose, so the file still loads
        rot = rest_rot[None].copy()
        pos = rest_pos[None].copy()
    rot = np.asarray(convert_rotations(rot, "native", "gltf"), np.float64) if rots else rot
    pos = np.asarray(convert_positions(pos, "native", "gltf", scale), np.float64) if rots else pos
    frames = len(rot)

    # which joints need position channels ---------------------------------------------
    moves = np.abs(pos - rest_pos[None]).max(axis=(0, 2)) > POS_EPS * max(height, 1e-9)
    wrapper = len(roots) > 1
    has_pos = moves.copy()
    if not wrapper:
        has_pos[roots] = True

    # angles, unwrapped along each pose -------------------------------------------------
    ang = np.degrees(euler_zxy(_quat_matrix(rot)))          # (F, N, 3) as z, x, y
    for a, cnt in ranges:
        if cnt > 1:
            ang[a:a + cnt] = np.degrees(np.unwrap(np.radians(ang[a:a + cnt]), axis=0))

    # hierarchy text ----------------------------------------------------------------------
    names = [_joint_name(s, i) for i, s in enumerate(sk.names)]
    lines: List[str] = ["HIERARCHY"]
    column_blocks: List[np.ndarray] = []   # per joint, in channel order (frames, k)
    fmt_parts: List[str] = []
    pf = f"%.{POS_DECIMALS}f"
    rf = f"%.{ROT_DECIMALS}f"
    if wrapper:
        lines += ["ROOT root", "{", "  OFFSET 0.000000 0.000000 0.000000",
                  "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
        column_blocks.append(np.zeros((frames, 6)))
        fmt_parts += [pf] * 3 + [rf] * 3
    depth0 = 1 if wrapper else 0
    # iterative depth-first walk (a deep chain cannot exhaust recursion)
    stack: List[Tuple[int, int, bool]] = [(r, depth0, True) for r in reversed(roots)]
    while stack:
        i, depth, opening = stack.pop()
        ind = "  " * depth
        if not opening:
            lines.append(ind + "}")
            continue
        kw = "ROOT" if (depth == 0) else "JOINT"
        o = rest_pos[i]
        lines += [f"{ind}{kw} {names[i]}", ind + "{", f"{ind}  OFFSET {o[0]:.6f} {o[1]:.6f} {o[2]:.6f}"]
        if has_pos[i]:
            lines.append(f"{ind}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
            column_blocks.append(np.concatenate([pos[:, i], ang[:, i]], axis=1))
            fmt_parts += [pf] * 3 + [rf] * 3
        else:
            lines.append(f"{ind}  CHANNELS 3 Zrotation Xrotation Yrotation")
            column_blocks.append(ang[:, i])
            fmt_parts += [rf] * 3
        stack.append((i, depth, False))
        if not children[i]:
            e = _end_site(o, height)
            lines += [f"{ind}  End Site", f"{ind}  {{", f"{ind}    OFFSET {e[0]:.6f} {e[1]:.6f} {e[2]:.6f}",
                      f"{ind}  }}"]
        for ch in reversed(children[i]):
            stack.append((ch, depth + 1, True))
    if wrapper:
        lines.append("}")
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / fps:.8f}"]
    data = np.concatenate(column_blocks, axis=1)
    data[np.abs(data) < 0.5 * 10.0 ** -POS_DECIMALS] = 0.0   # no "-0.000000"
    row_fmt = " ".join(fmt_parts)
    body = "\n".join([row_fmt % tuple(r) for r in data.tolist()])
    text = ("\n".join(lines) + "\n" + body + "\n").encode("ascii")

    table = clips_table(character, clips, fmt="bvh", scale=scale, root_motion=root_motion)
    side = {"bvh": name, "fps": fps, "frame_time": 1.0 / fps, "frames": frames,
            "channels": int(data.shape[1]), "rotation_order": "ZXY", "angles": "degrees",
            "position_channels": [names[i] for i in range(n) if has_pos[i]],
            "clips": [{"id": c.pose.id, "name": c.pose.name, "first_frame": a, "frames": cnt,
                       "duration": round(c.duration, 6)} for c, (a, cnt) in zip(clips, ranges)],
            "pose_table": table}
    stats = {"nodes": n, "frames": frames, "channels": int(data.shape[1]), "animations": len(clips)}
    return BvhBuild(text, side, stats)


def _joint_name(name: str, i: int) -> str:
    """BVH names are single tokens; keep the .bnc names (they have no spaces) and only
    patch what a reader would split on."""
    s = "_".join(str(name).split())
    return s or f"node{i}"


def _end_site(offset: np.ndarray, height: float) -> np.ndarray:
    """A short tip for a leaf joint, along its own offset (Blender uses it as the bone's tail)."""
    ln = float(np.linalg.norm(offset))
    if ln > 1e-9:
        return offset * min(0.5, 0.05 * height / ln) if height > 0 else offset * 0.5
    return np.array([0.0, 0.02 * max(height, 1e-3), 0.0])


def export_bvh(character: "Character", clips: Sequence[ExportClip], path: os.PathLike, *, scale: float,
               root_motion: str = "keep", overwrite: bool = False, fps: int = BVH_FPS,
               on_built: Optional[Callable[[], None]] = None,
               weapon: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """Write ``path`` and its sidecar ``path + ".json"`` as a pair
    (:func:`meteor_anim._atomic.atomic_write_files`): after a failure both are the old
    files (or both absent).  ``weapon`` (``Weapon.describe()`` or None) goes into the sidecar.  ``on_built()`` is called between building and writing."""
    path = Path(path)
    side_path = sidecar_path(path)
    build = build_bvh(character, clips, scale=scale, root_motion=root_motion, fps=fps, name=path.name)
    # the BVH is the skeleton only; the sidecar names the weapon the character holds (issue 23)
    build.sidecar["weapon"] = weapon
    side = json.dumps(build.sidecar, ensure_ascii=False, indent=1).encode("utf-8")
    if on_built is not None:
        on_built()
    # both new or both old, also when the disk fills up or a rename fails (issue 15)
    _atomic.atomic_write_files([(side_path, side), (path, build.text)], overwrite=overwrite)
    return {**build.stats, "bytes": len(build.text) + len(side), "warnings": [], "path": str(path),
            "sidecar": str(side_path)}
