"""`companion plan FILE --out OUT.plan`: plan a mission file round its fence, offline, no vehicle.

The same planner, corner rules and report as `companion plan-once`
(companion/planning/offline.py feeds the service's `plan_vehicle` from the
files); registered in companion/cli/main.py's REGISTRARS.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from companion.cli.options import HelpFormatter
from companion.errors import InputError

if TYPE_CHECKING:
    from companion.planning.offline import OfflineResult

PLAN_EXIT_CODES = """exit status:
  0    planned (or every leg already clear): OUT written
  1    refused, nothing written: one line on stderr says why (the file
       cannot be read or holds no fence or no mission, no home, a bad
       --home or parameter file, a waypoint inside a zone, a leg that
       cannot be routed, limits that cannot be derived)
  2    usage error (unknown option, missing argument)
  130  interrupted (Ctrl-C)"""


def register_offline_plan(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plan",
        help="plan a .plan / .waypoints file round its fence offline, no vehicle; write OUT",
        description="Read a mission file that holds a mission and a fence (a QGroundControl .plan, or "
        "a .waypoints), plan every leg round the fence exactly as `companion plan-once` does on the "
        "vehicle (the same limits, corner rules and report), and write the planned mission with the "
        "file's fence and rally points to OUT (.plan: QGroundControl opens it; .waypoints: the mission "
        "only). The vehicle's limits come from --params (a parameter file its ground station saved) "
        "or --profile; with neither, the file's vehicleType picks the profile (plane for a fixed wing "
        "or VTOL, else copter).",
        epilog=PLAN_EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    p.add_argument("file", type=Path, metavar="FILE", help="the mission file (.plan or .waypoints)")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="OUT",
        help="where to write the planned mission (.plan with fence and rally, or .waypoints)",
    )
    p.add_argument(
        "--home",
        metavar="LAT,LON,ALT",
        help="home position (degrees, degrees, metres above sea level); default: the file's "
        "plannedHomePosition or home row. A negative latitude needs the = form: --home=-35.36,149.17,584",
    )
    vehicle = p.add_mutually_exclusive_group()
    vehicle.add_argument(
        "--params",
        type=Path,
        metavar="FILE",
        help="the vehicle's parameters as Mission Planner (.param: NAME,VALUE), MAVProxy (.parm: NAME VALUE) "
        "or QGroundControl (.params) save them; its fence parameters (FENCE_MARGIN, altitude fence) apply",
    )
    vehicle.add_argument(
        "--profile",
        choices=("copter", "plane"),
        help="ArduCopter's or ArduPlane's defaults as the simulated vehicle has them (companion/sim/"
        "profiles.py; docs/offline-plan.md lists the limits they give); the fence is the file's alone",
    )
    p.add_argument(
        "--margin",
        type=float,
        metavar="M",
        help="least clearance from every zone, metres (default 5; a --params FENCE_MARGIN wins when larger)",
    )
    p.add_argument("--r1", type=float, metavar="M", help="fix the horizontal turning radius, metres")
    p.add_argument("--r2", type=float, metavar="M", help="fix the vertical turning radius, metres")
    p.add_argument(
        "--config",
        metavar="FILE",
        help="the service's TOML configuration ([planning] and [limits] apply; flags override it)",
    )
    p.add_argument(
        "--png", type=Path, metavar="OUT.png", help="also draw the fence, original and planned mission"
    )
    p.set_defaults(handler=run_offline_plan)


async def run_offline_plan(args: argparse.Namespace) -> int:
    from companion.files.param_file import load_params
    from companion.files.plans import PlanError, load_plan, save_plan
    from companion.planning import offline
    from companion.service.config import config_from_args

    config = config_from_args(args)
    name = args.file.name
    if args.out.resolve() == args.file.resolve():
        raise InputError(f"--out {args.out}: is the input file; write the planned mission to another file")
    try:
        plan = load_plan(args.file)
    except (PlanError, OSError) as exc:
        reason = _reason(exc)  # the reader may name the file itself
        raise InputError(reason if name in reason else f"{name}: {reason}") from None
    home = offline.parse_home(args.home) if args.home is not None else None
    if args.params is not None:
        vehicle = offline.from_params(load_params(args.params).params, plan, f"--params {args.params.name}")
    else:
        chosen = args.profile is not None
        vehicle = offline.from_profile(args.profile or offline.profile_for(plan), plan, chosen)
    try:
        result = offline.plan_offline(plan, vehicle, config, home)
    except offline.OfflineRefused as exc:
        raise InputError(f"{name}: {exc}") from None
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_plan(result.plan, args.out)
    for line in offline.describe(result):
        print(line, flush=True)
    kept = (
        "" if args.out.suffix.lower() == ".plan" else " (mission only: a .waypoints holds no fence or rally)"
    )
    print(f"written: {args.out}{kept}", flush=True)
    if args.png is not None:
        draw_png(result, args.png)
        print(f"picture: {args.png}", flush=True)
    return 0


def _reason(exc: Exception) -> str:
    if isinstance(exc, OSError):
        return f"cannot read: {exc.strerror or exc}"
    return str(exc)


def draw_png(result: OfflineResult, path: Path) -> None:
    """The fence, the original and the planned mission, as `companion demo` draws them (no flown track)."""
    import numpy as np

    from companion.mavlink.command_ids import CMD_RTL
    from companion.service.demo import draw
    from companion.sim.nav import mission_targets

    home = result.home
    original = [(0.0, 0.0, 0.0)] + [p for _, p in mission_targets(result.source, home)]
    planned = [(0.0, 0.0, 0.0)] + [p for _, p in mission_targets(result.plan.mission, home)]
    if any(it.command == CMD_RTL for it in result.source):  # the way home is part of the route drawn
        original.append((0.0, 0.0, original[-1][2]))
        planned.append((0.0, 0.0, planned[-1][2]))
    path.parent.mkdir(parents=True, exist_ok=True)
    draw(path, result.planned.world, original, planned, np.zeros((0, 3)), result.report.text, "")
