"""Benchmark table for the planner: `python bench/run.py [SCENES or DIRS...] [--methods ...] [--repeat N]`.

A thin wrapper around `planner bench` (planner/bench.py).
"""

import sys

from planner.bench import main

if __name__ == "__main__":
    sys.exit(main())
