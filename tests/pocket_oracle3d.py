"""The random pockets of tests/pocket_oracle.py lifted to 3D with full-height walls, and their oracle.

Every circle becomes a cylinder, every rectangle a box or a prism, every polygon a prism, and every
ellipse a prism of the polygon of `ELLIPSE_SIDES` sides circumscribed about it; each spans the
bounds' heights, flush with the floor and ceiling or reaching past them. Start and goal keep their
ground position and take random heights at least the clearance (plus `Z_MARGIN`) from the floor and
the ceiling.

The oracle works on the footprint scene: the 2D scene with every ellipse replaced by its
circumscribed polygon, so it is the lifted scene's exact ground track. A path exists in 3D exactly
when one exists round the footprints (every wall is full height), and every 3D path is at least
sqrt(L^2 + dz^2) long, L the oracle's shortest length round the footprints (a lower bound: its arcs
are inscribed) and dz the height between start and goal.
"""

from __future__ import annotations

import math

import numpy as np

from tests.pocket_oracle import connected, pocket_scene, shortest_length

ELLIPSE_SIDES = 16  # the circumscribed polygon reaches 1 / cos(pi / 16) = 1.02 times the semi-axes
Z_MARGIN = 0.05  # start and goal lie this much farther than the clearance from floor and ceiling


def circumscribed_polygon(ellipse: dict, sides: int = ELLIPSE_SIDES) -> list[list[float]]:
    """Vertices of a convex polygon holding the ellipse: the affine image of a regular polygon about the unit circle."""
    a, b = ellipse["axes"]
    yaw = math.radians(ellipse.get("yaw", 0.0))
    cx, cy = ellipse["center"]
    r = (1.0 + 1e-9) / math.cos(
        math.pi / sides
    )  # the regular polygon's vertices, edges tangent to the circle
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for k in range(sides):
        t = 2 * math.pi * (k + 0.5) / sides
        x, y = a * r * math.cos(t), b * r * math.sin(t)
        out.append([cx + x * c - y * s, cy + x * s + y * c])
    return out


def footprint_scene(data: dict) -> dict:
    """The 2D scene with every ellipse replaced by its circumscribed polygon (`circumscribed_polygon`)."""
    obstacles = [
        {"type": "polygon", "vertices": circumscribed_polygon(o)} if o["type"] == "ellipse" else o
        for o in data["obstacles"]
    ]
    return {**data, "obstacles": obstacles, "name": data["name"] + "-footprint"}


def _rectangle_corners(o: dict) -> list[list[float]]:
    w, h = o["size"]
    yaw = math.radians(o.get("yaw", 0.0))
    c, s = math.cos(yaw), math.sin(yaw)
    cx, cy = o["center"]
    return [
        [cx + x * c - y * s, cy + x * s + y * c]
        for x, y in ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))
    ]


def _wall(o: dict, zlo: float, zhi: float, as_prism: bool) -> dict:
    """The full-height solid over the footprint obstacle `o` (circle, rectangle or polygon)."""
    if o["type"] == "circle":
        return {"type": "cylinder", "base": [*o["center"], zlo], "radius": o["radius"], "height": zhi - zlo}
    if o["type"] == "rectangle" and not as_prism:
        return {
            "type": "box",
            "center": [*o["center"], 0.5 * (zlo + zhi)],
            "size": [*o["size"], zhi - zlo],
            "yaw": o.get("yaw", 0.0),
        }
    vertices = _rectangle_corners(o) if o["type"] == "rectangle" else o["vertices"]
    return {"type": "prism", "vertices": vertices, "z": [zlo, zhi]}


def lift(data: dict, seed: int) -> tuple[dict, dict]:
    """(the 3D scene of full-height walls over the 2D scene `data`, its footprint scene) from `seed`."""
    rng = np.random.default_rng([seed, 3])
    foot = footprint_scene(data)
    height = float(rng.uniform(3.0, 15.0))
    obstacles = []
    for o in foot["obstacles"]:
        past = rng.uniform(0.0, 2.0, 2) * (rng.random() < 0.5)  # flush with floor and ceiling, or past them
        obstacles.append(_wall(o, -float(past[0]), height + float(past[1]), bool(rng.random() < 0.5)))
    c = data.get("vehicle", {}).get("clearance", 0.0)
    z = rng.uniform(c + Z_MARGIN, height - c - Z_MARGIN, 2)
    scene = {
        **data,
        "dim": 3,
        "bounds": {"min": [*data["bounds"]["min"], 0.0], "max": [*data["bounds"]["max"], height]},
        "start": [*data["start"], float(z[0])],
        "goal": [*data["goal"], float(z[1])],
        "obstacles": obstacles,
        "name": data["name"].replace("pocket-", "pocket3d-", 1),
    }
    return scene, foot


def pocket_scene3d(seed: int, shape: str | None = None, kind: str | None = None) -> tuple[dict, dict, bool]:
    """(a lifted random pocket, its footprint scene, whether a path exists by construction)."""
    data, reachable = pocket_scene(seed, shape=shape, kind=kind)
    scene, foot = lift(data, seed)
    return scene, foot, reachable


def lower_bound3d(scene: dict, foot: dict) -> float:
    """The oracle's lower bound on a path of the lifted scene (inf when the footprints separate start and goal)."""
    if not connected(foot):
        return math.inf
    return math.hypot(shortest_length(foot), scene["goal"][2] - scene["start"][2])
