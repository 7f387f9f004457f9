"""10,000 obstacles in 2D: planning time and the whole `planner plan` process, against 1,000.

    python bench/scale10k.py [--counts 3000 10000] [--repeat 3] [--out DIR] [--profile]

The 1,000-obstacle scenes are the shared ``scale2d-{disjoint,overlap}-1000``; the larger ones
continue those families (`planner.bench.large`: the same obstacles at the same density in a square
growing with sqrt(N), fixed seeds), written to --out (a temporary folder by default).

Prints per scene: the median over --repeat of the planning time (`PlanResult.time_s`, cold as
`planner bench` times it: scene loaded afresh, memoised geometry cleared), of `Scene.load`, and of
the whole ``planner plan SCENE`` process (wall clock, start-up included); the status and length.
``--profile`` prints pyinstrument's profile of one load and plan of the largest scene.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner import memo, plan  # noqa: E402
from planner.bench.large import cli_seconds, large_families  # noqa: E402
from planner.scene import Scene  # noqa: E402

SHARED = ROOT.parent / "shared" / "scenes"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[10000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None, help="folder for the scenes (default: a temporary one)")
    ap.add_argument("--profile", action="store_true", help="profile one load and plan of the largest scene")
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="geoplan-scale10k-"))
    base = {f"scale2d-{k}": [(1000, SHARED / f"scale2d-{k}-1000.json")] for k in ("disjoint", "overlap")}
    large = large_families(base, out, tuple(args.counts))
    print("| scene | obstacles | status | length | plan ms | load ms | `planner plan` s |")
    print("|---|---|---|---|---|---|---|")
    last = None
    for family, members in base.items():
        for n, path in members + large.get(family, []):
            last = path
            plans, loads = [], []
            for _ in range(max(1, args.repeat)):
                memo.clear()
                t0 = time.perf_counter()
                scene = Scene.load(path)
                loads.append(time.perf_counter() - t0)
                result = plan(scene)
                plans.append(result.time_s)
            seconds, code = cli_seconds(path, args.repeat)
            length = f"{result.length:.2f}" if result.ok else "-"
            print(
                f"| {path.stem} | {n} | {result.status.value} | {length} | "
                f"{1e3 * statistics.median(plans):.1f} | {1e3 * statistics.median(loads):.1f} | "
                f"{seconds:.2f} (exit {code}) |"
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
