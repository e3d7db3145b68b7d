"""Weapon trails as the remake's ``WeaponTrail`` draws them.

While a pose's trail window is open (its last ``Drag`` block, ``PoseStatus.ChangeWeaponTrail``
about lines 1407-1416, ``WeaponLoader.ChangeWeaponTrail`` 941-955) the trail of each hand
records a point per update: the world positions of its ``d_wpn?S`` and ``d_wpn?E``
dummies.  A point lives ``Drag.Time`` seconds (``_lifeTime``, ``RemoveOldPoints``); the
ribbon joins consecutive points by two triangles between the two segments
(``WeaponTrail.Update``, the mesh part), in the Drag colour at alpha 0.5.  Sizes are not
set, so the ribbon passes exactly through the dummies.  (The remake adds a point only
after the holder moved 0.1 units and smooths with Catmull-Rom; here the points are the
ticks or samples given, every ``step`` seconds when sampled.)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

__all__ = ["TrailSpec", "trail_spec", "ribbon", "ribbon_at", "sample_times", "TRAIL_ALPHA", "SAMPLE_STEP"]

#: the ribbon's opacity (``dragC.a = 0.5``)
TRAIL_ALPHA = 0.5
#: seconds between sampled trail points when a render samples a pose (the game's 60 Hz tick)
SAMPLE_STEP = 1.0 / 60.0


@dataclass(frozen=True)
class TrailSpec:
    """One pose's trail window: open from ``t0`` to ``t1`` s, points live ``life`` s."""

    t0: float
    t1: float
    life: float
    color: Tuple[int, int, int]


def trail_spec(pose, timing) -> Optional[TrailSpec]:
    """The trail window of a pose (``formats.pos.Pose`` and its ``PoseTiming``), or None."""
    if not pose.drags or timing is None or timing.drag_seconds is None:
        return None
    d = pose.drags[-1]
    t0, t1 = timing.drag_seconds
    life = float(d.time) if d.time is not None and np.isfinite(d.time) and d.time > 0 else 0.0
    color = tuple(int(min(max(c, 0), 255)) for c in (d.color or (255, 255, 255)))
    return TrailSpec(float(t0), float(t1), life, (color[0], color[1], color[2]))


def ribbon(points: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Vertices (2K,3) and triangles (2(K-1),3) of the ribbon through K points (K,2,3)
    (start, end dummy of each), in the remake's index order."""
    pts = np.asarray(points, np.float64).reshape(-1, 2, 3)
    k = len(pts)
    verts = pts.reshape(-1, 3)
    if k < 2:
        return verts, np.zeros((0, 3), np.int64)
    n = np.arange(1, k)
    a, b, c, d = 2 * (n - 1), 2 * (n - 1) + 1, 2 * n, 2 * n + 1
    tris = np.stack([np.stack([a, b, c], 1), np.stack([d, c, b], 1)], 1).reshape(-1, 3)
    return verts, tris


def ribbon_at(times: np.ndarray, segments: np.ndarray, t: float, spec: TrailSpec
              ) -> List[Tuple[np.ndarray, np.ndarray]]:
    """Per hand, the ribbon (vertices, triangles) at time ``t`` from points made at
    ``times`` (K,) with segments (K,H,2,3): the points made while the window was open, at
    most ``t``, younger than the life time."""
    times = np.asarray(times, np.float64)
    seg = np.asarray(segments, np.float64)
    keep = (times >= spec.t0 - 1e-9) & (times <= spec.t1 + 1e-9) & (times <= t + 1e-9) & (t - times < spec.life)
    out = []
    for h in range(seg.shape[1] if seg.ndim == 4 else 0):
        pts = seg[keep, h]
        pts = pts[np.isfinite(pts).all(axis=(1, 2))]
        out.append(ribbon(pts))
    return out


def sample_times(spec: TrailSpec, frame_times: Sequence[float], step: float = SAMPLE_STEP) -> np.ndarray:
    """The times at which to record trail points so that every frame in ``frame_times`` has
    its trail: every ``step`` s through the window, plus each frame time inside it."""
    if spec.life <= 0 or spec.t1 < spec.t0:
        return np.zeros(0)
    grid = np.arange(spec.t0, spec.t1 + 1e-9, step)
    ft = np.asarray(frame_times, np.float64)
    inside = ft[(ft >= spec.t0) & (ft <= spec.t1)]
    return np.unique(np.concatenate([grid, inside, [spec.t1]]))
