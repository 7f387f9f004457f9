"""Draw docs/img/scaling.png again, alone: from the scaling table of docs/results.md, or from a new measurement.

    python bench/scaling_plot.py [--results docs/results.md] [--out docs/img/scaling.png]
    python bench/scaling_plot.py --measure [--repeat 3] [--shared ../shared/scenes]

By default the plot is drawn from the table `planner bench --paper` wrote
(`planner.bench.scaling.parse_scaling`), so it shows the document's own
figures, 3,000 and 10,000 obstacles included, without rerunning the rest of
the document. With --measure the scaling families are timed afresh as
`planner bench --paper` times them (the shared scenes, the 2D families
continued by `planner.bench.large`), the plot is drawn from that, and the
table is printed to compare with the document's.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner.bench.large import large_families  # noqa: E402
from planner.bench.results_figures import scaling_figure  # noqa: E402
from planner.bench.scaling import (  # noqa: E402
    DEFAULT_METHODS,
    ScalingFit,
    family_paths,
    format_scaling,
    measure,
    parse_scaling,
)


def measured(shared: Path, repeat: int) -> list[ScalingFit]:
    """The scaling study as `planner bench --paper` runs it, and nothing else."""
    families = family_paths(shared)
    folder = Path(tempfile.mkdtemp(prefix="geoplan-large-"))
    try:
        for family, members in large_families(families, folder).items():
            families[family] = sorted(families[family] + members)
        return measure(families, DEFAULT_METHODS, repeat=repeat)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=ROOT / "docs" / "results.md")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "scaling.png")
    ap.add_argument("--measure", action="store_true", help="time the scaling families afresh")
    ap.add_argument("--repeat", type=int, default=3, help="with --measure: timed runs per scene and method")
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "scenes")
    args = ap.parse_args(argv)
    fits = measured(args.shared, args.repeat) if args.measure else parse_scaling(args.results.read_text())
    if not fits:
        print(f"no scaling table in {args.results}", file=sys.stderr)
        return 1
    if args.measure:
        print(format_scaling(fits))
    counts = sorted({p.obstacles for f in fits for p in f.points})
    print(f"{scaling_figure(fits, args.out)}: {len(fits)} series, n = {counts[0]} ... {counts[-1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
