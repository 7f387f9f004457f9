"""The planning problem: bounds, start, goal, vehicle limits and convex obstacles.

`Scene.from_dict` / `Scene.load` validate the whole scene format
(``shared/scene-format.md``) and raise one `SceneError` naming the item and
the rule; nothing is planned from an invalid scene. Beyond the format's rules, hostile input:

- the file must be UTF-8 (no byte-order mark, no UTF-16/32) JSON nested no deeper than Python's
  recursion limit; the top level, ``bounds``, ``vehicle`` and each obstacle take only their
  known keys (an unknown key is refused, named); ``format`` and ``dim`` are JSON integers;
- every number is finite and within +-`MAX_ABS` (1e9): NaN, Infinity, 1e400 and 5000-digit
  integers are refused where they stand, item named, and nothing fcl or numpy cannot take
  reaches the planner;
- a start or goal exactly at the clearance from an obstacle is refused (as `planner plan`
  refuses it);
- obstacles may lie anywhere within +-1e9, also far outside the bounds: the path never leaves
  the bounds, so such an obstacle is harmless, kept (its index stays the file's) and never hit.

>>> scene = Scene.from_dict({"format": 1, "name": "demo", "dim": 2,
...     "bounds": {"min": [0, 0], "max": [10, 10]}, "start": [1, 1], "goal": [9, 9],
...     "vehicle": {"clearance": 0.5}, "obstacles": [
...         {"type": "circle", "center": [5, 5], "radius": 2}]})
>>> scene.obstacles[0]
Circle(center=(5.0, 5.0), radius=2.0)
"""

from __future__ import annotations

import json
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
_SCENE_KEYS = {"format", "name", "dim", "bounds", "start", "goal", "vehicle", "obstacles"}
#: The largest magnitude any number of a scene may have (metres, degrees): far past any real
#: scene, and small enough that fcl and numpy compute distances and spans without overflow.
MAX_ABS = 1e9
#: A start or goal must lie more than clearance + this x the scene's span from every obstacle:
#: a point exactly at the clearance is refused, as `planner plan`'s collision check refuses it,
#: so `check` and `plan` agree on it (the slack absorbs rounding between the two distance codes).
CLEARANCE_SLACK = 1e-12
_MAX_DIGITS = 30  # an integer literal longer than this is refused before Python converts it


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
            raw = path.read_bytes()
        except OSError as exc:
            raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from exc
        try:
            data = parse_json(raw)
        except SceneError as exc:
            raise SceneError(f"{path}: {exc}") from exc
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


class _LongInt(int):
    """An integer literal too long to convert (Python's limit is 4300 digits): kept as 10**31 so
    that the range rule refuses it where it is used, the item named, and its length remembered."""

    digits: int


def _constant(name: str) -> float:
    return float(name.replace("Infinity", "inf"))  # NaN, Infinity: refused where used, item named


def _checked_int(text: str) -> int:
    if len(text) <= _MAX_DIGITS:
        return int(text)
    big = _LongInt(10**31)
    big.digits = len(text.lstrip("-"))
    return big


def parse_json(raw: bytes | str) -> Any:
    """The JSON value of a scene file's bytes: UTF-8 text only (no BOM, no UTF-16), no nesting
    past Python's recursion limit, else `SceneError`. NaN, Infinity, 1e400 (inf) and integers of
    more than 30 digits parse, to be refused by the range rule where they are used, so that
    the message names the item."""
    if isinstance(raw, bytes):
        if raw.startswith((b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff")) or b"\x00" in raw[:4]:
            raise SceneError("not UTF-8: the file starts with a byte-order mark or UTF-16/32 bytes")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise SceneError(f"not UTF-8: byte {exc.start}: {exc.reason}") from None
    else:
        text = raw
    try:
        return json.loads(text, parse_constant=_constant, parse_int=_checked_int)
    except RecursionError:
        raise SceneError("not JSON: nested too deeply") from None
    except json.JSONDecodeError as exc:
        raise SceneError(f"not JSON: {exc}") from None
    except ValueError as exc:  # e.g. Python's integer conversion limit
        raise SceneError(f"not JSON: {exc}") from None


def _number(value: Any, where: str) -> float:
    if type(value) is not float and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise SceneError(f"{where}: must be a number, got {_short(value)}")
    if not (-MAX_ABS <= value <= MAX_ABS):  # NaN fails this too
        raise SceneError(f"{where}: must be finite and within +-{MAX_ABS:g}, got {_short(value)}")
    return float(value)


def _short(value: Any) -> str:
    """repr of a value, cut short (a hostile file's value may be huge)."""
    if isinstance(value, _LongInt):
        return f"an integer of {value.digits} digits"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return "an integer of more than 30 digits"
    try:
        text = repr(value)
    except (RecursionError, ValueError):
        return f"a {type(value).__name__}"
    return text if len(text) <= 60 else text[:57] + "..."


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
        raise SceneError(f"{where}: must be a list of {n} numbers, got {_short(value)}")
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
        unknown = set(self.data) - _SCENE_KEYS
        if unknown:
            raise SceneError(
                f"scene: unknown field(s) {sorted(map(str, unknown))}; known: {sorted(_SCENE_KEYS)}"
            )
        fmt = self.field("format")
        if type(fmt) is not int or fmt != FORMAT_VERSION:
            raise SceneError(f"format: must be the integer {FORMAT_VERSION}, got {_short(fmt)}")
        dim = self.field("dim")
        if type(dim) is not int or dim not in (2, 3):
            raise SceneError(f"dim: must be the integer 2 or 3, got {_short(dim)}")
        name = self.data.get("name", "")
        if not isinstance(name, str):
            raise SceneError(f"name: must be text, got {_short(name)}")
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
        _check_clear(obstacles, start, goal, bounds, vehicle.clearance)
        return Scene(
            dim=dim, bounds=bounds, start=start, goal=goal, vehicle=vehicle, obstacles=obstacles, name=name
        )

    def bounds(self, dim: int) -> Bounds:
        raw = self.field("bounds")
        if not isinstance(raw, dict) or set(raw) != {"min", "max"}:
            raise SceneError("bounds: must be an object with 'min' and 'max' (and nothing else)")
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
            raise SceneError(f"vehicle: unknown field(s) {sorted(map(str, unknown))}")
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


def _bounding_ball(o: Obstacle) -> tuple[tuple[float, ...], float]:
    """A ball (centre, radius) holding the obstacle, from its fields in plain floats."""
    if isinstance(o, (Circle, Sphere)):
        return o.center, o.radius
    if isinstance(o, (Ellipse, Ellipsoid)):
        return o.center, max(o.axes)
    if isinstance(o, (Rectangle, Box)):
        return o.center, 0.5 * float(np.sqrt(sum(x * x for x in o.size)))
    if isinstance(o, (Polygon, Prism)):
        x0, y0 = o.points[0]
        r = max((x - x0) ** 2 + (y - y0) ** 2 for x, y in o.points) ** 0.5
        if isinstance(o, Polygon):
            return (x0, y0), r
        zc, hz = 0.5 * (o.z[0] + o.z[1]), 0.5 * (o.z[1] - o.z[0])
        return (x0, y0, zc), (r * r + hz * hz) ** 0.5
    x, y, z = o.base  # cylinder, cone
    h = 0.5 * o.height
    return (x, y, z + h), (o.radius**2 + h * h) ** 0.5


def _check_clear(
    obstacles: tuple[Obstacle, ...], start: tuple, goal: tuple, bounds: Bounds, clearance: float
) -> None:
    """Start and goal at least clearance (+ `CLEARANCE_SLACK` x span) from every obstacle.

    One numpy pass over every obstacle's bounding ball (`_bounding_ball`):
    a point farther than the clearance from the ball is that far from the
    obstacle; circles and spheres are their ball, the exact answer. The few
    other obstacles a ball does not clear get one `signed_distance` call
    each for both points."""
    span = float(np.linalg.norm(bounds.hi - bounds.lo))
    need = clearance + CLEARANCE_SLACK * span
    pts = np.array([start, goal], float)
    if not obstacles:
        return
    balls = [_bounding_ball(o) for o in obstacles]
    centers = np.array([c for c, _ in balls], float)
    radii = np.array([r for _, r in balls], float)
    k = centers.shape[1]
    d = np.linalg.norm(pts[None, :, :k] - centers[:, None, :], axis=2) - radii[:, None]
    for i in np.flatnonzero((d <= need).any(axis=1)).tolist():
        if not isinstance(obstacles[i], (Circle, Sphere)):
            d[i] = obstacles[i].signed_distance(pts)
    bad = np.argwhere(d <= need)
    if len(bad):
        i, j = (int(x) for x in bad[np.lexsort((bad[:, 0], bad[:, 1]))][0])
        label, point = ("start", start) if j == 0 else ("goal", goal)
        raise SceneError(
            f"obstacles[{i}] ({obstacles[i].kind}): {label} {list(point)} lies inside it grown by "
            f"clearance {clearance:g} (distance {d[i, j]:.6g}; must be more than the clearance)"
        )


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
    if not isinstance(kind, str):
        raise SceneError(f"{where}: type must be text, one of {sorted(shapes)}, got {_short(kind)}")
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
        raise SceneError(f"{where} ({kind}): unknown field(s) {sorted(map(str, unknown))}")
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
