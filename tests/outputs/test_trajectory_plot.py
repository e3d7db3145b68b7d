"""The simulate plot's view from above draws a world's outline, not its triangulation
(issue 26: a floor's quad diagonals crossed the picture)."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from meteor_anim.outputs.trajectory_plot import outline_edges


def _grid(nx: int, ny: int, flips: list) -> np.ndarray:
    """A flat nx x ny grid of unit quads, each cut into two triangles along either diagonal."""
    tris = []
    k = 0
    for i in range(nx):
        for j in range(ny):
            a, b, c, d = (i, j, 0), (i + 1, j, 0), (i + 1, j + 1, 0), (i, j + 1, 0)
            if flips[k % len(flips)]:
                tris += [(a, b, c), (a, c, d)]
            else:
                tris += [(a, b, d), (b, c, d)]
            k += 1
    return np.array(tris, dtype=float)


def _is_axis_aligned(e: np.ndarray) -> bool:
    return int(np.count_nonzero(np.abs(e[1] - e[0]) > 1e-9)) == 1


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 6), st.integers(1, 6), st.lists(st.booleans(), min_size=1, max_size=8))
def test_a_flat_grid_shows_only_its_border(nx: int, ny: int, flips: list) -> None:
    e = outline_edges(_grid(nx, ny, flips))
    assert len(e) == 2 * (nx + ny)
    assert all(_is_axis_aligned(x) for x in e)                   # no diagonal
    on_border = (np.isin(e[:, :, 0], (0, nx)).all(axis=1) | np.isin(e[:, :, 1], (0, ny)).all(axis=1))
    assert on_border.all()


def test_a_box_shows_its_twelve_edges_welded_or_not() -> None:
    v = np.array([[x, y, z] for x in (0, 2) for y in (0, 3) for z in (0, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tri = np.array([[v[a], v[b], v[c]] for a, b, c, d in quads for (a, b, c) in ((a, b, c), (a, c, d))])
    e = outline_edges(tri)
    assert len(e) == 12 and all(_is_axis_aligned(x) for x in e)
    jitter = tri + np.random.default_rng(0).uniform(-1e-6, 1e-6, tri.shape)   # the same box, unwelded
    assert len(outline_edges(jitter)) == 12


def test_a_step_keeps_the_edge_where_the_floor_bends() -> None:
    # two flat quads meeting at x = 1, the second tilted up: their shared edge is a shape edge
    flat = [((0, 0, 0), (1, 0, 0), (1, 1, 0)), ((0, 0, 0), (1, 1, 0), (0, 1, 0))]
    ramp = [((1, 0, 0), (2, 0, 1), (2, 1, 1)), ((1, 0, 0), (2, 1, 1), (1, 1, 0))]
    e = outline_edges(np.array(flat + ramp, float))
    xs = sorted({(round(a[0], 6), round(b[0], 6)) for a, b in e})
    assert (1.0, 1.0) in xs and len(e) == 7                      # 6 border edges + the bend
