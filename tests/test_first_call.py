"""The first plan in a process does nothing a later plan does not: no first-call cost in `time_ms`.

Timing is left to `bench/first_call.py`; these tests check the structure
that keeps the first plan warm: it imports no module, it calls no function
(of the planner, numpy or the import system) that a later plan of a freshly
loaded copy with every memo cleared does not call too, and loading the
planner leaves no memoised geometry behind (`planner.warmup`).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

SCENES = ("fig8-circles.json", "fig9-rectangles.json", "fig10-cuboids.json", "fig11-hybrid.json")

IMPORTS = """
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

CALLS = """
import cProfile, pstats
from planner import memo
from planner.planning import METHODS, plan
from planner.scene import Scene
path = 'planner/data/{name}'
scene = Scene.load(path)
METHODS['subgoal'].load()

def called(s):
    profile = cProfile.Profile()
    profile.enable()
    plan(s)
    profile.disable()
    return {{f"{{file}}:{{name}}" for file, _, name in pstats.Stats(profile).stats}}

first = called(scene)
memo.clear()
later = called(Scene.load(path))
watched = ("/planner/", "numpy", "importlib", "<frozen")
print(sorted(f for f in first - later if any(w in f for w in watched)))
"""

CACHES = """
from planner import memo
from planner.planning import METHODS
METHODS['subgoal'].load()
print(sum(cached.cache_info().currsize for cached in memo._CACHES))
"""


def _run(script: str) -> str:
    return subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    ).stdout.strip()


def test_the_first_plan_imports_no_module():
    for name in ("fig8-circles.json", "fig10-cuboids.json"):
        assert _run(IMPORTS.format(name=name)) == "[]", name


@pytest.mark.parametrize("name", SCENES)
def test_the_first_plan_calls_nothing_a_later_plan_does_not(name):
    assert _run(CALLS.format(name=name)) == "[]"


def test_loading_the_planner_leaves_no_memoised_geometry():
    assert _run(CACHES) == "0"
