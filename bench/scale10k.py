"""10,000 obstacles in 2D: planning time and the whole `planner plan` process, against 1,000.

    python bench/scale10k.py [--counts 1000 10000] [--repeat 3] [--out DIR] [--profile]

The scenes continue the scaling families of ../shared/scenes (``scale2d-disjoint-N``,
``scale2d-overlap-N``): the same obstacles (each one a copy of an obstacle of the family's
1,000-obstacle scene, moved to a random place) at the same density, so the square grows with
sqrt(N) (side 100 m at 1,000) and start and goal stay in opposite corners. ``disjoint`` keeps
every obstacle's bounding circle apart from the others; ``overlap`` does not. Fixed seeds: the
scenes are the same on every run (written to --out, a temporary folder by default).

Prints per scene: the median over --repeat of the planning time (`PlanResult.time_s`, cold as
`planner bench` times it: scene loaded afresh, memoised geometry cleared), of `Scene.load`, and of
the whole ``planner plan SCENE`` process (wall clock, start-up included); the status and length.
``--profile`` prints pyinstrument's profile of one load and plan of the largest scene.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner import memo, plan  # noqa: E402
from planner.scene import Scene  # noqa: E402

SHARED = ROOT.parent / "shared" / "scenes"
FAMILIES = ("disjoint", "overlap")
CORNER = 2.0  # start and goal sit this far in from the corners, as in the shared families


def _templates(family: str) -> list[dict]:
    return json.loads((SHARED / f"scale2d-{family}-1000.json").read_text())["obstacles"]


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


def scene(family: str, n: int, seed: int = 0) -> dict:
    """The ``scale2d-{family}-{n}`` scene of this benchmark (see the module docstring)."""
    rng = np.random.default_rng(seed + n)
    templates = _templates(family)
    side = 100.0 * math.sqrt(n / 1000.0)
    start, goal = np.array([CORNER, CORNER]), np.array([side - CORNER, side - CORNER])
    cell = 4.0
    grid: dict[tuple[int, int], list[tuple[np.ndarray, float]]] = {}
    obstacles: list[dict] = []
    while len(obstacles) < n:
        o = templates[int(rng.integers(len(templates)))]
        _, r = _anchor(o)
        p = rng.uniform(r, side - r, 2)
        if min(np.linalg.norm(p - start), np.linalg.norm(p - goal)) < r + 1.0:
            continue
        key = (int(p[0] // cell), int(p[1] // cell))
        if family == "disjoint":
            near = (grid.get((key[0] + i, key[1] + j), []) for i in (-1, 0, 1) for j in (-1, 0, 1))
            if any(np.linalg.norm(p - q) < r + rq + 0.1 for cellful in near for q, rq in cellful):
                continue
        grid.setdefault(key, []).append((p, r))
        obstacles.append(_moved(o, p))
    return {
        "format": 1,
        "name": f"scale2d-{family}-{n}",
        "dim": 2,
        "bounds": {"min": [0.0, 0.0], "max": [side, side]},
        "start": start.tolist(),
        "goal": goal.tolist(),
        "vehicle": {"clearance": 0.0, "r1": 0.0, "r2": 0.0},
        "obstacles": obstacles,
    }


def _cli_seconds(path: Path) -> tuple[float, int]:
    t0 = time.perf_counter()
    done = subprocess.run(
        [str(Path(sys.executable).with_name("planner")), "plan", str(path)], capture_output=True, text=True
    )
    return time.perf_counter() - t0, done.returncode


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None, help="folder for the scenes (default: a temporary one)")
    ap.add_argument("--profile", action="store_true", help="profile one load and plan of the largest scene")
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="geoplan-scale10k-"))
    out.mkdir(parents=True, exist_ok=True)
    print("| scene | obstacles | status | length | plan ms | load ms | `planner plan` s |")
    print("|---|---|---|---|---|---|---|")
    last = None
    for family in FAMILIES:
        for n in args.counts:
            path = out / f"scale2d-{family}-{n}.json"
            path.write_text(json.dumps(scene(family, n)))
            last = path
            plans, loads, clis = [], [], []
            for _ in range(max(1, args.repeat)):
                memo.clear()
                t0 = time.perf_counter()
                s = Scene.load(path)
                loads.append(time.perf_counter() - t0)
                result = plan(s)
                plans.append(result.time_s)
                seconds, code = _cli_seconds(path)
                clis.append(seconds)
            length = f"{result.length:.2f}" if result.ok else "-"
            print(
                f"| {path.stem} | {n} | {result.status.value} | {length} | "
                f"{1e3 * statistics.median(plans):.1f} | {1e3 * statistics.median(loads):.1f} | "
                f"{statistics.median(clis):.2f} (exit {code}) |"
            )
    if args.profile and last is not None:
        from pyinstrument import Profiler

        memo.clear()
        profiler = Profiler()
        profiler.start()
        plan(Scene.load(last))
        profiler.stop()
        print(profiler.output_text(unicode=False, show_all=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
