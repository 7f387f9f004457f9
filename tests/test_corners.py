"""Corner fixes: arcs of radius R1/R2, their curvature and clearance, infeasible turns."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.collision import CollisionWorld
from planner.corners import FlyablePath, TurnFailure, make_flyable
from planner.shapes import Box, Circle, Rectangle


def circumradius(a, b, c) -> float:
    ab, bc, ca = np.linalg.norm(b - a), np.linalg.norm(c - b), np.linalg.norm(a - c)
    cross = abs((b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0])
    return np.inf if cross < 1e-14 else ab * bc * ca / (2 * cross)


def curvature_radii(pts: np.ndarray) -> tuple[float, float]:
    """Smallest circumradius of consecutive waypoints: ground track, and profile (horizontal distance, z)."""
    h = min((circumradius(*pts[i : i + 3, :2]) for i in range(len(pts) - 2)), default=np.inf)
    if pts.shape[1] == 2:
        return h, np.inf
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1))])
    q = np.column_stack([s, pts[:, 2]])
    v = min((circumradius(*q[i : i + 3]) for i in range(len(q) - 2)), default=np.inf)
    return h, v


def analytic_clearance(obstacles, pts: np.ndarray) -> float:
    dense = np.concatenate(
        [pts[i] + np.linspace(0, 1, 30)[:, None] * (pts[i + 1] - pts[i]) for i in range(len(pts) - 1)]
    )
    return min(float(o.signed_distance(dense).min()) for o in obstacles)


def test_right_angle_arc_2d():
    world = CollisionWorld([], 0.0, 2)
    fp = make_flyable(np.array([[0.0, 0], [10, 0], [10, 10]]), world, 2.0, 0.0)
    assert isinstance(fp, FlyablePath)
    assert fp.fixes == ("arc",)
    arc = fp.arcs[0]
    assert arc.angle_deg == pytest.approx(90)
    assert np.allclose(arc.start, [10 - 2 * 1.005, 0], atol=1e-6)
    assert fp.length == pytest.approx(20 - 2 * 2.01 + np.pi * 2.01 / 2, rel=1e-4)
    h, _ = curvature_radii(fp.waypoints)
    assert h >= 2.0


def test_arc_round_an_obstacle_corner_is_pushed_out_and_keeps_clearance():
    rect = Rectangle((5.0, -5.0), (10.0, 10.0))
    world = CollisionWorld([rect], 0.5, 2)
    # Hugging the rectangle's corner (10, 0) at the clearance.
    c = 0.5 + 1e-4
    poly = np.array([[0.0, c], [10 + c, c], [10 + c, -10.0]])
    fp = make_flyable(poly, world, 3.0, 0.0)
    assert isinstance(fp, FlyablePath)
    assert "pushed" in fp.fixes
    assert analytic_clearance([rect], fp.waypoints) >= 0.5 - 1e-6


def test_short_segment_merges_two_turns():
    world = CollisionWorld([], 0.0, 2)
    poly = np.array([[0.0, 0], [10, 0], [10.5, 0.5], [10.5, 10]])
    fp = make_flyable(poly, world, 3.0, 0.0)
    assert isinstance(fp, FlyablePath)
    assert len(fp.polyline) == 3


def test_infeasible_turn_names_the_corner():
    world = CollisionWorld([Circle((5.0, 5.0), 0.5)], 0.0, 2)
    poly = np.array([[0.0, 0], [10, 0], [0.5, 1.0]])  # a hairpin no arc of radius 5 fits
    out = make_flyable(poly, world, 5.0, 0.0)
    assert isinstance(out, TurnFailure)
    assert out.corner == 1 and "corner 1" in out.reason


def test_vertical_arcs_in_3d():
    world = CollisionWorld([Box((20.0, 0.0, 1.0), (4.0, 40.0, 2.0))], 0.2, 3)
    poly = np.array([[0.0, 0, 0.5], [18 - 0.21, 0, 2.21], [22.21, 0, 2.21], [40, 0, 0.5]])
    fp = make_flyable(poly, world, 2.0, 1.0)
    assert isinstance(fp, FlyablePath)
    h, v = curvature_radii(fp.waypoints)
    assert v >= 1.0 and h >= 2.0
    assert analytic_clearance(world.obstacles, fp.waypoints) >= 0.2 - 1e-6


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.tuples(st.floats(0, 60), st.floats(0, 60), st.floats(0, 8)), min_size=3, max_size=6),
    st.floats(0.5, 3.0),
    st.floats(0.3, 2.0),
)
def test_flyable_paths_meet_curvature_bounds(points, r1, r2):
    poly = np.array(points)
    keep = [0] + [i for i in range(1, len(poly)) if np.linalg.norm(poly[i, :2] - poly[i - 1, :2]) > 1.0]
    poly = poly[keep]
    if len(poly) < 2:
        return
    world = CollisionWorld([], 0.0, 3)
    fp = make_flyable(poly, world, r1, r2)
    if isinstance(fp, TurnFailure):
        return
    h, v = curvature_radii(fp.waypoints)
    assert h >= r1 * (1 - 1e-6)
    assert v >= r2 * (1 - 1e-6)
    d = np.diff(fp.waypoints, axis=0)
    d = d / np.linalg.norm(d, axis=1)[:, None]
    turn = np.degrees(np.arccos(np.clip((d[:-1] * d[1:]).sum(axis=1), -1, 1)))
    assert turn.max(initial=0) <= 10.0


# ---------------------------------------------------------------- the autopilot's sparse waypoints


def _sparse(fp: FlyablePath) -> np.ndarray:
    got = fp.extra()["waypoints"]
    assert np.allclose(got, fp.sparse)
    return np.asarray(got)


def test_sparse_waypoints_of_a_right_angle_are_its_tangent_polygon():
    world = CollisionWorld([], 0.0, 2)
    fp = make_flyable(np.array([[0.0, 0], [10, 0], [10, 10]]), world, 2.0, 0.0)
    sp = _sparse(fp)
    assert len(fp.waypoints) > 20 and len(sp) == 4  # start, two vertices (90 deg in 60 deg pieces), goal
    assert np.allclose(sp[0], [0, 0]) and np.allclose(sp[-1], [10, 10])
    r = 2.0 * 1.005
    center = np.array(fp.arcs[0].center)
    assert np.allclose(np.linalg.norm(sp[1:3] - center, axis=1), r / np.cos(np.radians(22.5)))
    h, _ = curvature_radii(sp)
    assert h >= r
    # Turning at R from line to line through the vertices flies the arc itself.
    from planner.corners.curve import Fillet

    fillet = Fillet.build(sp, r)
    flown = fillet.evaluate(np.linspace(0, fillet.length, 400))
    a, b = fp.waypoints[:-1], fp.waypoints[1:]
    t = np.clip(
        np.einsum("pkd,kd->pk", flown[:, None, :] - a[None], b - a) / np.sum((b - a) ** 2, axis=1), 0, 1
    )
    dist = np.linalg.norm(flown[:, None, :] - (a[None] + t[..., None] * (b - a)[None]), axis=2).min(axis=1)
    assert dist.max() < 0.01
    assert fillet.length == pytest.approx(fp.length, rel=1e-3)


def test_sparse_waypoint_of_a_shallow_turn_is_the_corner():
    world = CollisionWorld([], 0.0, 2)
    fp = make_flyable(np.array([[0.0, 0], [50, 0], [100, 20]]), world, 10.0, 0.0)
    sp = _sparse(fp)
    assert len(sp) == 3 and np.allclose(sp[1], fp.polyline[1])


def test_sparse_waypoints_keep_the_clearance_round_an_obstacle_and_in_3d():
    rect = Rectangle((5.0, -5.0), (10.0, 10.0))
    world = CollisionWorld([rect], 0.5, 2)
    c = 0.5 + 1e-4
    fp = make_flyable(np.array([[0.0, c], [10 + c, c], [10 + c, -10.0]]), world, 3.0, 0.0)
    sp = _sparse(fp)
    assert len(sp) < len(fp.waypoints) / 4
    assert analytic_clearance([rect], sp) >= 0.5 - 1e-6
    assert curvature_radii(sp)[0] >= 3.0
    box = Box((5.0, 0.0, 4.0), (2.0, 4.0, 8.0))
    world3 = CollisionWorld([box], 0.5, 3)
    fp3 = make_flyable(np.array([[0.0, 0, 2], [5, 3, 4], [10, 0, 6]]), world3, 2.0, 4.0)
    assert isinstance(fp3, FlyablePath)
    sp3 = _sparse(fp3)
    assert sp3.shape[1] == 3 and np.allclose(sp3[[0, -1]], fp3.waypoints[[0, -1]])
    assert analytic_clearance([box], sp3) >= 0.5 - 1e-6
    assert sp3[:, 2].min() >= 2 - 1e-9 and sp3[:, 2].max() <= 6 + 1e-9


# ---------------------------------------------------------------- the narrow passage: the vertical manoeuvre (fix 4)
#
# Paper Sec. 2.2, Fig. 2: flying along +y at x = 0, the vehicle turns left into a passage along -x of width D
# whose entrance is W from its line. With W < R1 and D < R1 no horizontal arc of radius R1 gets in.

R1, R2, CLEAR = 10.0, 4.0, 0.5
W, D, WALL_TOP, Z0 = 3.0, 4.0, 8.0, 3.0
SOUTH = Box((-W - 25.0, -12.5, WALL_TOP / 2), (50.0, 25.0, WALL_TOP))  # x <= -W, y <= 0: inside the turn
NORTH = Box((-W - 25.0, D + 12.5, WALL_TOP / 2), (50.0, 25.0, WALL_TOP))  # x <= -W, y >= D
PASSAGE = np.array([[0.0, -30.0, Z0], [0.0, D / 2, Z0], [-30.0, D / 2, Z0]])


def _passage_world(ceiling: float, extra=()):
    from planner.scene import Bounds

    bounds = Bounds((-45.0, -40.0, 0.0), (20.0, 35.0, ceiling))
    return CollisionWorld([SOUTH, NORTH, *extra], CLEAR, 3, bounds), bounds


def _in_bounds(bounds, pts):
    return bool(np.all(pts >= bounds.lo - 1e-9) and np.all(pts <= bounds.hi + 1e-9))


def test_narrow_passage_is_entered_by_the_vertical_manoeuvre():
    assert W < R1 and D < R1
    world, bounds = _passage_world(20.0)
    assert world.path_free(PASSAGE)
    # Without R2 the same corner has only fixes 1-3 (arc, push, early turn), and none of them fits.
    assert isinstance(make_flyable(PASSAGE, world, R1, 0.0), TurnFailure)

    fp = make_flyable(PASSAGE, world, R1, R2)
    assert isinstance(fp, FlyablePath) and not fp.replanned
    assert "vertical" in fp.fixes
    turn = [a for a in fp.arcs if a.plane == "horizontal"]
    assert len(turn) == 1 and turn[0].angle_deg == pytest.approx(90) and turn[0].radius >= R1
    assert fp.fixes[turn[0].corner - 1] == "vertical"

    pts = fp.waypoints
    assert np.allclose(pts[0], PASSAGE[0]) and np.allclose(pts[-1], PASSAGE[-1])
    # No two consecutive waypoints share a ground position (that would hide a ground-track corner from the
    # circumradius check), and the profile arcs are really flown (finite radius near R2).
    assert np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1).min() > 1e-6
    h, v = curvature_radii(pts)
    assert h >= R1 and v >= R2 and v < 1.5 * R2
    assert analytic_clearance([SOUTH, NORTH], pts) >= CLEAR - 1e-6
    assert _in_bounds(bounds, pts)
    # Over the inner wall's footprint the path is above its top plus the clearance; in the passage it is back
    # down at the original altitude.
    over = (pts[:, 0] < -W) & (pts[:, 1] < 0)
    assert over.any() and pts[over, 2].min() >= WALL_TOP + CLEAR - 1e-6
    inside = pts[:, 0] < -27.0
    assert inside.any() and np.allclose(pts[inside, 2], Z0)
    d = np.diff(pts, axis=0)
    climb = np.degrees(np.arctan2(np.abs(d[:, 2]), np.linalg.norm(d[:, :2], axis=1)))
    assert climb.max() <= 30.0 + 1e-6

    sp = _sparse(fp)
    assert len(sp) < len(pts) / 4
    assert np.allclose(sp[[0, -1]], pts[[0, -1]])
    assert analytic_clearance([SOUTH, NORTH], sp) >= CLEAR - 1e-6
    assert _in_bounds(bounds, sp)
    assert curvature_radii(sp)[0] >= R1
    assert sp[:, 2].max() >= WALL_TOP + CLEAR - 1e-6
    # The autopilot climbs where the path does: its waypoints include the climb's foot and top on the line.
    on_line = sp[(np.abs(sp[:, 0]) < 1e-9) & (sp[:, 1] < -10)]
    assert {round(float(z), 6) for z in on_line[:, 2]} >= {Z0, round(float(sp[:, 2].max()), 6)}


def test_vertical_manoeuvre_under_a_low_ceiling_is_an_infeasible_turn_naming_the_corner():
    world, _ = _passage_world(WALL_TOP + CLEAR - 0.2)  # no room over the wall
    asked = []
    out = make_flyable(PASSAGE, world, R1, R2, replan=lambda widen: asked.append(widen))
    assert isinstance(out, TurnFailure)
    assert out.corner == 1 and "corner 1" in out.reason and "ceiling" in out.reason
    assert asked == [R1]  # the manoeuvre failed, so a wider detour was asked for (and there was none)


def test_vertical_manoeuvre_into_a_roofed_tunnel_is_an_infeasible_turn():
    roof = Box((-W - 25.0, D / 2, WALL_TOP - 0.5), (50.0, D + 2.0, 1.0))  # closes the passage from above
    world, _ = _passage_world(20.0, extra=(roof,))
    assert world.path_free(PASSAGE)
    out = make_flyable(PASSAGE, world, R1, R2)
    assert isinstance(out, TurnFailure) and out.corner == 1
    assert "flying corner 1 level at z" in out.reason and "cannot keep the clearance" in out.reason


def test_plan_reports_infeasible_turn_for_the_narrow_passage_under_a_low_ceiling():
    from planner.planning import plan
    from planner.result import Status
    from planner.scene import Scene

    scene = Scene.from_dict(
        {
            "format": 1,
            "name": "narrow-passage",
            "dim": 3,
            "bounds": {"min": [-45, -40, 0], "max": [20, 35, WALL_TOP + CLEAR - 0.2]},
            "start": [0, -30, Z0],
            "goal": [-30, D / 2, Z0],
            "vehicle": {"clearance": CLEAR, "r1": R1, "r2": R2},
            "obstacles": [
                {"type": "box", "center": [-W - 30, -25, 4], "size": [60, 50, 8]},
                {"type": "box", "center": [-W - 30, D + 25, 4], "size": [60, 50, 8]},
            ],
        }
    )
    r = plan(scene)
    assert r.status == Status.INFEASIBLE_TURN
    assert "corner" in r.reason and "vertical manoeuvre" in r.reason and "ceiling" in r.reason
