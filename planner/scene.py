"""The planning problem: bounds, start, goal, vehicle limits and convex obstacles.

`Scene.from_dict` / `Scene.load` validate the whole scene format
(``shared/scene-format.md``) and raise one `SceneError` naming the item and
the rule; nothing is planned from an invalid scene.

>>> scene = Scene.from_dict({"format": 1, "name": "demo", "dim": 2,
...     "bounds": {"min": [0, 0], "max": [10, 10]}, "start": [1, 1], "goal": [9, 9],
...     "vehicle": {"clearance": 0.5}, "obstacles": [
...         {"type": "circle", "center": [5, 5], "radius": 2}]})
>>> scene.obstacles[0]
Circle(center=(5.0, 5.0), radius=2.0)
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import PlannerError
from planner.geometry import is_convex_polygon
from planner.shapes import (
    SHAPES_2D,
    SHAPES_3D,
    Box,
    Circle,
    Cone,
    Cylinder,
    Ellipse,
    Ellipsoid,
    Obstacle,
    Polygon,
    Prism,
    Rectangle,
    Sphere,
)

FORMAT_VERSION = 1
_OPTIONAL_OBSTACLE_KEYS = {"id", "label", "name"}


class SceneError(PlannerError):
    """A scene file breaks a rule of the format; the message names the item and the rule."""


@dataclass(frozen=True)
class Bounds:
    min: tuple[float, ...]
    max: tuple[float, ...]

    @property
    def lo(self) -> np.ndarray:
        return np.asarray(self.min, float)

    @property
    def hi(self) -> np.ndarray:
        return np.asarray(self.max, float)

    def contains(self, point, tol: float = 1e-9) -> bool:
        p = np.asarray(point, float)
        return bool(np.all(p >= self.lo - tol) and np.all(p <= self.hi + tol))


@dataclass(frozen=True)
class Vehicle:
    clearance: float = 0.0
    r1: float = 0.0  # horizontal turning radius
    r2: float = 0.0  # vertical turning radius


@dataclass(frozen=True)
class Scene:
    dim: int
    bounds: Bounds
    start: tuple[float, ...]
    goal: tuple[float, ...]
    vehicle: Vehicle = field(default_factory=Vehicle)
    obstacles: tuple[Obstacle, ...] = ()
    name: str = ""

    @property
    def start_point(self) -> np.ndarray:
        return np.asarray(self.start, float)

    @property
    def goal_point(self) -> np.ndarray:
        return np.asarray(self.goal, float)

    # ------------------------------------------------------------ loading

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except OSError as exc:
            raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from exc
        except json.JSONDecodeError as exc:
            raise SceneError(f"{path}: not JSON: {exc}") from exc
        try:
            return cls.from_dict(data)
        except SceneError as exc:
            raise SceneError(f"{path}: {exc}") from exc

    @classmethod
    def from_dict(cls, data: Any) -> Scene:
        return _SceneReader(data).read()

    def to_dict(self) -> dict:
        return {
            "format": FORMAT_VERSION,
            "name": self.name,
            "dim": self.dim,
            "bounds": {"min": list(self.bounds.min), "max": list(self.bounds.max)},
            "start": list(self.start),
            "goal": list(self.goal),
            "vehicle": {"clearance": self.vehicle.clearance, "r1": self.vehicle.r1, "r2": self.vehicle.r2},
            "obstacles": [o.to_dict() for o in self.obstacles],
        }


# ---------------------------------------------------------------- validation


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(f"{where}: must be a number, got {value!r}")
    if not math.isfinite(value):
        raise SceneError(f"{where}: must be finite, got {value!r}")
    return float(value)


def _positive(value: Any, where: str) -> float:
    x = _number(value, where)
    if x <= 0:
        raise SceneError(f"{where}: must be > 0, got {x:g}")
    return x


def _non_negative(value: Any, where: str) -> float:
    x = _number(value, where)
    if x < 0:
        raise SceneError(f"{where}: must be >= 0, got {x:g}")
    return x


def _vector(value: Any, n: int, where: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise SceneError(f"{where}: must be a list of {n} numbers, got {value!r}")
    return tuple(_number(v, f"{where}[{i}]") for i, v in enumerate(value))


def _vec2(value: Any, where: str) -> tuple[float, float]:
    x, y = _vector(value, 2, where)
    return x, y


def _vec3(value: Any, where: str) -> tuple[float, float, float]:
    x, y, z = _vector(value, 3, where)
    return x, y, z


class _SceneReader:
    """Reads one scene dict, checking every rule of the format in order."""

    def __init__(self, data: Any):
        if not isinstance(data, dict):
            raise SceneError("scene: must be a JSON object")
        self.data = data

    def field(self, key: str) -> Any:
        if key not in self.data:
            raise SceneError(f"scene: missing field '{key}'")
        return self.data[key]

    def read(self) -> Scene:
        fmt = self.field("format")
        if fmt != FORMAT_VERSION:
            raise SceneError(f"format: must be {FORMAT_VERSION}, got {fmt!r}")
        dim = self.field("dim")
        if dim not in (2, 3) or isinstance(dim, bool):
            raise SceneError(f"dim: must be 2 or 3, got {dim!r}")
        name = self.data.get("name", "")
        if not isinstance(name, str):
            raise SceneError(f"name: must be text, got {name!r}")
        bounds = self.bounds(dim)
        vehicle = self.vehicle()
        obstacles_raw = self.field("obstacles")
        if not isinstance(obstacles_raw, list):
            raise SceneError("obstacles: must be a list")
        obstacles = tuple(_read_obstacle(o, i, dim) for i, o in enumerate(obstacles_raw))
        start = _vector(self.field("start"), dim, "start")
        goal = _vector(self.field("goal"), dim, "goal")
        for label, point in (("start", start), ("goal", goal)):
            if not bounds.contains(point, tol=0.0):
                raise SceneError(
                    f"{label}: {list(point)} lies outside bounds {list(bounds.min)}..{list(bounds.max)}"
                )
            p = np.asarray(point, float).reshape(1, -1)
            for i, obstacle in enumerate(obstacles):
                d = float(obstacle.signed_distance(p)[0])
                if d < vehicle.clearance:
                    raise SceneError(
                        f"obstacles[{i}] ({obstacle.kind}): {label} {list(point)} lies inside it grown by "
                        f"clearance {vehicle.clearance:g} (distance {d:.4g})"
                    )
        return Scene(
            dim=dim, bounds=bounds, start=start, goal=goal, vehicle=vehicle, obstacles=obstacles, name=name
        )

    def bounds(self, dim: int) -> Bounds:
        raw = self.field("bounds")
        if not isinstance(raw, dict) or "min" not in raw or "max" not in raw:
            raise SceneError("bounds: must be an object with 'min' and 'max'")
        lo = _vector(raw["min"], dim, "bounds.min")
        hi = _vector(raw["max"], dim, "bounds.max")
        for i, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:
                raise SceneError(f"bounds: min[{i}] = {a:g} must be below max[{i}] = {b:g}")
        return Bounds(lo, hi)

    def vehicle(self) -> Vehicle:
        raw = self.data.get("vehicle", {})
        if not isinstance(raw, dict):
            raise SceneError("vehicle: must be an object")
        unknown = set(raw) - {"clearance", "r1", "r2"}
        if unknown:
            raise SceneError(f"vehicle: unknown field(s) {sorted(unknown)}")
        return Vehicle(
            clearance=_non_negative(raw.get("clearance", 0.0), "vehicle.clearance"),
            r1=_non_negative(raw.get("r1", 0.0), "vehicle.r1"),
            r2=_non_negative(raw.get("r2", 0.0), "vehicle.r2"),
        )


_FIELDS = {
    "rectangle": ({"center", "size"}, {"yaw"}),
    "polygon": ({"vertices"}, set()),
    "circle": ({"center", "radius"}, set()),
    "ellipse": ({"center", "axes"}, {"yaw"}),
    "box": ({"center", "size"}, {"yaw"}),
    "prism": ({"vertices", "z"}, set()),
    "sphere": ({"center", "radius"}, set()),
    "ellipsoid": ({"center", "axes"}, {"yaw"}),
    "cylinder": ({"base", "radius", "height"}, set()),
    "cone": ({"base", "radius", "height"}, set()),
}


def _convex_vertices(raw: Any, where: str) -> tuple[tuple[float, float], ...]:
    if not isinstance(raw, list) or len(raw) < 3:
        raise SceneError(f"{where}: a polygon needs at least 3 vertices")
    pts = tuple(_vec2(v, f"{where}[{i}]") for i, v in enumerate(raw))
    if not is_convex_polygon(np.asarray(pts)):
        raise SceneError(f"{where}: polygon must be convex and simple (no repeated vertices, non-zero area)")
    return pts


def _read_obstacle(raw: Any, index: int, dim: int) -> Obstacle:
    where = f"obstacles[{index}]"
    if not isinstance(raw, dict):
        raise SceneError(f"{where}: must be an object")
    kind = raw.get("type")
    shapes = SHAPES_2D if dim == 2 else SHAPES_3D
    if kind not in shapes:
        other = SHAPES_3D if dim == 2 else SHAPES_2D
        hint = f" ('{kind}' is a {5 - dim}D shape)" if kind in other else ""
        raise SceneError(
            f"{where}: type must be one of {sorted(shapes)} in a {dim}D scene, got {kind!r}{hint}"
        )
    required, optional = _FIELDS[str(kind)]  # kind is one of the shape names: checked above
    missing = required - set(raw)
    if missing:
        raise SceneError(f"{where} ({kind}): missing field(s) {sorted(missing)}")
    unknown = set(raw) - required - optional - _OPTIONAL_OBSTACLE_KEYS - {"type"}
    if unknown:
        raise SceneError(f"{where} ({kind}): unknown field(s) {sorted(unknown)}")
    w = f"{where} ({kind})"
    yaw = _number(raw.get("yaw", 0.0), f"{w}.yaw")

    if kind == "rectangle":
        size = _vec2(raw["size"], f"{w}.size")
        [_positive(s, f"{w}.size[{i}]") for i, s in enumerate(size)]
        return Rectangle(_vec2(raw["center"], f"{w}.center"), size, yaw)
    if kind == "polygon":
        return Polygon(_convex_vertices(raw["vertices"], f"{w}.vertices"))
    if kind == "circle":
        return Circle(_vec2(raw["center"], f"{w}.center"), _positive(raw["radius"], f"{w}.radius"))
    if kind == "ellipse":
        axes = _vec2(raw["axes"], f"{w}.axes")
        [_positive(a, f"{w}.axes[{i}]") for i, a in enumerate(axes)]
        return Ellipse(_vec2(raw["center"], f"{w}.center"), axes, yaw)
    if kind == "box":
        size3 = _vec3(raw["size"], f"{w}.size")
        [_positive(s, f"{w}.size[{i}]") for i, s in enumerate(size3)]
        return Box(_vec3(raw["center"], f"{w}.center"), size3, yaw)
    if kind == "prism":
        z = _vec2(raw["z"], f"{w}.z")
        if not z[0] < z[1]:
            raise SceneError(f"{w}.z: zmin {z[0]:g} must be below zmax {z[1]:g}")
        return Prism(_convex_vertices(raw["vertices"], f"{w}.vertices"), z)
    if kind == "sphere":
        return Sphere(_vec3(raw["center"], f"{w}.center"), _positive(raw["radius"], f"{w}.radius"))
    if kind == "ellipsoid":
        axes3 = _vec3(raw["axes"], f"{w}.axes")
        [_positive(a, f"{w}.axes[{i}]") for i, a in enumerate(axes3)]
        return Ellipsoid(_vec3(raw["center"], f"{w}.center"), axes3, yaw)
    base = _vec3(raw["base"], f"{w}.base")
    radius = _positive(raw["radius"], f"{w}.radius")
    height = _positive(raw["height"], f"{w}.height")
    return (Cylinder if kind == "cylinder" else Cone)(base, radius, height)
