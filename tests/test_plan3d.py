"""The shared 3D scenes and the scenes with turning radii plan with ok; clearance and curvature checked analytically."""

import json

import numpy as np
import pytest

from planner.planning import plan
from planner.scene import Scene
from tests.conftest import SHARED_SCENES, shared_optimal_lengths, shared_scene_paths
from tests.test_corners import analytic_clearance, curvature_radii


def _flyable_scenes():
    return [
        p
        for p in shared_scene_paths()
        if json.loads(p.read_text())["vehicle"].get("r1", 0) > 0
        or json.loads(p.read_text())["vehicle"].get("r2", 0) > 0
    ]


def _ids(paths):
    return [p.stem for p in paths]


SCENES_3D = shared_scene_paths(3)
FLYABLE = _flyable_scenes()


def _in_bounds(scene, pts):
    return np.all(pts >= scene.bounds.lo - 1e-9) and np.all(pts <= scene.bounds.hi + 1e-9)


@pytest.mark.parametrize("path", SCENES_3D, ids=_ids(SCENES_3D))
def test_3d_scene_plans_ok_within_reference(path):
    scene = Scene.load(path)
    r = plan(scene)
    assert r.ok, r.reason
    pts = np.asarray(r.path)
    assert _in_bounds(scene, pts)
    assert analytic_clearance(scene.obstacles, pts) >= scene.vehicle.clearance - 1e-6
    ref = shared_optimal_lengths().get(path.stem)
    if ref:
        # The reference is a grid upper bound given to 4 decimals, without corner fixes: the polyline
        # the corners round must be no longer (up to the reference's rounding).
        poly = np.asarray(r.corners if r.corners else r.path)
        assert np.linalg.norm(np.diff(poly, axis=0), axis=1).sum() <= ref["length"] + 5e-5


@pytest.mark.parametrize("path", FLYABLE, ids=_ids(FLYABLE))
def test_turning_radius_scene_is_flyable(path):
    scene = Scene.load(path)
    r = plan(scene)
    assert r.ok, r.reason
    pts = np.asarray(r.path)
    h, v = curvature_radii(pts)
    assert h >= scene.vehicle.r1
    if scene.dim == 3:
        assert v >= scene.vehicle.r2
    assert analytic_clearance(scene.obstacles, pts) >= scene.vehicle.clearance - 1e-6
    assert r.corners and "arcs" in r.extra and "turn_starts" in r.extra


SMOOTH = [p for p in SCENES_3D if p.stem in ("fig11-hybrid", "scale3d-disjoint-10", "scale3d-overlap-10")]


@pytest.mark.parametrize("path", SMOOTH, ids=_ids(SMOOTH))
def test_ifds_gives_a_valid_path_on_smooth_solids(path):
    scene = Scene.load(path)
    r = plan(scene, "ifds")
    assert r.ok, r.reason
    assert analytic_clearance(scene.obstacles, np.asarray(r.path)) >= scene.vehicle.clearance - 1e-6


def test_scenes_folder_present_or_skipped():
    if not SHARED_SCENES.is_dir():
        pytest.skip("../shared/scenes is absent")
    assert SCENES_3D
