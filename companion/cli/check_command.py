"""`companion check FILE`: read a mission, fence or rally file offline and apply every rule an upload applies.

No vehicle is needed. The file is read by the reader the uploads use
(`companion.files.plans.load_plan`: every format and dialect it knows), its
notes are printed on stderr, what it holds is printed on stdout (with
`--json` in the shape `mission download --json` prints items), and then the
rules `companion mission|fence|rally upload` checks before sending a byte
are applied: the item rules (`validate_items`) to the mission, fence and
rally, and the fence rules (`validate_fence_upload`: the service's
`validate_fence` and no repeated or collinear vertex). The first rule broken
is one line on stderr naming the file, the item and the rule (exit 1).

Items the autopilot the file names would not store (an ArduPilot plane does
not store a copter-only command, PX4 refuses commands it does not support)
are named as warnings: the vehicle is not known offline, so they do not
change the exit status.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.cli.commands import _item_json, _print_items, _print_json
from companion.cli.options import HelpFormatter, add_json
from companion.errors import InputError
from companion.mavlink.command_ids import (
    CMD_CIRCLE_EXCL,
    CMD_CIRCLE_INCL,
    CMD_FENCE_RETURN,
    CMD_POLY_EXCL,
    CMD_POLY_INCL,
)
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem

if TYPE_CHECKING:
    from companion.files.plans import Plan

CHECK_EXIT_CODES = """exit status:
  0    readable: the file holds a mission, fence or rally every upload rule accepts
  1    a rule broken: the file cannot be read (a format rule), or an item breaks an
       upload rule; one line on stderr names the file, the line or item, and the rule
  2    usage error (unknown option, missing argument)
  130  interrupted (Ctrl-C)"""

FORMATS = (
    "QGroundControl .plan (simple items, survey and corridor scan items with their stored items, "
    "geoFence and rallyPoints versions 1 and 2), QGC WPL 110 .waypoints/.txt (Mission Planner, MAVProxy, "
    "ArduPilot; rows with fence or rally commands are the fence or rally), the classic 'lat lon' fence "
    "file and MAVProxy's 'RALLY' file"
)


def register_check(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check",
        help="read a mission, fence or rally file and apply the upload rules, offline",
        description="Read FILE as `mission|fence|rally upload` would, without a vehicle, and apply "
        "every rule an upload applies before sending anything (the item rules, and the fence rules "
        "of the service). Prints what the file holds (mission items, fence zones, rally points) on "
        "stdout, what the reader did (a survey expanded, a dialect recognised) as notes on stderr, "
        "and the first rule broken as one line on stderr. Items the autopilot named by the file "
        f"would not store are warnings. Formats: {FORMATS}.",
        epilog=CHECK_EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    p.add_argument("file", type=Path, metavar="FILE", help="the file to check (.plan, .waypoints, .txt)")
    add_json(
        p,
        'what the file holds ({"mission": {"items": [...]}, "fence": {...}, "rally": {...}}, each item '
        "as `companion mission download --json` prints it, the mission home first)",
    )
    p.set_defaults(handler=run_check)


async def run_check(args: argparse.Namespace) -> int:
    from companion.files.plans import load_plan  # the plan file formats, loaded only when used

    plan = load_plan(args.file)
    for note in plan.notes:
        print(f"companion check: note: {args.file}: {note}", file=sys.stderr)
    if args.json:
        _print_json({kind: {"items": [_item_json(it) for it in items]} for kind, items in _parts(plan)})
    else:
        _print_summary(plan, args.file)
    for warning in not_stored(plan):
        print(f"companion check: warning: {args.file}: {warning}", file=sys.stderr)
    try:
        apply_upload_rules(plan)
    except InputError as exc:
        raise InputError(f"{args.file}: {exc}") from None
    return 0


def _parts(plan: Plan) -> list[tuple[str, list[MissionItem]]]:
    return [("mission", plan.mission), ("fence", plan.fence), ("rally", plan.rally)]


def apply_upload_rules(plan: Plan) -> None:
    """What `mission|fence|rally upload` checks before connecting (raises `InputError` naming the item)."""
    from companion.transfer.validate import validate_fence_upload, validate_items

    validate_items(plan.mission, MISSION)
    validate_items(plan.fence, FENCE)
    if plan.fence:
        validate_fence_upload(plan.fence)
    validate_items(plan.rally, RALLY)


# ---------------------------------------------------------------- what the file holds


def command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    if entry is None or command == mavlink.MAV_CMD_ENUM_END:
        return str(command)
    return entry.name.removeprefix("MAV_CMD_").removeprefix("NAV_")


def fence_zones(fence: list[MissionItem]) -> list[str]:
    """One phrase per zone, read by the vertex counts the items declare (a bad run is shown as written;
    the fence rules name it afterwards)."""
    out: list[str] = []
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (CMD_POLY_INCL, CMD_POLY_EXCL):
            n = int(it.params[0]) if it.params[0] == it.params[0] and it.params[0] >= 1 else 1
            run = [v for v in fence[i : i + n] if v.command == it.command]
            kind = "inclusion" if it.command == CMD_POLY_INCL else "exclusion"
            out.append(f"{kind} polygon of {len(run)} vertices (seq {run[0].seq}-{run[-1].seq})")
            i += len(run)
            continue
        if it.command == CMD_FENCE_RETURN:
            out.append(f"return point (seq {it.seq})")
        elif it.command in (CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL):
            kind = "inclusion" if it.command == CMD_CIRCLE_INCL else "exclusion"
            out.append(f"{kind} circle r={it.params[0]:g} m (seq {it.seq})")
        else:
            out.append(f"{command_name(it.command)} (seq {it.seq}, not a fence command)")
        i += 1
    return out


def _print_summary(plan: Plan, path: Path) -> None:
    named = ""
    if plan.file_format.startswith("QGroundControl"):
        autopilot = mavlink.enums["MAV_AUTOPILOT"].get(plan.firmware_type)
        vehicle = mavlink.enums["MAV_TYPE"].get(plan.vehicle_type)
        named = "; firmware " + (autopilot.name.removeprefix("MAV_AUTOPILOT_").lower() if autopilot else "?")
        named += ", vehicle " + (vehicle.name.removeprefix("MAV_TYPE_").lower() if vehicle else "?")
    print(f"{path}: {plan.file_format or 'plan'}{named}")
    if plan.home is not None:
        print(f"home: {plan.home.lat_deg:.7f} {plan.home.lon_deg:.7f} {plan.home.alt_m:.2f} m AMSL")
    elif plan.mission:
        print("home: none in the file (seq 0 is a placeholder)")
    if plan.mission:
        counts = Counter(command_name(it.command) for it in plan.mission[1:])
        listed = ", ".join(f"{n} {name}" for name, n in counts.most_common())
        print(
            f"mission: {len(plan.mission)} items (seq 0 home, then {len(plan.mission) - 1}: {listed or 'none'})"
        )
        _print_items(plan.mission)
    else:
        print("mission: none")
    zones = fence_zones(plan.fence)
    if plan.fence:
        print(f"fence: {len(plan.fence)} items: " + "; ".join(zones))
        _print_items(plan.fence)
    else:
        print("fence: none")
    print(f"rally: {len(plan.rally)} points" if plan.rally else "rally: none")
    _print_items(plan.rally)


# ---------------------------------------------------------------- what the vehicle would not store


def not_stored(plan: Plan) -> list[str]:
    """The items the autopilot the plan names would refuse (ArduPilot when it names none).

    For PX4, every item PX4's mission protocol refuses (what `upload_verified` checks before sending to
    a PX4). For ArduPilot, a DO_JUMP to an item the mission does not have: which commands an ArduPilot
    stores depends on its vehicle and version, which a file does not tell.
    """
    from companion.mavlink.heartbeat import Autopilot
    from companion.transfer.stored_form import rules_for, supported
    from companion.transfer.vehicle_form import for_vehicle

    if plan.firmware_type not in (mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA):
        return []
    ap = Autopilot(1, 1, plan.firmware_type, plan.vehicle_type)
    px4 = plan.firmware_type == mavlink.MAV_AUTOPILOT_PX4
    out: list[str] = []
    for kind, items, mtype in (
        ("mission", plan.mission, MISSION),
        ("fence", plan.fence, FENCE),
        ("rally", plan.rally, RALLY),
    ):
        if not items or not (px4 or mtype == MISSION):
            continue
        try:
            stored = for_vehicle(items, ap) if mtype == MISSION else list(items)
        except InputError as exc:
            out.append(f"{exc}; the vehicle would refuse the upload")
            continue
        shift = len(items) - len(stored)  # PX4 keeps no home item
        rules = rules_for(ap, mtype)
        for k, it in enumerate(stored):
            if not px4 and it.command != mavlink.MAV_CMD_DO_JUMP:
                continue
            why = supported(it, rules, len(stored))
            if why is not None:
                index = k + shift
                out.append(
                    f"{kind} item {index} (seq {items[index].seq}): {why}; the vehicle would refuse the upload"
                )
    return out
