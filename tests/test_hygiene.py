"""Flyable path hygiene: no segment shorter than MIN_SEGMENT_M, no repeated point, a heading everywhere."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import plan
from planner.collision import CollisionWorld
from planner.corners import TurnFailure, make_flyable
from planner.corners.flyable import MIN_SEGMENT_M
from planner.scene import Scene

DATA = Path(__file__).resolve().parents[1] / "planner" / "data"


def _assert_clean(points, max_turn_deg: float | None = None) -> None:
    pts = np.asarray(points, float)
    assert np.isfinite(pts).all()
    if len(pts) < 2:
        return
    seg = np.diff(pts, axis=0)
    length = np.linalg.norm(seg, axis=1)
    assert length.min() >= MIN_SEGMENT_M * (1 - 1e-9), length.min()
    heading = seg / length[:, None]
    assert np.isfinite(heading).all()
    if max_turn_deg is not None and len(pts) > 2:
        turn = np.degrees(np.arccos(np.clip((heading[:-1] * heading[1:]).sum(axis=1), -1, 1)))
        assert turn.max() <= max_turn_deg


def test_the_hypothesis_case_of_three_points_has_a_heading_everywhere():
    # Found by tests/test_corners.py::test_flyable_paths_meet_curvature_bounds (r1 0.57, r2 0.96): the goal
    # was sampled twice, a zero-length last segment and a NaN heading.
    poly = np.array(
        [[1.0, 60.0, 5.5510100982944826], [30.0, 60.0, 0.12189463996721539], [0.0, 0.0, 4.435726373315045]]
    )
    fp = make_flyable(poly, CollisionWorld([], 0.0, 3), 0.57, 0.96)
    assert not isinstance(fp, TurnFailure)
    _assert_clean(fp.waypoints, max_turn_deg=10.0)
    _assert_clean(fp.sparse)
    assert np.allclose(fp.waypoints[-1], poly[-1]) and np.allclose(fp.waypoints[0], poly[0])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.tuples(st.floats(0, 60), st.floats(0, 60), st.floats(0, 8)), min_size=3, max_size=6),
    st.floats(0.5, 3.0),
    st.floats(0.3, 2.0),
)
def test_flyable_samples_are_clean(points, r1, r2):
    poly = np.array(points)
    keep = [0] + [i for i in range(1, len(poly)) if np.linalg.norm(poly[i, :2] - poly[i - 1, :2]) > 1.0]
    poly = poly[keep]
    if len(poly) < 2:
        return
    fp = make_flyable(poly, CollisionWorld([], 0.0, 3), r1, r2)
    if isinstance(fp, TurnFailure):
        return
    _assert_clean(fp.waypoints, max_turn_deg=10.0)
    _assert_clean(fp.sparse)


def test_the_json_path_and_waypoints_of_the_paper_scenes_are_clean():
    for name, vehicle in (
        ("fig10-cuboids.json", {"clearance": 0.5, "r1": 2.0, "r2": 2.0}),
        ("fig11-hybrid.json", {"clearance": 0.5, "r1": 2.0, "r2": 1.0}),
        ("fig8-circles.json", {"clearance": 0.2, "r1": 1.0}),
        ("fig9-rectangles.json", {"clearance": 0.0}),
    ):
        data = json.loads((DATA / name).read_text())
        data["vehicle"] = {**data.get("vehicle", {}), **vehicle}
        out = plan(Scene.from_dict(data)).to_json()
        assert out["status"] == "ok", (name, out.get("reason"))
        _assert_clean(out["path"])
        if "waypoints" in out:
            _assert_clean(out["waypoints"])
