"""`planner bench`: the benchmark table, or with ``--paper`` docs/results.md (`planner.bench.results_doc`)."""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from pathlib import Path

from planner.bench.bench import DEFAULT_METHODS, default_scene_paths, expand_paths, format_table, run
from planner.bench.results_doc import write_results
from planner.bench.timing import SHARED_ENV


def main(argv: Sequence[str] | None = None) -> int:
    """`planner bench` / `python bench/run.py`."""
    ap = argparse.ArgumentParser(prog="planner bench", description="Benchmark planning methods on scenes.")
    ap.add_argument(
        "scenes",
        nargs="*",
        help="scene files or folders (default: the shared scenes folder when present, else the bundled ones)",
    )
    ap.add_argument(
        "--shared",
        metavar="DIR",
        help=f"the shared benchmark folder (default: ${SHARED_ENV}, else ../shared beside the repository; "
        "skipped when absent)",
    )
    ap.add_argument("--methods", nargs="+", default=list(DEFAULT_METHODS))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--dim", type=int, choices=(2, 3), action="append", help="only scenes of this dimension")
    ap.add_argument(
        "--out",
        help="also write the table to this file (with --paper: the folder, default the repository's docs/)",
    )
    ap.add_argument(
        "--paper",
        action="store_true",
        help="regenerate docs/results.md: the paper's four scenes with every method, "
        "its figures and the scaling study (planner/bench/results_doc.py)",
    )
    args = ap.parse_args(argv)
    if args.shared:
        os.environ[SHARED_ENV] = args.shared
    if args.paper:
        write_results(
            Path(args.out) if args.out else None,
            repeat=args.repeat,
            command="planner bench --paper" + (f" --repeat {args.repeat}" if args.repeat != 5 else ""),
        )
        return 0
    paths = expand_paths(args.scenes) if args.scenes else default_scene_paths()
    rows = run(paths, args.methods, args.repeat, dims=args.dim)
    table = format_table(rows)
    print(table)
    if args.out:
        Path(args.out).write_text(table + "\n")
    return 0
