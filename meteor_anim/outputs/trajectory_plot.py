"""A picture of a simulated trajectory: the path over the world seen from above, and the
height over time (matplotlib, drawn off-screen; written atomically as PNG)."""
from __future__ import annotations

import io
import os
from typing import Any, Dict, Optional, Union

import numpy as np

from .._atomic import atomic_write_bytes
from ..motion.world import World


def outline_edges(tri: np.ndarray, cos_same: float = 0.9999) -> np.ndarray:
    """(E,2,3) edges of triangles ``(T,3,3)`` that show a shape: edges of one triangle only
    (the border) and edges between two triangles that are not in one plane (a step, a wall's
    foot); an edge inside a flat surface (the diagonal of a floor quad) is left out.
    Vertices are matched by position (1e-4 units), so unwelded meshes work too."""
    tri = np.asarray(tri, dtype=np.float64).reshape(-1, 3, 3)
    if not len(tri):
        return np.zeros((0, 2, 3))
    _, vid = np.unique(np.round(tri.reshape(-1, 3), 4), axis=0, return_inverse=True)
    vid = vid.reshape(-1, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    a = np.concatenate([vid[:, [0, 1]], vid[:, [1, 2]], vid[:, [2, 0]]])          # (3T, 2)
    face = np.tile(np.arange(len(tri)), 3)
    ends = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])     # (3T, 2, 3)
    key = np.sort(a, axis=1)
    _, edge, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    edge = edge.reshape(-1)
    keep = count[edge] != 2                      # border (1) or non-manifold (3+): shown
    pair = np.flatnonzero(count[edge] == 2)
    if len(pair):
        order = pair[np.argsort(edge[pair], kind="stable")]
        first, second = order[0::2], order[1::2]
        bent = np.abs(np.einsum("ij,ij->i", n[face[first]], n[face[second]])) < cos_same
        keep[first[bent]] = True                 # one of the two copies
    return ends[keep]


def plot_png(result: Dict[str, Any], world: Optional[World] = None, title: str = "") -> bytes:
    """PNG bytes: left, x-y path over the world's triangles (from above, native axes);
    right, z of the feet over time with ground/wall contacts marked."""
    import matplotlib
    matplotlib.use("Agg", force=True)
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.figure import Figure

    ticks = result["ticks"]
    t = np.array([r["t"] for r in ticks], dtype=float)
    p = np.array([r["position"] for r in ticks], dtype=float).reshape(-1, 3)
    ground = np.array([r["on_ground"] for r in ticks], dtype=bool)
    wall = np.array([r["touching_wall"] for r in ticks], dtype=bool)
    fig = Figure(figsize=(11, 5), dpi=100)
    top, side = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.3]})
    pad = 40.0
    lo, hi = p[:, :2].min(axis=0) - pad, p[:, :2].max(axis=0) + pad
    if world is not None:
        tri = world.vertices[world.faces]
        keep = ((tri[:, :, 0].max(axis=1) >= lo[0]) & (tri[:, :, 0].min(axis=1) <= hi[0]) &
                (tri[:, :, 1].max(axis=1) >= lo[1]) & (tri[:, :, 1].min(axis=1) <= hi[1]))
        tri = tri[keep]
        if len(tri):
            z = tri[:, :, 2].mean(axis=1)
            shade = (z - z.min()) / max(1e-9, float(np.ptp(z)))
            # faces filled without their edges, then only the outline: a floor's quads are two
            # triangles each, and their shared diagonals are not in the world (issue 26)
            # opaque (the grey over white it used to blend to) and not antialiased: two
            # see-through, antialiased triangles show their seam as a faint diagonal
            order = np.argsort(z, kind="stable")           # higher faces drawn over lower ones
            tri, shade = tri[order], shade[order]
            alpha = 0.15 + 0.5 * shade[:, None]
            rgb = 1.0 - alpha * (1.0 - np.array([0.6, 0.6, 0.65]))
            top.add_collection(PolyCollection(tri[:, :, :2], facecolors=rgb, edgecolors="none", linewidths=0,
                                              antialiaseds=False))
            top.add_collection(LineCollection(list(outline_edges(tri)[:, :, :2]), colors=[(0.3, 0.3, 0.35, 0.6)],
                                              linewidths=0.6))
    top.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=1.5, label="path")
    top.plot(p[:1, 0], p[:1, 1], "o", color="tab:green", label="start")
    top.plot(p[-1:, 0], p[-1:, 1], "s", color="tab:red", label="end")
    if wall.any():
        top.plot(p[wall, 0], p[wall, 1], ".", color="tab:orange", ms=4, label="touching a wall")
    top.set_xlim(lo[0], hi[0])
    top.set_ylim(lo[1], hi[1])
    top.set_aspect("equal")
    top.set_xlabel("x")
    top.set_ylabel("y")
    top.set_title("from above (native axes)")
    top.legend(loc="best", fontsize=8)
    side.plot(t, p[:, 2], "-", color="tab:blue", lw=1.5, label="feet z")
    if ground.any():
        side.plot(t[ground], p[ground, 2], ".", color="tab:green", ms=3, label="on the ground")
    if wall.any():
        side.plot(t[wall], p[wall, 2], ".", color="tab:orange", ms=3, label="touching a wall")
    side.set_xlabel("t (s)")
    side.set_ylabel("z")
    side.set_title("height over time")
    side.grid(alpha=0.3)
    side.legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def write_plot(path: Union[str, "os.PathLike[str]"], result: Dict[str, Any], world: Optional[World] = None,
               title: str = "", overwrite: bool = True) -> None:
    """Draw :func:`plot_png` and write it atomically."""
    atomic_write_bytes(path, plot_png(result, world, title), overwrite=overwrite)
