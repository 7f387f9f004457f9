"""Scene loading and validation: every rule of the format refused with the item and the rule named."""

from __future__ import annotations

import copy
import json

import pytest

from planner.scene import Scene, SceneError
from planner.shapes import Box, Circle, Cone, Ellipse, Polygon, Prism, Rectangle

from .conftest import shared_scene_paths

BASE_2D = {
    "format": 1,
    "name": "t",
    "dim": 2,
    "bounds": {"min": [0, 0], "max": [10, 10]},
    "start": [1, 1],
    "goal": [9, 9],
    "vehicle": {"clearance": 0.5, "r1": 0, "r2": 0},
    "obstacles": [
        {"type": "rectangle", "center": [5, 5], "size": [2, 1], "yaw": 30},
        {"type": "polygon", "vertices": [[2, 6], [3, 6], [2.5, 7]]},
        {"type": "circle", "center": [7, 3], "radius": 1},
        {"type": "ellipse", "center": [3, 3], "axes": [1, 0.5], "yaw": 10},
    ],
}

BASE_3D = {
    "format": 1,
    "dim": 3,
    "bounds": {"min": [0, 0, 0], "max": [10, 10, 5]},
    "start": [1, 1, 0],
    "goal": [9, 9, 2],
    "obstacles": [
        {"type": "box", "center": [5, 5, 1], "size": [2, 1, 2]},
        {"type": "prism", "vertices": [[2, 6], [3, 6], [2.5, 7]], "z": [0, 3]},
        {"type": "sphere", "center": [7, 3, 2], "radius": 1},
        {"type": "ellipsoid", "center": [3, 7, 2], "axes": [1, 0.5, 0.5]},
        {"type": "cylinder", "base": [7, 7, 0], "radius": 0.5, "height": 3},
        {"type": "cone", "base": [4, 8, 0], "radius": 0.5, "height": 2},
    ],
}


def with_change(base: dict, path: list, value) -> dict:
    data = copy.deepcopy(base)
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


def test_valid_2d_and_3d_scenes_load_with_every_shape():
    s2 = Scene.from_dict(BASE_2D)
    assert [type(o) for o in s2.obstacles] == [Rectangle, Polygon, Circle, Ellipse]
    assert s2.vehicle.clearance == 0.5
    s3 = Scene.from_dict(BASE_3D)
    assert s3.dim == 3 and len(s3.obstacles) == 6
    assert isinstance(s3.obstacles[0], Box) and isinstance(s3.obstacles[1], Prism)
    assert isinstance(s3.obstacles[5], Cone)


def test_round_trip_through_to_dict():
    scene = Scene.from_dict(BASE_3D)
    assert Scene.from_dict(json.loads(json.dumps(scene.to_dict()))) == scene


@pytest.mark.parametrize(
    "path,value,expected",
    [
        (["format"], 2, "format"),
        (["dim"], 4, "dim"),
        (["bounds", "max"], [0, 10], "bounds: min[0]"),
        (["start"], [1, 1, 1], "start"),
        (["goal"], [11, 5], "goal"),
        (["start"], [5, 5], "obstacles[0] (rectangle): start"),
        (["vehicle", "clearance"], -1, "vehicle.clearance: must be >= 0"),
        (["vehicle", "r1"], float("nan"), "vehicle.r1: must be finite"),
        (["obstacles", 0, "size"], [2, -1], "obstacles[0] (rectangle).size[1]: must be > 0"),
        (
            ["obstacles", 1, "vertices"],
            [[2, 6], [3, 6], [2.2, 6.2], [2.5, 7]],
            "obstacles[1] (polygon).vertices: polygon must be convex",
        ),
        (["obstacles", 1, "vertices"], [[2, 6], [3, 6]], "at least 3 vertices"),
        (["obstacles", 1, "vertices"], [[2, 6], [3, 6], [4, 6]], "convex"),
        (["obstacles", 2, "radius"], 0, "obstacles[2] (circle).radius: must be > 0"),
        (["obstacles", 2, "center"], [7, "x"], "obstacles[2] (circle).center[1]: must be a number"),
        (["obstacles", 3, "axes"], [1], "obstacles[3] (ellipse).axes"),
        (["obstacles", 3, "yaw"], float("inf"), "obstacles[3] (ellipse).yaw: must be finite"),
        (["obstacles", 2, "type"], "sphere", "obstacles[2]: type must be one of"),
        (["obstacles", 2, "type"], "hexagon", "obstacles[2]: type"),
        (["obstacles", 2, "raduis"], 1, "unknown field"),
        (["obstacles", 2, "radius"], KeyError, "obstacles[2] (circle): missing field(s) ['radius']"),
        (["bounds"], KeyError, "missing field 'bounds'"),
    ],
)
def test_invalid_2d_scene_names_item_and_rule(path, value, expected):
    with pytest.raises(SceneError) as err:
        Scene.from_dict(with_change(BASE_2D, path, value))
    assert expected in str(err.value)


@pytest.mark.parametrize(
    "path,value,expected",
    [
        (["obstacles", 1, "z"], [3, 1], "obstacles[1] (prism).z: zmin 3 must be below zmax 1"),
        (["obstacles", 4, "height"], -2, "obstacles[4] (cylinder).height: must be > 0"),
        (["obstacles", 5, "base"], [4, 8], "obstacles[5] (cone).base"),
        (["obstacles", 0, "type"], "rectangle", "('rectangle' is a 2D shape)"),
        (["goal"], [7, 3, 2], "obstacles[2] (sphere): goal"),
    ],
)
def test_invalid_3d_scene_names_item_and_rule(path, value, expected):
    with pytest.raises(SceneError) as err:
        Scene.from_dict(with_change(BASE_3D, path, value))
    assert expected in str(err.value)


def test_start_inside_grown_obstacle_is_refused_but_outside_accepted():
    near = with_change(BASE_2D, ["start"], [7, 1.7])  # 1.3 from the circle's centre: within r + clearance
    with pytest.raises(SceneError, match="obstacles\\[2\\] \\(circle\\): start"):
        Scene.from_dict(near)
    Scene.from_dict(with_change(BASE_2D, ["start"], [7, 1.4]))  # 1.6 away: outside


def test_load_reports_file_and_json_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(SceneError, match="bad.json: not JSON"):
        Scene.load(bad)
    with pytest.raises(SceneError, match="cannot read"):
        Scene.load(tmp_path / "missing.json")


@pytest.mark.parametrize("path", shared_scene_paths(), ids=lambda p: p.stem)
def test_every_shared_scene_loads(path):
    scene = Scene.load(path)
    assert scene.dim in (2, 3) and len(scene.obstacles) > 0
