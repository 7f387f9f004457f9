"""The fast query paths agree with slow, independent ones.

- `Ellipse.segment_entry` with a margin (bracketed root on the grown boundary)
  against dense sampling of the exact signed distance;
- `CollisionWorld.first_hit` without fcl (slab test + exact entries) against
  the fcl-filtered query it replaced: same obstacle, or an earlier entry;
- the vectorised hull wrap against a plain vertex-by-vertex walk.
"""

from __future__ import annotations

import numpy as np
import pytest

from planner.collision import CollisionWorld
from planner.shapes import Circle, Ellipse, Polygon, Rectangle
from planner.subgoal.rules2d import _cross, hull, polygon_candidates, tangent_indices


def _sampled_entry(obstacle, a, b, margin, n=4001):
    ts = np.linspace(0.0, 1.0, n)
    d = obstacle.signed_distance(a + ts[:, None] * (b - a)) - margin
    inside = np.flatnonzero(d < 0)
    return (None if inside.size == 0 else float(ts[inside[0]])), float(d.min())


def test_grown_ellipse_entry_matches_dense_sampling():
    rng = np.random.default_rng(7)
    for _ in range(150):
        e = Ellipse(
            (rng.uniform(-2, 2), rng.uniform(-2, 2)),
            (rng.uniform(0.2, 4), rng.uniform(0.2, 4)),
            rng.uniform(0, 180),
        )
        margin = float(rng.choice([0.05, 0.3, 1.0, 3.0]))
        a, b = rng.uniform(-8, 8, 2), rng.uniform(-8, 8, 2)
        t = e.segment_entry(a, b, margin)
        ref, closest = _sampled_entry(e, a, b, margin)
        if abs(closest) < 1e-6:
            continue  # grazing: either answer is right
        assert (t is None) == (ref is None), (e, margin, a, b)
        if t is not None:
            assert abs(t - ref) <= 1.5 / 4000  # the sampling's resolution
            assert e.distance(a + t * (b - a)) == pytest.approx(margin, abs=1e-6) or t == 0.0


def test_grown_ellipse_entry_from_inside_and_behind():
    e = Ellipse((0.0, 0.0), (3.0, 1.0), 30.0)
    assert e.segment_entry(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 0.5) == 0.0
    assert e.segment_entry(np.array([6.0, 0.0]), np.array([10.0, 0.0]), 0.5) is None  # ellipse behind a
    assert e.segment_entry(np.array([-10.0, 0.0]), np.array([-6.0, 0.0]), 0.5) is None  # ellipse ahead of b
    assert e.segment_entry(np.array([-10.0, 5.0]), np.array([10.0, 5.0]), 0.5) is None  # beside it


SHAPES = [
    Rectangle((5.0, 5.0), (4.0, 2.0), 30.0),
    Polygon(((1.0, 1.0), (3.0, 1.5), (2.0, 3.0))),
    Circle((2.0, 8.0), 1.5),
    Ellipse((8.0, 8.0), (2.0, 0.7), 40.0),
    Circle((6.0, 2.0), 0.8),
    Ellipse((3.0, 5.0), (1.0, 2.5), 100.0),
]


@pytest.mark.parametrize("clearance", [0.0, 0.3, 1.0])
def test_first_hit_without_fcl_matches_the_fcl_filtered_query(clearance):
    rng = np.random.default_rng(11)
    fast = CollisionWorld(SHAPES, clearance=clearance, dim=2)
    slow = CollisionWorld(SHAPES, clearance=clearance, dim=2)
    slow._all_exact = False  # the broadphase-filtered path
    for _ in range(300):
        a, b = rng.uniform(-1, 11, 2), rng.uniform(-1, 11, 2)
        h_fast, h_slow = fast.first_hit(a, b), slow.first_hit(a, b)
        if h_slow is None:
            # Only a graze within fcl's tolerance may be a hit here.
            assert h_fast is None or SHAPES[h_fast.index].distance(h_fast.point) >= clearance - 1e-6
            continue
        assert h_fast is not None
        assert h_fast.t <= h_slow.t + 1e-9
        if h_fast.index != h_slow.index:
            assert h_fast.t == pytest.approx(h_slow.t, abs=1e-6)


def _reference_wrap(poly, s, f, i_s):
    """The wrap as first written: step round the hull until the ray to f leaves it on one side."""
    k = len(poly)
    sign = 1.0 if _cross(s, poly[i_s], poly.mean(axis=0)) > 0 else -1.0
    chain, j = [i_s], i_s
    for _ in range(k):
        v = poly[j]
        c1, c2 = _cross(v, f, poly[(j - 1) % k]), _cross(v, f, poly[(j + 1) % k])
        scale = 1e-12 * (1.0 + float(np.abs(f - v).max()) ** 2)
        if sign * c1 >= -scale and sign * c2 >= -scale:
            break
        j = (j + (1 if sign > 0 else -1)) % k
        chain.append(j)
    return poly[chain]


@pytest.mark.parametrize("obstacle", SHAPES, ids=lambda o: o.kind)
def test_vectorised_wrap_matches_the_vertex_walk(obstacle):
    rng = np.random.default_rng(5)
    poly = hull(obstacle, 0.2)
    for _ in range(100):
        s, f = rng.uniform(-5, 15, 2), rng.uniform(-5, 15, 2)
        tangents = tangent_indices(poly, s)
        chains = polygon_candidates(poly, s, f)
        if not tangents:
            assert len(chains) == len(poly)
            continue
        expected = [_reference_wrap(poly, s, f, i) for i in tangents]
        assert len(chains) == len(expected)
        for got, want in zip(chains, expected):
            np.testing.assert_array_equal(got, want)


def _true_first_entry(world, a, b):
    """The smallest exact entry over every obstacle (no box filter at all)."""
    ts = [o.segment_entry(a, b, world.clearance) for o in world.obstacles]
    ts = [t for t in ts if t is not None]
    return min(ts) if ts else None


def _random_world(rng, n, dim=2):
    from planner.shapes import Sphere

    shapes = []
    for _ in range(n):
        kind = rng.integers(4) if dim == 2 else 0
        c = rng.uniform(0, 20, dim)
        if dim == 3:
            shapes.append(Sphere(tuple(c), float(rng.uniform(0.3, 2))))
        elif kind == 0:
            shapes.append(Circle(tuple(c), float(rng.uniform(0.3, 2))))
        elif kind == 1:
            shapes.append(Rectangle(tuple(c), tuple(rng.uniform(0.5, 3, 2)), float(rng.uniform(0, 90))))
        elif kind == 2:
            shapes.append(Ellipse(tuple(c), tuple(rng.uniform(0.3, 2, 2)), float(rng.uniform(0, 180))))
        else:
            shapes.append(Polygon(tuple(map(tuple, c + rng.uniform(-1.5, 1.5, (3, 2))))))
    return CollisionWorld(shapes, clearance=float(rng.choice([0.0, 0.3])), dim=dim)


@pytest.mark.parametrize("n,dim", [(3, 2), (40, 2), (300, 2), (30, 3)])
def test_first_hit_is_the_true_first_entry_before_and_after_the_grid(n, dim):
    rng = np.random.default_rng(n + dim)
    world = _random_world(rng, n, dim)
    for i in range(400):  # the first queries go without the cell grid, the later ones with it
        a = rng.uniform(-2, 22, dim)
        b = a + rng.normal(0, 2.0 if i % 3 else 15.0, dim)  # short (grid) and long (vectorised) segments
        if i % 11 == 0:
            b[0] = a[0]  # an axis the segment does not move along
        hit, t = world.first_hit(a, b), _true_first_entry(world, a, b)
        assert (hit is None) == (t is None), (a, b)
        if hit is not None:
            assert hit.t == t
            assert world.obstacles[hit.index].segment_entry(a, b, world.clearance) == t
    assert world._grids, "the grid was never built: the test would not cover it"


@pytest.mark.parametrize("n", [5, 60, 400])
def test_chain_and_batch_checks_agree_with_per_segment_first_hit(n):
    rng = np.random.default_rng(n)
    world = _random_world(rng, n)
    single = _random_world(np.random.default_rng(n), n)  # the same obstacles, asked segment by segment
    for _ in range(150):
        k = int(rng.integers(2, 12))
        pts = np.cumsum(np.vstack([rng.uniform(0, 20, 2), rng.normal(0, 2.5, (k - 1, 2))]), axis=0)
        want = None
        for j in range(k - 1):
            hit = single.first_hit(pts[j], pts[j + 1])
            if hit is not None:
                want = (j, hit.index, hit.t)
                break
        got = world.first_hit_chain(pts)
        assert (got is None and want is None) or (got[0], got[1].index, got[1].t) == want
        hits = world.first_hits(pts[:-1], pts[1:])
        for j, hit in enumerate(hits):
            ref = single.first_hit(pts[j], pts[j + 1])
            assert (hit is None) == (ref is None)
            if hit is not None:
                assert (hit.index, hit.t) == (ref.index, ref.t)
                np.testing.assert_array_equal(hit.point, ref.point)
