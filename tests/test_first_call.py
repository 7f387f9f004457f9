"""The first plan in a process imports nothing: module loading stays out of `time_ms`."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import sys
from planner.scene import Scene
from planner.planning import METHODS
from planner import plan
scene = Scene.load('planner/data/{name}')
METHODS['subgoal'].load()
before = set(sys.modules)
assert plan(scene).ok
print(sorted(set(sys.modules) - before))
"""


def test_the_first_plan_imports_no_module():
    for name in ("fig8-circles.json", "fig10-cuboids.json"):
        out = subprocess.run(
            [sys.executable, "-c", SCRIPT.format(name=name)], capture_output=True, text=True, check=True
        )
        assert out.stdout.strip() == "[]", (name, out.stdout)
