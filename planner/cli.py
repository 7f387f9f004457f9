"""`planner plan|plot|check|bench|demo`: the command line.

Exit codes (`EXIT_CODES`, in every command's --help): 0 ok (or a valid
scene), 1 a plan that is not ok (unreachable, invalid, ...), 2 a usage error,
an unknown method or an invalid scene (message on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from planner.cli_help import HelpFormatter, package_version
from planner.errors import PlannerError
from planner.planning import methods, plan
from planner.result import PlanResult
from planner.scene import Scene, SceneError

DATA = Path(__file__).resolve().parent / "data"


def _load(path: str) -> Scene:
    return Scene.load(path)


def _summary(name: str, result: PlanResult) -> str:
    if result.ok:
        return (
            f"{name}: {result.status.value}, {len(result.path)} waypoints, length {result.length:.3f}, "
            f"{result.time_s * 1e3:.2f} ms ({result.planner}, {result.stats.collision_checks} checks, "
            f"{result.stats.expansions} expansions)"
        )
    return f"{name}: {result.status.value} ({result.planner}): {result.reason}"


def _cmd_plan(args) -> int:
    scene = _load(args.scene)
    result = plan(scene, method=args.method)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(_summary(scene.name or Path(args.scene).stem, result))
        for p in result.path:
            print("  " + ", ".join(f"{x:.4f}" for x in p))
    return 0 if result.ok else 1


def _cmd_plot(args) -> int:
    from planner.viz.plot import plot_scene

    scene = _load(args.scene)
    result = plan(scene, method=args.method)
    out = plot_scene(scene, result, args.out)
    print(f"{_summary(scene.name or Path(args.scene).stem, result)} -> {out}")
    return 0 if result.ok else 1


def _cmd_check(args) -> int:
    scene = _load(args.scene)
    print(f"{args.scene}: valid {scene.dim}D scene, {len(scene.obstacles)} obstacles")
    return 0


def _cmd_demo(args) -> int:
    from planner.viz.plot import plot_scene

    out_dir = Path(args.out)
    code = 0
    for name in ("fig9-rectangles", "fig8-circles"):
        scene = Scene.load(DATA / f"{name}.json")
        result = plan(scene, method=args.method)
        png = plot_scene(scene, result, out_dir / f"{name}.png")
        print(f"{_summary(name, result)} -> {png}")
        code = max(code, 0 if result.ok else 1)
    return code


EXIT_CODES = """exit status:
  0    ok: a path was found (check: the scene is valid)
  1    no path: the plan is unreachable, invalid or failed (the status says which)
  2    usage error, an unknown method, or an invalid scene (stderr names the field)"""

SCENE_HELP = "scene file (JSON, format 1: bounds, start, goal, obstacles; see docs/scene-format.md)"


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="planner",
        description="Geometric sub-goal path planner: plans a collision-free path a vehicle with "
        "turning limits can fly, around convex obstacles in 2D and 3D. "
        "`planner COMMAND --help` for each command.",
        epilog=EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    ap.add_argument("--version", action="version", version=f"%(prog)s (geoplan) {package_version()}")
    sub = ap.add_subparsers(
        dest="command", metavar="COMMAND", required=True, help="what to do (each has its own --help)"
    )
    method_help = f"planning method: {', '.join(sorted(methods()))} (default subgoal)"

    def command(name: str, help: str, description: str) -> argparse.ArgumentParser:
        return sub.add_parser(
            name, help=help, description=description, epilog=EXIT_CODES, formatter_class=HelpFormatter
        )

    p = command(
        "plan",
        "plan a path and print it",
        "Plan a path through the scene and print a summary and its waypoints (or, with --json, "
        "the whole result: status, path, length, time, statistics).",
    )
    p.add_argument("scene", metavar="SCENE", help=SCENE_HELP)
    p.add_argument("--method", default="subgoal", help=method_help)
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_plan)

    p = command("plot", "plan and write a PNG", "Plan a path through the scene and draw both into a PNG.")
    p.add_argument("scene", metavar="SCENE", help=SCENE_HELP)
    p.add_argument("-o", "--out", required=True, metavar="PNG", help="the picture to write")
    p.add_argument("--method", default="subgoal", help=method_help)
    p.set_defaults(func=_cmd_plot)

    p = command("check", "validate a scene file", "Load the scene and apply every rule of the format.")
    p.add_argument("scene", metavar="SCENE", help=SCENE_HELP)
    p.set_defaults(func=_cmd_check)

    p = command(
        "demo",
        "plan the bundled fig9 and fig8 scenes and write PNGs",
        "Plan the paper's Fig. 9 (rectangles) and Fig. 8 (circles) scenes bundled with the "
        "package and write a picture of each into DIR.",
    )
    p.add_argument("--out", default="demo-out", metavar="DIR", help="output folder (default demo-out)")
    p.add_argument("--method", default="subgoal", help=method_help)
    p.set_defaults(func=_cmd_demo)

    sub.add_parser("bench", help="benchmark methods on scenes (see planner bench --help)", add_help=False)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "bench":
        from planner.bench.command import main as bench_main

        return bench_main(argv[1:])
    args = build_parser().parse_args(argv)
    if getattr(args, "method", None) is not None and args.method not in methods():
        print(
            f"planner: unknown method {args.method!r}; known: {', '.join(sorted(methods()))}", file=sys.stderr
        )
        return 2
    try:
        return args.func(args)
    except SceneError as exc:
        print(f"planner: invalid scene: {exc}", file=sys.stderr)
        return 2
    except PlannerError as exc:
        print(f"planner: {exc}", file=sys.stderr)
        return 2
    except (MemoryError, ValueError, OverflowError, FloatingPointError, RecursionError) as exc:
        # A valid scene a method cannot take (e.g. a grid baseline over bounds of +-1e9 m): the
        # plan failed, said in one line rather than a traceback.
        method = getattr(args, "method", None)
        who = f"method {method!r}" if method else "the command"
        print(f"planner: {who} failed on this scene: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
