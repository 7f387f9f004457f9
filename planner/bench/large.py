"""The 2D scaling families continued past 1,000 obstacles (3,000 and 10,000), and the `planner plan` process time.

The shared families (``scale2d-{disjoint,overlap}-N``, N = 10 ... 1000) stop
at 1,000 obstacles in a 100 m square. `large_scene` continues a family: each
obstacle a copy of one of its 1,000-obstacle scene's, moved to a random place,
at the same density (the square's side grows with sqrt(N)), start and goal
2 m in from opposite corners; ``disjoint`` keeps every obstacle's bounding
circle apart from the others' (and 0.1 m more), ``overlap`` does not. Seeded
by N: the same scene on every run.
"""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

CORNER = 2.0  # start and goal this far in from the corners, as in the shared families
LARGE_COUNTS = (3000, 10000)


def _anchor(o: dict) -> tuple[np.ndarray, float]:
    """An obstacle's reference point and the radius of a circle round it holding the obstacle."""
    if o["type"] == "polygon":
        v = np.asarray(o["vertices"], float)
        c = v.mean(axis=0)
        return c, float(np.linalg.norm(v - c, axis=1).max())
    c = np.asarray(o["center"], float)
    if o["type"] == "circle":
        return c, float(o["radius"])
    if o["type"] == "ellipse":
        return c, float(max(o["axes"]))
    return c, 0.5 * float(np.hypot(*o["size"]))


def _moved(o: dict, to: np.ndarray) -> dict:
    c, _ = _anchor(o)
    out = dict(o)
    if o["type"] == "polygon":
        out["vertices"] = [
            [round(x, 4), round(y, 4)] for x, y in (np.asarray(o["vertices"]) - c + to).tolist()
        ]
    else:
        out["center"] = [round(float(to[0]), 4), round(float(to[1]), 4)]
    return out


def large_scene(name: str, templates: list[dict], n: int, disjoint: bool) -> dict:
    """A scene of `n` copies of `templates` (scene-format obstacles) at the density of 1,000 in 100 m x 100 m."""
    rng = np.random.default_rng(n)
    side = 100.0 * math.sqrt(n / 1000.0)
    start, goal = np.array([CORNER, CORNER]), np.array([side - CORNER, side - CORNER])
    cell = 4.0
    grid: dict[tuple[int, int], list[tuple[np.ndarray, float]]] = {}
    obstacles: list[dict] = []
    for _ in range(1000 * n):
        if len(obstacles) == n:
            break
        o = templates[int(rng.integers(len(templates)))]
        _, r = _anchor(o)
        p = rng.uniform(r, side - r, 2)
        if min(np.linalg.norm(p - start), np.linalg.norm(p - goal)) < r + 1.0:
            continue
        key = (int(p[0] // cell), int(p[1] // cell))
        if disjoint:
            near = [q for i in (-1, 0, 1) for j in (-1, 0, 1) for q in grid.get((key[0] + i, key[1] + j), [])]
            if any(np.linalg.norm(p - q) < r + rq + 0.1 for q, rq in near):
                continue
        grid.setdefault(key, []).append((p, r))
        obstacles.append(_moved(o, p))
    if len(obstacles) < n:
        raise ValueError(f"{name}: room for only {len(obstacles)} of {n} obstacles")
    return {
        "format": 1,
        "name": name,
        "dim": 2,
        "bounds": {"min": [0.0, 0.0], "max": [side, side]},
        "start": start.tolist(),
        "goal": goal.tolist(),
        "vehicle": {"clearance": 0.0, "r1": 0.0, "r2": 0.0},
        "obstacles": obstacles,
    }


def large_families(
    families: dict[str, list[tuple[int, Path]]], folder: Path, counts=LARGE_COUNTS
) -> dict[str, list[tuple[int, Path]]]:
    """The 2D families of `families` that have a 1,000-obstacle scene, continued to `counts` (files in `folder`)."""
    out: dict[str, list[tuple[int, Path]]] = {}
    folder.mkdir(parents=True, exist_ok=True)
    for family, members in families.items():
        base = dict(members).get(1000)
        if not family.startswith("scale2d-") or base is None:
            continue
        templates = json.loads(Path(base).read_text())["obstacles"]
        for n in counts:
            path = folder / f"{family}-{n}.json"
            scene = large_scene(path.stem, templates, n, disjoint="disjoint" in family)
            path.write_text(json.dumps(scene))
            out.setdefault(family, []).append((n, path))
    return out


def cli_seconds(path: Path, repeat: int = 3) -> tuple[float, int]:
    """Median wall time of the whole ``planner plan SCENE`` process (start-up included), and its exit status."""
    times, code = [], 0
    exe = Path(sys.executable).with_name("planner")
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "planner"]
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        code = subprocess.run([*command, "plan", str(path)], capture_output=True, text=True).returncode
        times.append(time.perf_counter() - t0)
    return statistics.median(times), code
