"""Benchmark table for the planner: `python bench/run.py [SCENES or DIRS...] [--methods ...] [--repeat N]`.

A thin wrapper around `planner bench` (planner/bench/command.py).
"""

import sys

from planner.bench.command import main

if __name__ == "__main__":
    sys.exit(main())
