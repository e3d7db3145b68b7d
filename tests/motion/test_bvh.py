"""The batched capsule queries (motion/bvh.py) against coal's (World), on random capsules in
the benchmark's rooms and in random triangle soups: the same triangles, distances and
normals within 1e-6, sweeps that stop at the same place on the same contacts."""
from __future__ import annotations

import functools
from typing import Tuple

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim.motion import World
from meteor_anim.motion import world as W
from meteor_anim.motion.bvh import BYTES_PER_TRIANGLE, TriangleTree, tree_of
from meteor_anim.motion.scene import closed_room
from meteor_anim.motion.world import capsule_shape

TOL = 1e-6
#: an axis nearer a triangle than this is, for coal, touching it
AXIS_TOL = 1e-5
#: a sweep's contact this much beyond the gap did not stop it where it touches
SWEEP_SETTLED = 1e-3
R, H = 8.0, 32.0


@functools.lru_cache(maxsize=None)
def _room(seed: int) -> World:
    return World.from_scene(closed_room(crates=77 if seed == 0 else 40, seed=seed))


@functools.lru_cache(maxsize=None)
def _soup(seed: int) -> World:
    """Random triangles of every size and slant, some sharing edges (a fan), in a 200-wide box."""
    rng = np.random.default_rng(seed)
    n = 300
    a = rng.uniform(-100, 100, (n, 3))
    v = np.concatenate([a, a + rng.normal(0, 30, (n, 3)), a + rng.normal(0, 10, (n, 3))])
    f = np.stack([np.arange(n), np.arange(n) + n, np.arange(n) + 2 * n], axis=1)
    fan = np.stack([np.zeros(20, np.int64), np.arange(1, 21), np.arange(2, 22)], axis=1)
    return World(v, np.concatenate([f, fan]), "<soup>")


def _world(kind: int) -> World:
    return _room(kind) if kind < 3 else _soup(kind)


_centers = st.tuples(st.floats(-330, 330), st.floats(-330, 330), st.floats(-30, 230))
_shapes = st.sampled_from([(8.0, 32.0), (0.5, 9.0), (0.01, 0.02), (3.0, 6.0)])


def _coal(world: World, radius: float, height: float, c: np.ndarray, margin: float) -> dict:
    found, complete = world.contacts(capsule_shape(radius, height), c, margin)
    assert complete
    return {ct.triangle: ct for ct in found}


@settings(max_examples=150, deadline=None)
@given(kind=st.integers(0, 4), cs=st.lists(_centers, min_size=1, max_size=12), shape=_shapes,
       margin=st.floats(0.0, 24.0))
def test_near_is_coals_contacts(kind: int, cs: list, shape: Tuple[float, float], margin: float) -> None:
    world = _world(kind)
    radius, height = shape
    c = np.array(cs)
    res = tree_of(world).near(c, radius, height, margin)
    assert res.complete.all()
    for i in range(len(c)):
        want = _coal(world, radius, height, c[i], margin)
        got = {int(res.triangle[i, k]): k for k in range(res.counts[i])}
        # a triangle right at the margin may fall on either side of it
        edge = {t for t, ct in want.items() if abs(ct.distance - margin) < TOL}
        edge |= {t for t, k in got.items() if abs(res.distance[i, k] - margin) < TOL}
        assert set(want) - edge == set(got) - edge
        for t in set(want) & set(got):
            k = got[t]
            assert np.isfinite(res.distance[i, k]) and abs(np.linalg.norm(res.normal[i, k]) - 1.0) < TOL
            if res.distance[i, k] < -radius + AXIS_TOL:
                # the axis touches the triangle: coal's GJK calls a segment within its own
                # tolerance crossing and its EPA then answers badly (-1.8e308 and a NaN normal
                # for a sphere centred on the floor, a 320-unit sideways push for an axis 6e-8
                # from a diagonal): checked apart, in test_deep_overlaps_are_coals
                assert -radius - height <= res.distance[i, k]
                continue
            assert abs(res.distance[i, k] - want[t].distance) < TOL
            assert np.abs(res.normal[i, k] - want[t].normal).max() < TOL


def test_deep_overlaps_are_coals() -> None:
    """Capsules whose axes cross triangles (at random, so not within a hair of an edge): the
    same depth as coal's EPA; the normal too where the way out is unique."""
    world = _room(0)
    rng = np.random.default_rng(11)
    c = np.column_stack([rng.uniform(-300, 300, 1500), rng.uniform(-300, 300, 1500), rng.uniform(-10, 70, 1500)])
    res = tree_of(world).near(c, R, H, 0.0)
    deep = 0
    for i in range(len(c)):
        want = _coal(world, R, H, c[i], 0.0)
        for k in range(res.counts[i]):
            ct = want[int(res.triangle[i, k])]
            if res.distance[i, k] < -R - AXIS_TOL:
                deep += 1
                assert abs(res.distance[i, k] - ct.distance) < TOL
                if abs(float(np.dot(res.normal[i, k], ct.normal))) < 1 - TOL:
                    assert np.abs(res.normal[i, k] - ct.normal).max() < TOL
    assert deep > 100


@settings(max_examples=100, deadline=None)
@given(kind=st.integers(0, 4), cs=st.lists(_centers, min_size=1, max_size=12), shape=_shapes)
def test_distance_and_overlaps_are_coals(kind: int, cs: list, shape: Tuple[float, float]) -> None:
    world = _world(kind)
    radius, height = shape
    c = np.array(cs)
    tree = tree_of(world)
    d = tree.distance(c, radius, height)
    over = tree.overlaps(c, radius, height)
    cap = capsule_shape(radius, height)
    for i in range(len(c)):
        want = world.distance(cap, c[i])
        if d[i] < -radius + AXIS_TOL:     # coal's GJK tolerance (see test_near_is_coals_contacts)
            assert -radius - height <= d[i] and (want < -radius + 1e-5 or want < -1e300)
            assert over[i]
            continue
        assert abs(d[i] - want) < TOL
        if abs(want) > TOL:
            assert over[i] == world.overlaps(cap, *c[i].tolist()) == (want < 0)


@settings(max_examples=60, deadline=None)
@given(kind=st.integers(0, 4), seed=st.integers(0, 2 ** 32 - 1), gap=st.sampled_from([0.0, 0.01]))
def test_sweeps_are_worlds(kind: int, seed: int, gap: float) -> None:
    """The batched sweep goes as far as World.sweep and is stopped by the same contacts (tied
    ones may come in another order)."""
    world = _world(kind)
    tree = tree_of(world)
    rng = np.random.default_rng(seed)
    c = np.column_stack([rng.uniform(-300, 300, 40), rng.uniform(-300, 300, 40), rng.uniform(17, 190, 40)])
    c = c[tree.distance(c, R, H) > gap + 0.01]
    if not len(c):
        return
    u = rng.normal(size=(len(c), 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    length = rng.uniform(0, 150, len(c))
    sw = tree.sweep(c, u, length, R, H, gap)
    cap = capsule_shape(R, H)
    for i in range(len(c)):
        hit = world.sweep(cap, c[i], u[i], length[i], gap)
        end = c[i] + u[i] * sw.travel[i]
        assert world.distance(cap, end) > gap - TOL          # never into anything
        if hit.contact is not None and hit.contact.distance > gap + SWEEP_SETTLED:
            # World.sweep took its one-step shortcut for a face contact and the closest point
            # left the face (over a rim): it stopped short, safe but early; ours goes on
            assert sw.travel[i] >= hit.travel - TOL
            continue
        assert abs(hit.travel - sw.travel[i]) < TOL
        assert (hit.contact is None) == (sw.triangle[i] < 0)
        if hit.contact is not None:
            ours = {int(sw.near.triangle[i, k]): sw.near.normal[i, k] for k in range(sw.near.counts[i])}
            theirs = {t.triangle: t.normal for t in hit.ties}
            # the same contacts, but for triangles met at a shared edge or corner (the same
            # point, the same normal): there either library may list one or both
            for t in set(ours) ^ set(theirs):
                n = ours.get(t, theirs.get(t))
                assert any(np.abs(n - m).max() < TOL for m in list(ours.values()) + list(theirs.values())
                           if m is not n)
            assert any(np.abs(sw.normal[i] - m).max() < TOL for m in theirs.values())
            assert sw.triangle[i] in ours and np.abs(sw.normal[i] - ours[int(sw.triangle[i])]).max() == 0.0


def test_sweeps_never_tunnel() -> None:
    """A capsule fired at 10,000 units a tick at a 1-unit wall stops short of it."""
    world = World.from_scene({"boxes": [{"min": [50, -100, -100], "max": [51, 100, 100]}]})
    c = np.array([[0.0, float(y), 0.0] for y in np.linspace(-50, 50, 11)])
    u = np.tile([1.0, 0.0, 0.0], (len(c), 1))
    sw = tree_of(world).sweep(c, u, 1e4, R, H, 0.01)
    assert np.allclose(sw.travel, 50 - R - 0.01, atol=1e-6)
    assert (sw.triangle >= 0).all()
    assert np.allclose(sw.normal, [-1.0, 0.0, 0.0], atol=1e-6)


def test_settings_are_worlds() -> None:
    from meteor_anim.motion import _bvh_kernels as K
    assert K.APPROACH_EPS == W._APPROACH_EPS


def test_a_full_list_is_marked_incomplete() -> None:
    world = _room(0)
    res = tree_of(world).near(np.array([[0.0, 0.0, 16.0]]), R, H, 500.0, max_contacts=16)
    assert res.counts[0] == 16 and not res.complete[0]
    full = tree_of(world).near(np.array([[0.0, 0.0, 16.0]]), R, H, 500.0, max_contacts=2048)
    assert full.complete[0] and full.counts[0] > 16


def test_big_soup_matches_coal_and_stays_in_its_budget() -> None:
    """20,000 random small triangles: the same contacts as coal, and the tree's memory within
    BYTES_PER_TRIANGLE a triangle."""
    rng = np.random.default_rng(7)
    n = 20_000
    a = rng.uniform(-1000, 1000, (n, 3))
    v = np.concatenate([a, a + rng.normal(0, 3, (n, 3)), a + rng.normal(0, 3, (n, 3))])
    f = np.stack([np.arange(n), np.arange(n) + n, np.arange(n) + 2 * n], axis=1)
    world = World(v, f)
    tree = TriangleTree(world.vertices, world.faces)
    assert tree.nbytes <= BYTES_PER_TRIANGLE * tree.triangle_count + 144
    c = rng.uniform(-1000, 1000, (200, 3))
    res = tree.near(c, R, H, 20.0)
    for i in range(len(c)):
        want = _coal(world, R, H, c[i], 20.0)
        assert set(want) == set(res.triangle[i, :res.counts[i]].tolist())
        for k in range(res.counts[i]):
            assert abs(res.distance[i, k] - want[int(res.triangle[i, k])].distance) < TOL


def test_bad_input_is_named() -> None:
    tree = tree_of(_room(0))
    with pytest.raises(ValueError, match="centers"):
        tree.near(np.array([[np.nan, 0.0, 0.0]]), R, H, 1.0)
    with pytest.raises(ValueError, match="margin"):
        tree.near(np.zeros((1, 3)), R, H, -1.0)
    with pytest.raises(ValueError, match="radius"):
        tree.distance(np.zeros((1, 3)), 8.0, 4.0)
    with pytest.raises(ValueError, match="directions"):
        tree.sweep(np.zeros((2, 3)), np.zeros((1, 3)), 1.0, R, H)
    with pytest.raises(ValueError, match="nonzero area"):
        TriangleTree(np.zeros((3, 3)), np.array([[0, 1, 2]]))


def _soak(world: World, ticks: int) -> np.ndarray:
    """test_body's random soak (random commands, random dt), positions of one Body."""
    import math
    from meteor_anim.motion import Body
    rng = np.random.default_rng(7)
    b = Body.at(world, (0, 0, 0))
    out = []
    for _ in range(ticks):
        dt = float(rng.uniform(1 / 120, 1 / 10))
        speed = float(rng.choice([0.0, 145.0, 600.0, 3000.0]))
        a = float(rng.uniform(0, 2 * math.pi))
        rm = np.array([math.cos(a), math.sin(a), rng.uniform(-0.5, 0.5)]) * speed * dt
        jump = 368.8 if rng.random() < 0.02 else None
        if rng.random() < 0.05:
            b.yaw = float(rng.uniform(-math.pi, math.pi))
        if rng.random() < 0.01:
            b.velocity[:2] = rng.uniform(-500, 500, 2)
        r = b.step(dt, rm, jump=jump, stick=bool(rng.random() < 0.8))
        assert b.controller.distance() > -1e-6
        out.append(r.position.copy())
    return np.array(out)


def test_a_body_on_the_tree_moves_as_on_coal_until_a_tie() -> None:
    """The per-body controller on TreeWorld: the soak's first 40 ticks as on coal within 1e-6
    (they part at tick 43, by 5e-5: a sweep over a crate's rim or a tie taken in another
    order, see docs/motion.md), and 600 ticks never inside anything."""
    from meteor_anim.motion.bvh import TreeWorld
    room = closed_room(size=300, height=150, crates=20, seed=3)
    coal_path = _soak(World.from_scene(room), 40)
    tree_world = TreeWorld.of(World.from_scene(room))
    assert np.abs(_soak(tree_world, 40) - coal_path).max() < 1e-6
    p = _soak(tree_world, 600)
    assert (np.abs(p[:, :2]) < 150).all() and (p[:, 2] >= 0).all()
