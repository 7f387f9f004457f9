"""The integrator subcommands: `companion params`, `mission|fence|rally download|upload|clear`, `sim`.

Each is one `register_*` function that adds its parser to the subparsers and
sets `handler`, an async function taking the parsed args and returning the
exit status (listed in `companion.cli.main.REGISTRARS`).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import signal
import sys
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import TYPE_CHECKING, Any

from companion.cli.options import (
    EXIT_CODES,
    HelpFormatter,
    add_json,
    add_signing_key_file,
    add_vehicle_options,
    connect_config,
    connect_url,
    signing_config,
)
from companion.errors import CompanionError
from companion.geo.geodesy import GeoPoint
from companion.mavlink.connection import Connection, connect
from companion.mavlink.errors import LinkError
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionType
from companion.mavlink.params import Param
from companion.transfer.validate import validate_fence_upload, validate_items
from companion.transfer.vehicle_form import for_vehicle, from_vehicle, has_home_item
from companion.transfer.verified import upload_verified

if TYPE_CHECKING:
    from companion.files import plans

DEFAULT_LISTEN = "udpin:127.0.0.1:14550"

Handler = Callable[[argparse.Namespace], Coroutine[Any, Any, int]]  # what asyncio.run takes


class CliError(CompanionError):
    """A user-facing failure: printed as one line."""


async def open_connection(args: argparse.Namespace) -> Connection:
    return await connect(connect_url(args), connect_config(args))


def _print_json(doc: object) -> None:
    print(json.dumps(doc, indent=None, separators=(",", ": ")))


# ---------------------------------------------------------------- params


def register_params(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "params",
        help="read (or set) autopilot parameters",
        description="Print NAME VALUE lines for the named parameters, or all of them. With --set, "
        "write each NAME=VALUE first and print the value the autopilot echoes back.",
        epilog=EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help="parameters to read, e.g. FENCE_MARGIN ROLL_LIMIT_DEG (default: all; none with --set)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="write a parameter first (repeatable); the echoed value is printed",
    )
    add_json(
        p,
        'the parameters (an object: name -> {value, type, index}; --set echoes under "set")',
    )
    add_vehicle_options(p)
    p.set_defaults(handler=run_params)


def _fmt_value(value: int | float) -> str:
    return str(value) if isinstance(value, int) else f"{value:.7g}"


def _param_json(params: list[Param]) -> dict[str, dict[str, int | float]]:
    return {p.name: {"value": p.value, "type": p.param_type, "index": p.index} for p in params}


async def run_params(args: argparse.Namespace) -> int:
    sets = []
    for text in args.set:
        name, sep, value = text.partition("=")
        if not sep:
            raise CliError(f"--set {text!r}: expected NAME=VALUE")
        try:
            sets.append((name.strip(), float(value)))
        except ValueError:
            raise CliError(f"--set {text!r}: {value!r} is not a number") from None
    async with await open_connection(args) as vehicle:
        echoes = [await vehicle.params.set(name, value) for name, value in sets]
        params: list[Param] = []
        if args.names:
            params = [await vehicle.params.get(n) for n in args.names]
        elif not sets:
            params = list((await vehicle.params.get_all()).values())
    if args.json:
        doc: dict[str, object] = {"set": _param_json(echoes)} if sets else {}
        if params or not sets:
            doc["params"] = _param_json(params)
        _print_json(doc)
        return 0
    for param in [*echoes, *params]:
        print(f"{param.name} {_fmt_value(param.value)}")
    return 0


# ---------------------------------------------------------------- mission, fence, rally

_KINDS = {"mission": MissionType.MISSION, "fence": MissionType.FENCE, "rally": MissionType.RALLY}


def register_plan_commands(sub: argparse._SubParsersAction) -> None:
    for kind in _KINDS:
        files = {"mission": ".plan or .waypoints", "fence": ".plan, .waypoints or 'lat lon' fence file"}.get(
            kind, ".plan, .waypoints or MAVProxy RALLY file"
        )
        p = sub.add_parser(
            kind,
            help=f"download, upload or clear the vehicle's {kind}",
            description=f"Move the vehicle's {kind} to or from a QGroundControl .plan file or a QGC WPL "
            f"110 .waypoints file (upload reads every format `companion check` reads: {files})"
            + ". Every item is checked before the first byte is sent"
            + (" (a fence with the service's rules too)" if kind == "fence" else "")
            + f"; the vehicle's {kind} is backed up to geoplan-backups/, the upload is read back "
            f"and compared, and on failure the previous {kind} is restored.",
            epilog=EXIT_CODES,
            formatter_class=HelpFormatter,
        )
        p.add_argument(
            "action",
            choices=("download", "upload", "clear"),
            help=f"download: the vehicle's {kind} into FILE (or printed); upload: FILE onto the "
            f"vehicle, verified; clear: remove the vehicle's {kind}",
        )
        p.add_argument(
            "file",
            nargs="?",
            type=Path,
            metavar="FILE",
            help=f"plan file ({files}); upload needs it, download without it prints the items",
        )
        add_json(p, "the items downloaded (or what was saved, uploaded or cleared)")
        add_vehicle_options(p)
        p.set_defaults(handler=run_plan_command, kind=kind)


def _items_of(plan: plans.Plan, kind: str) -> list[MissionItem]:
    return {"mission": plan.mission, "fence": plan.fence, "rally": plan.rally}[kind]


def _item_json(it: MissionItem) -> dict[str, object]:
    return {
        "seq": it.seq,
        "command": it.command,
        "frame": it.frame,
        "params": list(it.params),
        "lat_deg": it.lat_deg,
        "lon_deg": it.lon_deg,
        "alt_m": it.alt_m,
        "current": it.current,
        "autocontinue": it.autocontinue,
    }


def _print_items(items: list[MissionItem]) -> None:
    for it in items:
        params = " ".join(f"{p:g}" for p in it.params)
        print(
            f"{it.seq:4d} cmd={it.command:<5d} frame={it.frame:<2d} {it.lat_deg:.7f} {it.lon_deg:.7f} "
            f"{it.alt_m:.2f}  params=[{params}]"
        )


async def _home_of(vehicle: Connection, items: list[MissionItem]) -> GeoPoint:
    """Home for a plan file's seq 0 when the vehicle stores none (PX4): HOME_POSITION, else the first
    position item, else 0, 0, 0 (the file still loads; a ground station shows home there)."""
    try:
        h = await vehicle.telemetry.home(timeout_s=3.0)
        return GeoPoint(h.lat_deg, h.lon_deg, h.alt_msl_m)
    except LinkError:
        first = next((it for it in items if it.is_position and (it.lat_deg or it.lon_deg)), None)
        return GeoPoint(first.lat_deg, first.lon_deg, 0.0) if first else GeoPoint(0.0, 0.0, 0.0)


async def run_plan_command(args: argparse.Namespace) -> int:
    from companion.files import plans  # the plan file formats, loaded only when a file is used

    kind, mission_type = args.kind, _KINDS[args.kind]
    if args.action == "upload":
        if args.file is None:
            raise CliError(f"{kind} upload needs a FILE")
        plan = plans.load_plan(args.file)
        for note in plans.upload_notes(plan, kind):
            print(f"companion {kind} upload: note: {args.file}: {note}", file=sys.stderr)
        items = _items_of(plan, kind)
        if not items:
            raise CliError(f"{args.file}: has no {kind} items")
        validate_items(items, mission_type)  # before connecting: a broken rule sends nothing
        if kind == "fence":
            validate_fence_upload(items)  # the service's fence rules, and no repeated or collinear vertex
    async with await open_connection(args) as vehicle:
        if kind == "mission" and args.action == "upload":
            items = for_vehicle(items, vehicle.autopilot)  # PX4: no home item, DO_JUMPs one lower
        if args.action == "download":
            items = await vehicle.mission.download(mission_type)
            if kind == "mission" and not has_home_item(vehicle.autopilot):
                items = from_vehicle(items, vehicle.autopilot, await _home_of(vehicle, items))
            if args.file is None:
                if args.json:
                    _print_json({"kind": kind, "items": [_item_json(it) for it in items]})
                else:
                    _print_items(items)
            else:
                plan = plans.Plan(
                    mission=items if kind == "mission" else [],
                    fence=items if kind == "fence" else [],
                    rally=items if kind == "rally" else [],
                    firmware_type=vehicle.autopilot.autopilot,
                    vehicle_type=vehicle.autopilot.vehicle_type,
                )
                plans.save_plan(plan, args.file)
                print(f"{kind}: {len(items)} items saved to {args.file}", file=sys.stderr)
                if args.json:
                    _print_json({"kind": kind, "count": len(items), "file": str(args.file)})
        elif args.action == "upload":  # in-place writes: validate, back up, verify, restore
            result = await upload_verified(
                vehicle.mission,
                items,
                mission_type=mission_type,
                backup_dir="geoplan-backups",
                validate=validate_fence_upload if kind == "fence" else None,
            )
            if not result.ok:
                raise CliError(
                    f"{kind}: {result.status.value}: {result.detail} (backup {result.backup_path})"
                )
            print(
                f"{kind}: {len(result.stored)} items uploaded and verified (previous {kind} backed up to "
                f"{result.backup_path})",
                file=sys.stderr,
            )
            if args.json:
                backup = str(result.backup_path) if result.backup_path is not None else None
                _print_json({"kind": kind, "count": len(result.stored), "backup": backup})
        else:
            await vehicle.mission.clear(mission_type)
            print(f"{kind}: cleared", file=sys.stderr)
            if args.json:
                _print_json({"kind": kind, "cleared": True})
    return 0


# ---------------------------------------------------------------- sim


def register_sim(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim",
        help="run the simulated ArduPilot vehicle",
        description="A MAVLink endpoint with ArduPilot's identity: parameters, mission, fence and "
        "rally storage, telemetry. Runs until interrupted (SIGINT or SIGTERM: exit 0).",
        epilog=EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--profile",
        choices=("plane", "plane-legacy", "copter"),
        default="plane",
        help="airframe: its parameter names, defaults and flight limits (default plane)",
    )
    p.add_argument(
        "--identity",
        choices=("ardupilot", "px4"),
        default="ardupilot",
        help="autopilot identity (px4: byte-wise parameter encoding)",
    )
    p.add_argument(
        "--listen",
        metavar="URL",
        default=DEFAULT_LISTEN,
        help=f"endpoint: udpin:, udpout:, tcpin: HOST:PORT (default {DEFAULT_LISTEN})",
    )
    p.add_argument("--mission", type=Path, metavar="FILE", help="preload a mission (.plan or .waypoints)")
    p.add_argument("--fence", type=Path, metavar="FILE", help="preload fence (and rally) from a .plan")
    p.add_argument("--home", metavar="LAT,LON,ALT", help="home position (default ArduPilot SITL's CMAC)")
    p.add_argument("--loss", type=float, default=0.0, metavar="P", help="packet loss each way, 0..1")
    add_signing_key_file(
        p, help="require MAVLink 2 signing with the key in FILE (64 hex digits or a passphrase)"
    )
    p.add_argument("--fly", action="store_true", help="fly the stored mission in AUTO once it is uploaded")
    p.set_defaults(handler=run_sim)


async def run_sim(args: argparse.Namespace) -> int:
    from companion.files import plans
    from companion.geo.geodesy import GeoPoint
    from companion.sim import Faults, SimConfig, SimVehicle

    config = SimConfig(
        profile=args.profile,
        identity=args.identity,
        signing_key=signing.key if (signing := signing_config(args)) is not None else None,
    )
    if args.home:
        try:
            lat, lon, alt = (float(x) for x in args.home.split(","))
        except ValueError:
            raise CliError(f"--home {args.home!r}: expected LAT,LON,ALT") from None
        config.home = GeoPoint(lat, lon, alt)
    if not 0.0 <= args.loss < 1.0:
        raise CliError("--loss must be in [0, 1)")
    sim = SimVehicle(config, Faults(drop_in=args.loss, drop_out=args.loss))
    if args.mission:
        mission = plans.load_plan(args.mission).mission
        sim.set_plan(MissionType.MISSION, mission)
    if args.fence:
        plan = plans.load_plan(args.fence)
        sim.set_plan(MissionType.FENCE, plan.fence)
        sim.set_plan(MissionType.RALLY, plan.rally)
    await sim.start(args.listen)
    print(
        f"sim: {args.profile} ({args.identity}) on {args.listen}; mission {len(sim.mission)} items, "
        f"fence {len(sim.fence)}, rally {len(sim.rally)}; Ctrl-C to stop",
        file=sys.stderr,
        flush=True,
    )
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        if args.fly:
            await sim.fly_mission(time_scale=1.0)
            print(f"sim: mission flown, {len(sim.track)} track points", file=sys.stderr)
        await stop.wait()
    finally:
        await sim.stop()
    return 0
