"""`planner bench`: the benchmark table, or with ``--paper`` docs/results.md (`planner.bench.results_doc`)."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from planner.bench.bench import DEFAULT_METHODS, default_scene_paths, expand_paths, format_table, run
from planner.bench.progress import Progress
from planner.bench.results_doc import write_results
from planner.bench.timing import SHARED_ENV
from planner.cli_help import HelpFormatter
from planner.errors import PlannerError
from planner.planning import methods

EXIT_CODES = """exit status:
  0    the table (or docs/results.md) was written
  2    usage error, an unknown method or an invalid scene (stderr names it)"""


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="planner bench",
        description="Benchmark planning methods on scenes: each scene planned with each method "
        "REPEAT times (cold: the scene loaded afresh, memoised geometry cleared), the methods in "
        "turn, the median time kept, every path checked by the collision world. Prints a Markdown "
        "table. With --paper, regenerates docs/results.md instead (about 2 minutes). On a "
        "terminal, progress is shown on stderr.",
        epilog=EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    ap.add_argument(
        "scenes",
        nargs="*",
        metavar="SCENE",
        help="scene files or folders (default: the shared scenes folder when present, else the bundled ones)",
    )
    ap.add_argument(
        "--shared",
        metavar="DIR",
        help=f"the shared benchmark folder (default: ${SHARED_ENV}, else ../shared beside the repository; "
        "skipped when absent)",
    )
    ap.add_argument(
        "--methods",
        nargs="+",
        default=list(DEFAULT_METHODS),
        metavar="METHOD",
        help=f"methods to compare: {', '.join(sorted(methods()))} (default {' '.join(DEFAULT_METHODS)})",
    )
    ap.add_argument(
        "--repeat", type=int, default=5, metavar="N", help="timed runs per scene and method (default 5)"
    )
    ap.add_argument(
        "--dim", type=int, choices=(2, 3), action="append", help="only scenes of this dimension (repeatable)"
    )
    ap.add_argument(
        "--out",
        metavar="PATH",
        help="also write the table to this file (with --paper: the folder, default the repository's docs/)",
    )
    ap.add_argument(
        "--paper",
        action="store_true",
        help="regenerate docs/results.md: the paper's four scenes with every method, "
        "its figures and the scaling study (planner/bench/results_doc.py)",
    )
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """`planner bench` / `python bench/run.py`."""
    args = build_parser().parse_args(argv)
    if args.shared:
        os.environ[SHARED_ENV] = args.shared
    unknown = [m for m in args.methods if m not in methods()]
    if unknown:
        print(
            f"planner bench: unknown method {unknown[0]!r}; known: {', '.join(sorted(methods()))}",
            file=sys.stderr,
        )
        return 2
    try:
        if args.paper:
            write_results(
                Path(args.out) if args.out else None,
                repeat=args.repeat,
                command="planner bench --paper" + (f" --repeat {args.repeat}" if args.repeat != 5 else ""),
            )
            return 0
        paths = expand_paths(args.scenes) if args.scenes else default_scene_paths()
        with Progress(title="planner bench") as progress:
            rows = run(paths, args.methods, args.repeat, dims=args.dim, progress=progress)
    except PlannerError as exc:
        print(f"planner bench: {exc}", file=sys.stderr)
        return 2
    table = format_table(rows)
    print(table)
    if args.out:
        Path(args.out).write_text(table + "\n")
    return 0
