"""Random pockets, the long run: the planner against the shapely oracle of tests/pocket_oracle.py.

    python bench/pockets.py [--scenes 500] [--seed 0] [--dim 2|3]

In 2D (the default), prints the counts (false unreachable, missed enclosures, other statuses) for the
plain search (no competitor), the default (the search, and the visibility graph as a competitor when
its path is not proved within 1 %), and the complete fallback alone (the search starved of
expansions); the distribution of the path length over the oracle's shortest length; the plan times,
and the default's time over the plain search's on the same scenes in the same run.

With ``--dim 3`` the same pockets are lifted to full-height walls and cylinders
(tests/pocket_oracle3d.py) and measured the same way, the length over the oracle's 3D lower bound
sqrt(L^2 + dz^2) (the competitor there is the visibility graph of the ground track, lifted). The CI
runs are tests/test_pockets.py.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import plan  # noqa: E402
from planner.pipeline import COMPETE_DETOUR  # noqa: E402
from planner.scene import Scene  # noqa: E402
from tests.pocket_oracle import connected, pocket_scene, shortest_length  # noqa: E402
from tests.pocket_oracle3d import lower_bound3d, pocket_scene3d  # noqa: E402

RUNS = {
    2: {"search": {"compete": False}, "default": {}, "fallback": {"max_expansions": 2}},
    3: {"search": {"compete": False}, "default": {}, "fallback": {"max_expansions": 2}},
}


def _scene(seed: int, dim: int) -> tuple[dict, float]:
    """(the scene's dict, the oracle's shortest length in 2D or lower bound in 3D; inf when separated)."""
    if dim == 2:
        data, _ = pocket_scene(seed)
        return data, shortest_length(data) if connected(data) else math.inf
    data, foot, _ = pocket_scene3d(seed)
    return data, lower_bound3d(data, foot)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0, help="first scene seed (scenes are seed, seed + 1, ...)")
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2, help="the pockets, or their 3D lifts")
    args = ap.parse_args(argv)
    runs = RUNS[args.dim]
    counts = {name: Counter() for name in runs}
    ratios: dict[str, list[float]] = {name: [] for name in runs}
    times: dict[str, list[float]] = {name: [] for name in runs}
    shapes: Counter = Counter()
    worst: dict[str, tuple[float, str]] = {name: (0.0, "") for name in runs}
    t_start = time.perf_counter()
    for seed in range(args.seed, args.seed + args.scenes):
        data, optimum = _scene(seed, args.dim)
        reachable = optimum < math.inf
        shapes[data["name"].split("-")[1]] += 1
        scene = Scene.from_dict(data)
        for name, options in runs.items():
            t0 = time.perf_counter()
            result = plan(scene, **options)
            times[name].append(time.perf_counter() - t0)
            status = result.status.value
            if reachable and status == "unreachable":
                counts[name]["false unreachable"] += 1
                print(f"false unreachable ({name}): {data['name']}: {result.reason}")
            elif not reachable and result.ok:
                counts[name]["missed enclosure"] += 1
            else:
                counts[name][f"{'open' if reachable else 'closed'} -> {status}"] += 1
                if reachable and not result.ok:
                    print(f"{status} ({name}): {data['name']} after {times[name][-1]:.2f} s: {result.reason}")
            if reachable and result.ok:
                ratio = result.length / optimum
                if name == "search" and ratio > 1.01:
                    detour = result.length / float(np.linalg.norm(scene.goal_point - scene.start_point))
                    counts[name][f"> 1.01 with a detour <= {COMPETE_DETOUR} (no competitor)"] += (
                        detour <= COMPETE_DETOUR
                    )
                ratios[name].append(ratio)
                worst[name] = max(worst[name], (ratio, data["name"]))
    wall = time.perf_counter() - t_start
    print(
        f"{args.scenes} {args.dim}D pocket scenes (seeds {args.seed}..{args.seed + args.scenes - 1}): "
        f"{dict(shapes)}; {wall:.0f} s, {wall / args.scenes:.2f} s a scene with the oracle"
    )
    over = "optimum" if args.dim == 2 else "lower bound"
    for name in runs:
        r = np.array(ratios[name])
        q = np.percentile(r, [50, 90, 99, 100]) if len(r) else [np.nan] * 4
        print(f"\n{name}: {dict(counts[name])}")
        print(
            f"  length / {over} over {len(r)} paths: median {q[0]:.4f}, p90 {q[1]:.4f}, p99 {q[2]:.4f}, "
            f"max {q[3]:.4f} ({worst[name][1]}); <= 1.01: {int((r <= 1.01).sum())}"
        )
        t = np.array(times[name]) * 1e3
        print(f"  plan time ms: median {np.median(t):.1f}, p90 {np.percentile(t, 90):.1f}, max {t.max():.1f}")
    if "search" in runs:
        plain, default = np.array(times["search"]), np.array(times["default"])
        each = default / plain
        print(
            f"\ndefault / plain search time: total {default.sum() / plain.sum():.3f}, per scene median "
            f"{np.median(each):.3f}, p90 {np.percentile(each, 90):.3f}, max {each.max():.3f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
