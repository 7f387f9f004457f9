"""The first plan in a fresh process against a warm one: does `time_ms` carry a first-call cost?

    python bench/first_call.py [--repeat 15] [--method subgoal] [SCENE ...]

For each scene (default: the paper's four, planner/data/fig*.json), --repeat
fresh Python processes each load the scene, import the method's module (as
`plan` does before its clock starts), then plan three times: the first plan,
a re-plan of the same Scene object, and a plan of a copy loaded afresh.
Prints the medians of the three `time_ms` and of the ratios first / same and
first / fresh, over the processes. The target is a ratio at most 1.5.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "planner" / "data"
TARGET = 1.5

CHILD = """
import json, sys
from planner.planning import METHODS, plan
from planner.scene import Scene
path, method = sys.argv[1], sys.argv[2]
scene = Scene.load(path)
METHODS[method].load()
first = plan(scene, method=method).time_s
same = plan(scene, method=method).time_s
fresh = plan(Scene.load(path), method=method).time_s
print(json.dumps([first, same, fresh]))
"""


def one_process(scene: Path, method: str) -> tuple[float, float, float]:
    """(first, same, fresh) planning times in seconds from one new interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(scene), method],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    first, same, fresh = json.loads(out.stdout.strip().splitlines()[-1])
    return first, same, fresh


def measure(scene: Path, method: str, repeat: int) -> dict:
    """Medians over `repeat` processes of the three times (ms) and of the two ratios."""
    runs = [one_process(scene, method) for _ in range(repeat)]
    med = lambda xs: statistics.median(xs)
    return {
        "scene": scene.stem,
        "first_ms": med([r[0] for r in runs]) * 1e3,
        "same_ms": med([r[1] for r in runs]) * 1e3,
        "fresh_ms": med([r[2] for r in runs]) * 1e3,
        "first/same": med([r[0] / r[1] for r in runs]),
        "first/fresh": med([r[0] / r[2] for r in runs]),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenes", nargs="*", type=Path, default=sorted(DATA.glob("fig*.json")))
    ap.add_argument("--repeat", type=int, default=15, help="fresh processes per scene")
    ap.add_argument("--method", default="subgoal")
    args = ap.parse_args(argv)
    print(
        f"{'scene':18} {'first ms':>9} {'same ms':>8} {'fresh ms':>9} {'first/same':>11} {'first/fresh':>12}"
    )
    worst = 0.0
    for scene in args.scenes:
        row = measure(scene, args.method, args.repeat)
        worst = max(worst, row["first/same"], row["first/fresh"])
        print(
            f"{row['scene']:18} {row['first_ms']:9.2f} {row['same_ms']:8.2f} {row['fresh_ms']:9.2f} "
            f"{row['first/same']:11.2f} {row['first/fresh']:12.2f}"
        )
    print(f"worst median ratio {worst:.2f} (target <= {TARGET})")
    return 0 if worst <= TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
