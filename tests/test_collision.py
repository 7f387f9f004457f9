"""The fcl collision world agrees with independent geometry (shapely in 2D, analytic distances in 3D)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from planner.collision import CollisionWorld
from planner.shapes import Box, Circle, Cone, Cylinder, Ellipse, Ellipsoid, Polygon, Prism, Rectangle, Sphere


def shapely_shape(o):
    if isinstance(o, (Rectangle, Polygon)):
        return ShapelyPolygon(o.vertices)
    if isinstance(o, Circle):
        return Point(o.center).buffer(o.radius, quad_segs=256)
    if isinstance(o, Ellipse):
        circle = Point(0, 0).buffer(1.0, quad_segs=256)
        e = shapely.affinity.scale(circle, o.axes[0], o.axes[1], origin=(0, 0))
        e = shapely.affinity.rotate(e, o.yaw, origin=(0, 0))
        return shapely.affinity.translate(e, *o.center)
    raise TypeError(o)


SHAPES_2D = [
    Rectangle((5.0, 5.0), (4.0, 2.0), 30.0),
    Polygon(((1.0, 1.0), (3.0, 1.5), (2.0, 3.0))),
    Polygon(((8.0, 1.0), (9.0, 3.0), (7.0, 3.0), (6.5, 2.0))[::-1]),
    Circle((2.0, 8.0), 1.5),
    Ellipse((8.0, 8.0), (2.0, 0.7), 40.0),
]


@pytest.mark.parametrize("shape", SHAPES_2D, ids=lambda o: o.kind)
def test_2d_signed_distance_matches_shapely(shape):
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 11, size=(300, 2))
    sd = shape.signed_distance(pts)
    poly = shapely_shape(shape)
    for p, d in zip(pts, sd):
        inside = poly.contains(Point(p))
        ref = poly.exterior.distance(Point(p))
        assert d == pytest.approx(-ref if inside else ref, abs=2e-3), (p, d, ref)


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(st.floats(-1, 11), st.floats(-1, 11)),
    st.tuples(st.floats(-1, 11), st.floats(-1, 11)),
    st.sampled_from([0.0, 0.3, 1.0]),
)
def test_2d_segment_checks_match_shapely(a, b, clearance):
    world = CollisionWorld(SHAPES_2D, clearance=clearance, dim=2)
    seg = LineString([a, b]) if a != b else Point(a)
    dists = [shapely_shape(o).distance(seg) for o in SHAPES_2D]
    hits = world.segment_hits(a, b)
    for i, d in enumerate(dists):
        if d < clearance - 1e-3:
            assert i in hits
        elif d > clearance + 1e-3:
            assert i not in hits
    hit = world.first_hit(a, b)
    really_hit = [i for i, d in enumerate(dists) if d < clearance - 1e-3]
    if really_hit:
        assert hit is not None
        # The entry point is at the clearance from the hit obstacle, and nothing is entered earlier.
        entry = Point(hit.point)
        assert (
            shapely_shape(SHAPES_2D[hit.index]).distance(entry) == pytest.approx(clearance, abs=2e-3)
            or hit.t == 0.0
        )
        before = LineString([a, hit.point]) if hit.t > 1e-9 else Point(a)
        assert all(shapely_shape(o).distance(before) >= clearance - 2e-3 for o in SHAPES_2D) or hit.t == 0.0


SHAPES_3D = [
    Box((5.0, 5.0, 2.0), (4.0, 2.0, 2.0), 30.0),
    Prism(((1.0, 1.0), (3.0, 1.5), (2.0, 3.0)), (0.0, 4.0)),
    Sphere((8.0, 2.0, 3.0), 1.2),
    Ellipsoid((2.0, 8.0, 2.0), (1.5, 0.8, 1.0), 20.0),
    Cylinder((8.0, 8.0, 0.0), 1.0, 3.0),
    Cone((5.0, 9.0, 0.0), 1.0, 3.0),
]


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(st.floats(-1, 11), st.floats(-1, 11), st.floats(-1, 6)),
    st.tuples(st.floats(-1, 11), st.floats(-1, 11), st.floats(-1, 6)),
    st.sampled_from([0.0, 0.5]),
)
def test_3d_segment_checks_match_analytic_distance(a, b, clearance):
    world = CollisionWorld(SHAPES_3D, clearance=clearance, dim=3)
    ts = np.linspace(0, 1, 2001)[:, None]
    pts = np.asarray(a) + ts * (np.asarray(b) - np.asarray(a))
    hits = world.segment_hits(a, b)
    for i, o in enumerate(SHAPES_3D):
        d = float(o.signed_distance(pts).min())
        seg_len = float(np.linalg.norm(np.subtract(b, a)))
        slack = 2e-3 + seg_len / 2000  # sampling resolution of the reference
        if d < clearance - slack:
            assert i in hits, (o, d)
        elif d > clearance + 2e-3:
            assert i not in hits, (o, d)


def test_3d_signed_distance_hand_cases():
    box = Box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0))
    assert box.distance((3, 0, 0)) == pytest.approx(2.0)
    assert box.distance((2, 2, 0)) == pytest.approx(np.sqrt(2))
    assert box.distance((0, 0, 0)) == pytest.approx(-1.0)
    cyl = Cylinder((0.0, 0.0, 0.0), 1.0, 2.0)
    assert cyl.distance((3, 0, 1)) == pytest.approx(2.0)
    assert cyl.distance((0, 0, 5)) == pytest.approx(3.0)
    cone = Cone((0.0, 0.0, 0.0), 1.0, 1.0)
    assert cone.distance((0, 0, 2)) == pytest.approx(1.0)
    assert cone.distance((1, 0, 1)) == pytest.approx(np.sqrt(0.5))
    ell = Ellipsoid((0.0, 0.0, 0.0), (3.0, 2.0, 1.0))
    assert ell.distance((5, 0, 0)) == pytest.approx(2.0, abs=1e-6)
    assert ell.distance((0, 0, -4)) == pytest.approx(3.0, abs=1e-6)
    assert ell.distance((0, 0, 0)) == pytest.approx(-1.0, abs=1e-6)


def test_bounds_and_points():
    from planner.scene import Bounds

    world = CollisionWorld(
        [Circle((5.0, 5.0), 1.0)], clearance=0.5, dim=2, bounds=Bounds((0.0, 0.0), (10.0, 10.0))
    )
    assert world.point_free((1, 1))
    assert not world.point_free((5, 6.4))  # 1.4 from the centre: inside r + clearance
    assert world.point_free((5, 6.6))
    assert not world.point_free((11, 1))  # outside the bounds
    assert not world.segment_free((1, 1), (12, 1))
    assert world.path_free([(1, 1), (1, 9), (9, 9)])
    assert not world.path_free([(1, 1), (9, 9)])
    checks = world.checks
    world.segment_free((1, 1), (1, 9))
    assert world.checks == checks + 1


def test_box_and_prism_entries_are_exact_on_rounded_edges_and_corners():
    """The closed-form entry into a box or prism grown by a margin: the distance there is the margin,
    and no earlier point of the segment comes closer (dense signed distances, not fcl)."""
    from planner.shapes import Box, Prism

    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(3000):
        if rng.random() < 0.5:
            o = Box(tuple(rng.uniform(-1, 1, 3)), tuple(rng.uniform(0.5, 3, 3)), float(rng.uniform(0, 90)))
        else:
            r = rng.uniform(1, 3)
            o = Prism(
                ((0.0, 0.0), (r, 0.3 * r), (0.2 * r, r)),
                (float(rng.uniform(-1, 0)), float(rng.uniform(0.5, 2))),
            )
        m = float(rng.choice([0.1, 0.5, 1.0]))
        a, b = rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)
        t = o.segment_entry(a, b, m)
        if o.signed_distance(a[None])[0] <= m:
            assert t == 0.0  # starting within the margin is entering at once
            continue
        ts = np.linspace(0, 1, 2001)
        dist = o.signed_distance(a[None] + ts[:, None] * (b - a)[None])
        if t is None:
            assert dist.min() >= m - 1e-6
            continue
        hits += 1
        assert abs(o.signed_distance((a + t * (b - a))[None])[0] - m) < 1e-9
        assert np.all(dist[ts < t - 1e-9] >= m - 1e-7)
    assert hits > 300


@pytest.mark.parametrize("dim", [2, 3])
def test_lazy_fcl_solids_answer_as_the_broadphase_manager(dim):
    """Beyond LAZY_FCL_ABOVE obstacles fcl solids are made on first use and asked pairwise about the
    obstacles whose boxes meet the query's: the same answers as one broadphase manager over all."""
    rng = np.random.default_rng(dim)
    obstacles: list = []
    for i in range(150):
        c = rng.uniform(0, 30, dim)
        if dim == 2:
            kind = i % 4
            if kind == 0:
                obstacles.append(Circle(tuple(c), float(rng.uniform(0.3, 1.5))))
            elif kind == 1:
                obstacles.append(Ellipse(tuple(c), (1.2, 0.5), float(rng.uniform(0, 180))))
            elif kind == 2:
                obstacles.append(Rectangle(tuple(c), (2.0, 0.7), float(rng.uniform(0, 180))))
            else:
                obstacles.append(Polygon(((c[0], c[1]), (c[0] + 1.5, c[1] + 0.2), (c[0] + 0.4, c[1] + 1.3))))
        else:
            kind = i % 3
            if kind == 0:
                obstacles.append(Sphere(tuple(c), float(rng.uniform(0.3, 1.5))))
            elif kind == 1:
                obstacles.append(Box(tuple(c), (2.0, 1.0, 1.5), float(rng.uniform(0, 90))))
            else:
                obstacles.append(Cylinder(tuple(c), 0.8, 2.0))
    eager = CollisionWorld(obstacles, 0.3, dim, lazy=False)
    lazy = CollisionWorld(obstacles, 0.3, dim, lazy=True)
    hits = 0
    for _ in range(1500):
        a = rng.uniform(0, 30, dim)
        b = a + rng.normal(0, 1, dim) * rng.choice([0.3, 3.0, 30.0])
        assert lazy.point_free(a) == eager.point_free(a)
        assert lazy.segment_hits(a, b) == eager.segment_hits(a, b)
        assert lazy.segment_free(a, b) == eager.segment_free(a, b)
        hits += bool(eager.segment_hits(a, b))
    assert 200 < hits < 1400
