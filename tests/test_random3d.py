"""plan() on random 3D scenes: every ok path keeps the clearance (analytic distances, not fcl), stays in the
bounds, and with turning radii has curvature within 1/R1 and 1/R2; failures are a status with a reason."""

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.planning import plan
from planner.result import Status
from planner.scene import Scene, SceneError
from tests.test_corners import analytic_clearance, curvature_radii

SIZE, TOP = 60.0, 20.0
xy = st.floats(10.0, 50.0)
z = st.floats(0.0, TOP)
obstacle_st = st.one_of(
    st.builds(
        lambda x, y, cz, w, d, h, yaw: {"type": "box", "center": [x, y, cz], "size": [w, d, h], "yaw": yaw},
        xy,
        xy,
        z,
        st.floats(1, 12),
        st.floats(1, 12),
        st.floats(1, 30),
        st.floats(0, 90),
    ),
    st.builds(
        lambda x, y, r, z0, h: {
            "type": "prism",
            "vertices": [[x, y], [x + r, y + 0.3 * r], [x + 0.2 * r, y + r]],
            "z": [z0, z0 + h],
        },
        xy,
        xy,
        st.floats(2, 10),
        st.floats(-2, 12),
        st.floats(1, 25),
    ),
    st.builds(
        lambda x, y, cz, r: {"type": "sphere", "center": [x, y, cz], "radius": r}, xy, xy, z, st.floats(1, 7)
    ),
    st.builds(
        lambda x, y, cz, a, b, c, yaw: {
            "type": "ellipsoid",
            "center": [x, y, cz],
            "axes": [a, b, c],
            "yaw": yaw,
        },
        xy,
        xy,
        z,
        st.floats(1, 6),
        st.floats(1, 6),
        st.floats(1, 6),
        st.floats(0, 180),
    ),
    st.builds(
        lambda x, y, z0, r, h: {"type": "cylinder", "base": [x, y, z0], "radius": r, "height": h},
        xy,
        xy,
        st.floats(-2, 10),
        st.floats(1, 6),
        st.floats(2, 30),
    ),
    st.builds(
        lambda x, y, z0, r, h: {"type": "cone", "base": [x, y, z0], "radius": r, "height": h},
        xy,
        xy,
        st.floats(-2, 6),
        st.floats(1, 7),
        st.floats(3, 20),
    ),
)
height = st.floats(0.5, TOP - 0.5)
start_st = st.tuples(
    st.floats(1.0, 8.0), st.floats(1.0, 59.0), height
)  # west edge to east edge: across the obstacles
goal_st = st.tuples(st.floats(52.0, 59.0), st.floats(1.0, 59.0), height)


def _scene(obstacles, start, goal, clearance, r1=0.0, r2=0.0):
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 3,
            "bounds": {"min": [0, 0, 0], "max": [SIZE, SIZE, TOP]},
            "start": list(start),
            "goal": list(goal),
            "vehicle": {"clearance": clearance, "r1": r1, "r2": r2},
            "obstacles": obstacles,
        }
    )


def _check(scene, result):
    pts = np.asarray(result.path)
    assert np.all(pts >= scene.bounds.lo - 1e-6) and np.all(pts <= scene.bounds.hi + 1e-6)
    assert np.allclose(pts[0], scene.start_point) and np.allclose(pts[-1], scene.goal_point)
    assert analytic_clearance(scene.obstacles, pts) >= scene.vehicle.clearance - 1e-5
    return pts


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    obstacles=st.lists(obstacle_st, min_size=1, max_size=10),
    start=start_st,
    goal=goal_st,
    clearance=st.sampled_from([0.0, 0.5]),
)
def test_random_3d_scenes_ok_paths_keep_the_clearance(obstacles, start, goal, clearance):
    try:
        scene = _scene(obstacles, start, goal, clearance)
    except SceneError:
        assume(False)
    result = plan(scene)
    assert result.status in (Status.OK, Status.UNREACHABLE), result.reason
    if not result.ok:
        assert result.reason
        return
    _check(scene, result)
    straight = float(np.linalg.norm(scene.goal_point - scene.start_point))
    assert result.length >= straight - 1e-9


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    obstacles=st.lists(obstacle_st, min_size=1, max_size=6),
    start=start_st,
    goal=goal_st,
    radii=st.sampled_from([(3.0, 0.0), (0.0, 3.0), (4.0, 2.0)]),
)
def test_random_3d_scenes_with_turning_radii_are_flyable(obstacles, start, goal, radii):
    r1, r2 = radii
    try:
        scene = _scene(obstacles, start, goal, 0.5, r1, r2)
    except SceneError:
        assume(False)
    result = plan(scene)
    assert result.status in (Status.OK, Status.UNREACHABLE, Status.INFEASIBLE_TURN), result.reason
    if not result.ok:
        assert result.reason
        return
    pts = _check(scene, result)
    h, v = curvature_radii(pts)
    assert h >= r1 * (1 - 1e-6)
    assert v >= r2 * (1 - 1e-6)
