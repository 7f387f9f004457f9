"""Fence -> world: convex split (shapely as oracle), inclusion covering, every FenceError rule, demo data."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import unary_union

from companion.files.plans import load_plan
from companion.geo.fence_geometry import (
    check_simple,
    circle_sides,
    convex_decompose,
    inclusion_pieces,
    inscribed_polygon,
    is_convex,
)
from companion.geo.fence_items import FenceError, FenceLimits
from companion.geo.fence_world import fence_to_world
from companion.geo.geodesy import GeoPoint, enu_to_horizontal
from companion.mavlink.items import FENCE, MissionItem
from companion.planning.mission import leg_ends

HOME = GeoPoint(-35.3632621, 149.1652374, 584.0)
DEMO = Path(__file__).resolve().parents[1] / "companion" / "data" / "demo_survey.plan"


def poly_items(cmd, pts, seq0=0, count=None):
    out = []
    for k, (x, y) in enumerate(pts):
        lat, lon = enu_to_horizontal(x, y, HOME)
        out.append(
            MissionItem(
                seq0 + k,
                cmd,
                0,
                (float(count or len(pts)), 0, 0, 0),
                float(lat),
                float(lon),
                0.0,
                mission_type=FENCE,
            )
        )
    return out


def circle_item(cmd, x, y, r, seq):
    lat, lon = enu_to_horizontal(x, y, HOME)
    return MissionItem(seq, cmd, 0, (r, 0, 0, 0), float(lat), float(lon), 0.0, mission_type=FENCE)


# ---------------------------------------------------------------- convex split, property tests


@st.composite
def star_polygons(draw):
    """Random simple polygons: vertices at sorted distinct angles around the origin, random radii."""
    n = draw(st.integers(3, 30))
    angles = sorted(
        draw(
            st.lists(
                st.floats(0, 2 * math.pi - 1e-3), min_size=n, max_size=n, unique_by=lambda a: round(a, 2)
            )
        )
    )
    radii = draw(st.lists(st.floats(5, 100), min_size=n, max_size=n))
    grid = draw(st.booleans())  # integer coordinates make collinear and axis-aligned edges likely
    pts = np.array([[r * math.cos(a), r * math.sin(a)] for a, r in zip(angles, radii)])
    if grid:
        pts = np.round(pts)
    keep = [k for k in range(len(pts)) if not np.array_equal(pts[k], pts[k - 1])]
    pts = pts[keep]
    from hypothesis import assume

    assume(len(pts) >= 3)  # rounding to the grid can merge vertices
    poly = Polygon(pts)
    assume(poly.is_valid and poly.area > 1.0)
    assume(len({tuple(p) for p in pts}) == len(pts))
    return pts


@settings(max_examples=300, deadline=None)
@given(star_polygons(), st.booleans())
def test_convex_pieces_partition_the_polygon(pts, clockwise):
    if clockwise:
        pts = pts[::-1]
    poly = Polygon(pts)
    pieces = convex_decompose(pts)
    shapes = [Polygon(p) for p in pieces]
    assert all(is_convex(p) and len(p) >= 3 for p in pieces)
    assert all(s.is_valid and s.area > 0 for s in shapes)
    union = unary_union(shapes)
    tol = 1e-7 * poly.area + 1e-9
    assert union.symmetric_difference(poly).area < tol  # no part of the zone left out, nothing added
    assert abs(sum(s.area for s in shapes) - poly.area) < tol  # pieces do not overlap
    if is_convex(pts):
        assert len(pieces) == 1
    else:
        assert len(pieces) <= len(pts) - 2  # never more than the triangles


@settings(max_examples=200, deadline=None)
@given(star_polygons())
def test_inclusion_pieces_cover_exactly_the_outside(pts):
    poly = Polygon(pts)
    (x0, y0, x1, y1), pieces = inclusion_pieces(pts, 10.0)
    shapes = [Polygon(p) for p in pieces]
    assert all(is_convex(p) for p in pieces)
    outside = box(x0, y0, x1, y1).difference(poly)
    union = unary_union(shapes)
    # Areas to rounding, measured against the world's size (a sliver fence's own area can be ~1 m^2).
    tol = 1e-6 * max(poly.area, 1e-3 * box(x0, y0, x1, y1).area)
    assert union.intersection(poly).area < tol  # nothing inside the fence is blocked
    assert outside.difference(union).area < tol  # everything outside it is


def test_l_shape_is_split_into_two_convex_pieces():
    ell = np.array([[0, 0], [30, 0], [30, 10], [10, 10], [10, 40], [0, 40]], dtype=float)
    pieces = convex_decompose(ell)
    assert len(pieces) == 2
    assert unary_union([Polygon(p) for p in pieces]).equals(Polygon(ell))


def test_inscribed_ngon_stays_inside_the_circle_and_loses_little():
    r = 400.0
    n = circle_sides(r, 0.5)
    assert n % 4 == 0 and r * (1 - math.cos(math.pi / n)) <= 0.5
    ngon = inscribed_polygon((10.0, -5.0), r, n)
    circle = Point(10.0, -5.0).buffer(r, 2048)
    assert Polygon(ngon).difference(circle).area < 1e-3  # never outside the circle
    lost = (math.pi * r * r - Polygon(ngon).area) / (math.pi * r * r)
    assert lost == pytest.approx(1 - n / (2 * math.pi) * math.sin(2 * math.pi / n), rel=1e-6)
    assert lost < 0.002


# ---------------------------------------------------------------- world building


def test_world_from_mixed_fence_has_the_right_obstacles():
    items = poly_items(5001, [(-500, -500), (500, -500), (500, 500), (0, 100), (-500, 500)])
    items += poly_items(5002, [(100, 0), (200, 0), (200, 200), (150, 50), (100, 200)], seq0=5)  # non-convex
    items.append(circle_item(5004, -200, 0, 40.0, 10))
    world = fence_to_world(
        items, HOME, {"FENCE_TYPE": 5, "FENCE_ALT_MAX": 120, "FENCE_MARGIN": 5}, margin_m=2
    )
    assert world.clearance_m == 5
    assert world.bounds_max[2] == pytest.approx(115) and world.bounds_min[2] == pytest.approx(-95)
    assert world.bounds_min[0] == pytest.approx(-510, abs=1e-3) and world.bounds_max[1] == pytest.approx(
        510, abs=1e-3
    )
    kinds = [z.kind + ("+" if z.inclusion else "-") for z in world.zones]
    assert kinds == ["polygon+", "polygon-", "circle-"]
    excl = world.zones[1]
    assert len(excl.pieces_m) >= 2
    assert (
        unary_union([Polygon(p) for p in excl.pieces_m]).symmetric_difference(Polygon(excl.vertices_m)).area
        < 1e-6
    )
    cyl = [o for o in world.obstacles if o["type"] == "cylinder"]
    assert len(cyl) == 1 and cyl[0]["radius"] == 40.0
    assert (
        cyl[0]["base"][2] < world.bounds_min[2] and cyl[0]["base"][2] + cyl[0]["height"] > world.bounds_max[2]
    )
    prisms = [o for o in world.obstacles if o["type"] == "prism"]
    assert all(is_convex(np.array(o["vertices"])) for o in prisms)
    assert all(o["z"][0] < world.bounds_min[2] and o["z"][1] > world.bounds_max[2] for o in prisms)
    # The notch of the inclusion polygon (vertex (0, 100)) is blocked, the inside is free.
    blocked = unary_union([Polygon(o["vertices"]) for o in prisms])
    assert blocked.contains(Point(0, 300)) and not blocked.contains(Point(0, 0))
    assert not blocked.contains(Point(-300, 300))


def test_scene_dict_follows_the_scene_format():
    items = poly_items(5002, [(100, 0), (200, 0), (200, 100), (100, 100)])
    world = fence_to_world(items, HOME, FenceLimits(alt_max_m=100.0, margin_m=3.0))
    scene = world.scene([0, 0, 30], [400, 50, 40], r1=60.0, r2=40.0, name="leg 1")
    assert scene["format"] == 1 and scene["dim"] == 3 and scene["name"] == "leg 1"
    assert scene["vehicle"] == {"clearance": 3.0, "r1": 60.0, "r2": 40.0}
    assert scene["start"] == [0.0, 0.0, 30.0] and scene["goal"] == [400.0, 50.0, 40.0]
    lo, hi = scene["bounds"]["min"], scene["bounds"]["max"]
    assert len(lo) == len(hi) == 3 and all(a < b for a, b in zip(lo, hi))
    assert lo[0] <= -500 and hi[0] >= 900  # open world: grown around start and goal
    (ob,) = scene["obstacles"]
    assert set(ob) == {"type", "vertices", "z"} and ob["type"] == "prism"
    assert np.allclose(
        sorted(map(tuple, np.round(ob["vertices"], 3))),
        [(100, 0), (100, 100), (200, 0), (200, 100)],
        atol=1e-3,
    )


def test_altitude_limits_follow_fence_type_bits():
    params = {"FENCE_ALT_MAX": 150.0, "FENCE_ALT_MIN": 20.0, "FENCE_MARGIN": 2.0, "FENCE_RADIUS": 300.0}
    none = FenceLimits.from_params({**params, "FENCE_TYPE": 4})
    assert none.alt_max_m is None and none.alt_min_m is None and none.home_radius_m is None
    both = FenceLimits.from_params({**params, "FENCE_TYPE": 1 | 8})
    assert both.alt_max_m == 150.0 and both.alt_min_m == 20.0 and both.margin_m == 2.0
    circ = FenceLimits.from_params({**params, "FENCE_TYPE": 2})
    assert circ.home_radius_m == 300.0 and circ.alt_max_m is None
    px4 = FenceLimits.from_params({"GF_MAX_VER_DIST": 120.0, "GF_MAX_HOR_DIST": 0.0})
    assert px4.alt_max_m == 120.0 and px4.home_radius_m is None
    world = fence_to_world([], HOME, {**params, "FENCE_TYPE": 1 | 2 | 8})
    assert world.bounds_min[2] == 22.0 and world.bounds_max[2] == 148.0
    assert world.has_inclusion and world.violation([0, 0, 50]) is None
    why = world.violation([299.0, 0, 50])
    assert "inclusion circle of 300 m round home" in why and "FENCE_RADIUS" in why and "seq -1" not in why
    assert "altitude" in world.violation([0, 0, 149.0])


def test_violation_names_the_zone():
    items = poly_items(5002, [(100, 0), (200, 0), (200, 100), (100, 100)]) + [
        circle_item(5004, -200, 0, 40.0, 4)
    ]
    world = fence_to_world(items, HOME, margin_m=10.0)
    assert world.violation([150, 50, 30]).startswith("inside exclusion polygon (seq 0)")
    assert world.violation([95, 50, 30]) is not None  # within the clearance
    assert world.violation([85, 50, 30]) is None
    assert "exclusion circle (seq 4)" in world.violation([-200, 45, 30])


# ---------------------------------------------------------------- FenceError rules

SQUARE = [(0, 0), (100, 0), (100, 100), (0, 100)]


@pytest.mark.parametrize(
    "build,seq,rule",
    [
        (lambda: poly_items(5002, SQUARE, count=5), 0, "vertex count does not match its run"),
        (
            lambda: poly_items(5002, SQUARE)[:3] + poly_items(5001, [(5, 5)], seq0=3, count=4),
            3,
            "vertex count does not match its run",
        ),
        (
            lambda: [
                it if it.seq != 2 else replace(it, params=(3.0, 0, 0, 0)) for it in poly_items(5002, SQUARE)
            ],
            2,
            "vertex count does not match its run",
        ),
        (lambda: poly_items(5002, [(0, 0), (100, 0)]), 0, "fewer than 3 vertices"),
        (lambda: poly_items(5002, [(0, 0), (100, 100), (100, 0), (0, 100)]), 0, "self-intersecting"),
        (lambda: poly_items(5002, [(0, 0), (100, 0), (50, 0), (50, 50)]), None, "self-intersecting"),
        (
            lambda: poly_items(5002, [(0, 0), (100, 0), (100, 100), (0, 0.0000001), (0, 100)]),
            None,
            "repeats the vertex",
        ),
        (lambda: [circle_item(5004, 0, 0, 0.0, 0)], 0, "radius"),
        (lambda: [circle_item(5003, 0, 0, -5.0, 0)], 0, "radius"),
        (lambda: [circle_item(5004, 0, 0, math.nan, 0)], 0, "radius"),
        (
            lambda: (
                poly_items(5002, SQUARE)[:3]
                + [MissionItem(3, 5002, 0, (4.0, 0, 0, 0), math.nan, 149.0, mission_type=FENCE)]
            ),
            3,
            "NaN",
        ),
        (
            lambda: [MissionItem(0, 5004, 0, (10.0, 0, 0, 0), -35.0, 190.0, mission_type=FENCE)],
            0,
            "out of range",
        ),
        (
            lambda: (
                poly_items(5002, SQUARE)
                + [MissionItem(4, 16, 0, (0, 0, 0, 0), -35.0, 149.0, mission_type=FENCE)]
            ),
            4,
            "unknown fence command 16",
        ),
        (lambda: poly_items(5002, SQUARE, count=2.5), 0, "not a positive integer"),
    ],
)
def test_every_fence_rule_names_the_seq(build, seq, rule):
    with pytest.raises(FenceError, match=rule) as info:
        fence_to_world(build(), HOME)
    if seq is not None:
        assert f"seq {seq}:" in str(info.value)


def test_bowtie_names_its_crossing_edges():
    with pytest.raises(
        FenceError, match=r"fence item seq 0: polygon \(from seq 0\) is self-intersecting: edge seq 0-1"
    ):
        check_simple(np.array([(0, 0), (100, 100), (100, 0), (0, 100)], dtype=float), [0, 1, 2, 3])


def test_two_polygons_of_the_same_size_in_a_row_are_two_zones():
    items = poly_items(5002, SQUARE) + poly_items(5002, [(x + 300, y) for x, y in SQUARE], seq0=4)
    world = fence_to_world(items, HOME)
    assert [z.seqs for z in world.zones] == [(0, 1, 2, 3), (4, 5, 6, 7)]


def test_disjoint_inclusion_fences_are_refused():
    items = poly_items(5001, SQUARE) + poly_items(5001, [(x + 500, y) for x, y in SQUARE], seq0=4)
    with pytest.raises(FenceError, match="do not overlap"):
        fence_to_world(items, HOME)


# ---------------------------------------------------------------- the bundled demo


def test_demo_leg_ends_are_clear_and_straight_legs_cross_zones():
    plan = load_plan(DEMO)
    margin = 20.0
    world = fence_to_world(plan.fence, plan.home, FenceLimits(alt_max_m=150.0, margin_m=margin))
    ends = leg_ends(plan.mission, plan.home)
    assert 15 <= len(ends) <= 20
    zones = [z for z in world.zones if not z.inclusion]
    assert sum(z.kind == "polygon" for z in zones) >= 3 and sum(z.kind == "circle" for z in zones) >= 2
    assert any(not is_convex(np.array(z.vertices_m)) for z in zones if z.kind == "polygon")
    shapes = [
        Polygon(z.vertices_m) if z.kind == "polygon" else Point(z.center_m).buffer(z.radius_m, 256)
        for z in zones
    ]
    (incl,) = [Polygon(z.vertices_m) for z in world.zones if z.inclusion]
    for p in ends.values():
        assert world.violation(p) is None
        assert all(s.distance(Point(p[:2])) > margin for s in shapes)  # independent check
        assert incl.exterior.distance(Point(p[:2])) > 150 and incl.contains(Point(p[:2]))
    pts = [(0.0, 0.0)] + [ends[k][:2] for k in sorted(ends)]
    crossing = [
        k for k in range(len(pts) - 1) if any(LineString(pts[k : k + 2]).intersects(s) for s in shapes)
    ]
    assert len(crossing) >= 4


@pytest.mark.parametrize(
    "margin", [5.0, 38.75, 40.0, 42.1875]
)  # the fence's, the plane's widened one, retries
def test_every_demo_leg_plans_at_each_clearance_the_service_tries(margin):
    """The sub-goal search solves every leg of the demo at exactly the clearances leg_planner asks for
    (it once reported the goal enclosed at 5 + 33.75 m on the two long survey legs)."""
    from companion.planning.leg_planner import plan_leg
    from companion.planning.mission import LegFailure

    plan = load_plan(DEMO)
    world = fence_to_world(plan.fence, plan.home, FenceLimits(alt_max_m=150.0, margin_m=margin))
    ends = leg_ends(plan.mission, plan.home)
    pts = [ends[k] for k in sorted(ends)]
    planned = 0
    for a, b in zip(pts, pts[1:]):
        if world.violation(a) is not None or world.violation(b) is not None:
            continue  # a leg end within this clearance: the service plans that leg with the fence's own
        got = plan_leg(world, a, b, 0.0, 0.0)
        assert not isinstance(got, LegFailure), f"{a} -> {b}: {got.reason}"
        planned += 1
    assert planned >= 10


def test_a_ring_closed_by_repeating_its_first_vertex_is_uploaded_and_planned_with_its_distinct_vertices():
    """MAVProxy and ground stations write a polygon closed by repeating its first vertex; ArduPilot stores
    it. The upload rules accept that closing vertex (and still refuse a repeat anywhere else); the service
    plans with the distinct vertices."""
    from companion.transfer.validate import validate_fence_upload

    closed = poly_items(5002, [*SQUARE, SQUARE[0]])
    validate_fence_upload(closed)
    world = fence_to_world(closed, HOME)
    assert len(world.zones) == 1 and len(world.zones[0].vertices_m) == 4
    inner = poly_items(5002, [SQUARE[0], SQUARE[1], SQUARE[1], SQUARE[2], SQUARE[3]])
    with pytest.raises(FenceError, match="repeats the vertex"):
        validate_fence_upload(inner)
