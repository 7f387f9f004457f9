"""Flyable path hygiene, the long randomised run: fresh random cases each run (tests/test_hygiene.py is the fixed-seed CI run).

    python bench/hygiene.py [--cases 2000] [--scenes 300] [--seed N]

Two parts:

- corners: random polylines of 3 to 6 points in a 60 m cube with random turning radii
  (R1 0.5..3 m, R2 0.3..2 m) through `make_flyable`; the flown samples (`waypoints`) and the
  autopilot waypoints (`sparse`) are checked.
- plans: random 2D and 3D scenes of circles and rotated rectangles, spheres and boxes with a clearance and turning
  radii, through `plan`; the JSON `path` and `waypoints` are checked.

The rules (docs/how-it-works.md, "Path hygiene"; shared/scene-format.md): every coordinate
finite, no two consecutive points closer than MIN_SEGMENT_M, so every segment has a heading, and
the flown samples turn by at most 10 degrees from one segment to the next. Prints the counts of
cases checked and of each broken rule, the shortest segment and the largest turn seen; exits 1
when a rule was broken.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import plan  # noqa: E402
from planner.collision import CollisionWorld  # noqa: E402
from planner.corners import TurnFailure, make_flyable  # noqa: E402
from planner.corners.flyable import MIN_SEGMENT_M  # noqa: E402
from planner.scene import Scene, SceneError  # noqa: E402

SAMPLE_MAX_TURN_DEG = 10.0  # shared/scene-format.md: consecutive segments of the flyable path


class Tally:
    """Broken rules by name, with the extremes seen."""

    def __init__(self) -> None:
        self.broken: Counter = Counter()
        self.checked: Counter = Counter()
        self.shortest = np.inf
        self.sharpest_deg = 0.0
        self.examples: dict[str, str] = {}

    def check(self, what: str, points, case: str, max_turn_deg: float | None = None) -> None:
        self.checked[what] += 1
        pts = np.asarray(points, float)
        if not np.isfinite(pts).all():
            self._broke(f"{what}: non-finite point", case)
            return
        if len(pts) < 2:
            return
        seg = np.diff(pts, axis=0)
        length = np.linalg.norm(seg, axis=1)
        self.shortest = min(self.shortest, float(length.min()))
        if length.min() < MIN_SEGMENT_M * (1 - 1e-9):
            self._broke(f"{what}: segment shorter than {MIN_SEGMENT_M} m", case)
            return
        if max_turn_deg is None or len(pts) < 3:
            return
        heading = seg / length[:, None]
        turn = np.degrees(np.arccos(np.clip((heading[:-1] * heading[1:]).sum(axis=1), -1.0, 1.0)))
        self.sharpest_deg = max(self.sharpest_deg, float(turn.max()))
        if turn.max() > max_turn_deg:
            self._broke(f"{what}: a turn above {max_turn_deg:g} degrees", case)

    def _broke(self, rule: str, case: str) -> None:
        self.broken[rule] += 1
        self.examples.setdefault(rule, case)


def corner_cases(rng: np.random.Generator, n: int, tally: Tally) -> int:
    """Random polylines through make_flyable; returns how many gave a flyable path."""
    world = CollisionWorld([], 0.0, 3)
    flown = 0
    for i in range(n):
        poly = rng.uniform([0, 0, 0], [60, 60, 8], size=(int(rng.integers(3, 7)), 3))
        keep = [0] + [k for k in range(1, len(poly)) if np.linalg.norm(poly[k, :2] - poly[k - 1, :2]) > 1.0]
        poly = poly[keep]
        r1, r2 = float(rng.uniform(0.5, 3.0)), float(rng.uniform(0.3, 2.0))
        if len(poly) < 2:
            continue
        fp = make_flyable(poly, world, r1, r2)
        if isinstance(fp, TurnFailure):
            continue
        flown += 1
        case = f"corner case {i}: r1 {r1:.3f}, r2 {r2:.3f}, points {poly.round(3).tolist()}"
        tally.check("corners samples", fp.waypoints, case, SAMPLE_MAX_TURN_DEG)
        tally.check("corners sparse", fp.sparse, case)
    return flown


def random_scene(rng: np.random.Generator, dim: int) -> dict:
    size = 60.0
    obstacles = []
    for _ in range(int(rng.integers(3, 16))):
        c = rng.uniform(8, size - 8, size=dim)
        if dim == 3:
            c[2] = rng.uniform(2, 18)
        if rng.random() < 0.5:
            kind = "circle" if dim == 2 else "sphere"
            obstacles.append({"type": kind, "center": c.tolist(), "radius": float(rng.uniform(1, 6))})
        elif dim == 2:
            size_xy = rng.uniform(2, 10, 2).tolist()
            yaw = float(rng.uniform(0, 90))
            obstacles.append({"type": "rectangle", "center": c.tolist(), "size": size_xy, "yaw": yaw})
        else:
            obstacles.append(
                {"type": "box", "center": c.tolist(), "size": rng.uniform(2, 10, size=3).tolist()}
            )
    hi = [size] * dim if dim == 2 else [size, size, 20.0]
    start = [1.0, float(rng.uniform(1, size - 1))] + ([float(rng.uniform(1, 19))] if dim == 3 else [])
    goal = [size - 1.0, float(rng.uniform(1, size - 1))] + ([float(rng.uniform(1, 19))] if dim == 3 else [])
    vehicle = {"clearance": float(rng.uniform(0, 0.5)), "r1": float(rng.uniform(0.3, 3.0))}
    if dim == 3:
        vehicle["r2"] = float(rng.uniform(0.3, 2.0))
    return {
        "format": 1,
        "dim": dim,
        "bounds": {"min": [0.0] * dim, "max": hi},
        "start": start,
        "goal": goal,
        "vehicle": vehicle,
        "obstacles": obstacles,
    }


def plan_cases(rng: np.random.Generator, n: int, tally: Tally) -> Counter:
    """Random scenes through plan(); the JSON path and waypoints checked. Returns the statuses."""
    statuses: Counter = Counter()
    for i in range(n):
        data = random_scene(rng, 2 if i % 2 == 0 else 3)
        try:
            scene = Scene.from_dict(data)
        except SceneError:  # a drawn scene the format refuses: not a hygiene case
            statuses["refused scene"] += 1
            continue
        out = plan(scene).to_json()
        statuses[out["status"]] += 1
        if out["status"] != "ok":
            continue
        case = f"scene {i} ({data['dim']}D): {data}"
        tally.check(f"plans {data['dim']}D path", out["path"], case, SAMPLE_MAX_TURN_DEG)
        if "waypoints" in out:
            tally.check(f"plans {data['dim']}D waypoints", out["waypoints"], case)
    return statuses


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=2000, help="random polylines through make_flyable")
    ap.add_argument("--scenes", type=int, default=300, help="random scenes through plan (2D and 3D in turn)")
    ap.add_argument("--seed", type=int, default=None, help="fix the draw (default: fresh each run)")
    args = ap.parse_args(argv)
    seed = args.seed if args.seed is not None else int(np.random.SeedSequence().entropy % 2**32)
    rng = np.random.default_rng(seed)
    tally = Tally()
    t0 = time.perf_counter()
    flown = corner_cases(rng, args.cases, tally)
    statuses = plan_cases(rng, args.scenes, tally)
    print(f"seed {seed}: {args.cases} polylines ({flown} flyable), {args.scenes} scenes {dict(statuses)}")
    print(f"  checked: {dict(tally.checked)}")
    print(
        f"  shortest segment {tally.shortest * 1e3:.3f} mm (rule {MIN_SEGMENT_M * 1e3:g} mm), "
        f"largest sample turn {tally.sharpest_deg:.2f} degrees (rule {SAMPLE_MAX_TURN_DEG:g})"
    )
    print(f"  broken: {dict(tally.broken) or 'none'}; {time.perf_counter() - t0:.0f} s")
    for rule, case in tally.examples.items():
        print(f"  first case of {rule!r}: {case}")
    return 1 if tally.broken else 0


if __name__ == "__main__":
    raise SystemExit(main())
