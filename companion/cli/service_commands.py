"""The service's subcommands: `companion run`, `companion plan-once`, `companion demo`.

Registered in companion/cli/main.py's REGISTRARS; each handler returns the exit status.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import signal
import sys
from pathlib import Path

from companion.service.config import add_config_arguments, config_from_args

LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def _logging(level: str) -> None:
    logging.basicConfig(level=getattr(logging, level), format=LOG_FORMAT, stream=sys.stderr, force=True)


def register_service_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="the onboard service: plan every new mission around the fence, forever",
        description="Connect to the autopilot, plan its mission around its fence, upload it "
        "verified (backing up the original), report by STATUSTEXT, then watch for a new "
        "mission or fence and replan. Reconnects on a lost link; stops on SIGINT/SIGTERM.",
    )
    add_config_arguments(p)
    p.set_defaults(handler=run_service)

    p = sub.add_parser(
        "plan-once",
        help="one pass of the service, then exit (0 uploaded, else the reason)",
        description="Read the vehicle, plan, upload verified and exit. Exit status: 0 uploaded "
        "(or nothing to change, or --dry-run), 1 link error, 2 refused (bad fence, "
        "mission or limits, unreachable leg), 3 upload failed and original restored, "
        "4 upload failed and the mission is unknown.",
    )
    add_config_arguments(p)
    p.add_argument("--dry-run", action="store_true", help="plan and write the .plan, upload nothing")
    p.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="write the planned mission (with the fence) to this .plan "
        "(default with --dry-run: ./geoplan-planned.plan)",
    )
    p.set_defaults(handler=run_plan_once)

    p = sub.add_parser(
        "demo",
        help="simulated vehicle + service + flight, picture and .plan into DIR",
        description="Start the simulated vehicle with the bundled fence and survey mission, run "
        "one pass of the service against it over loopback, fly the result in simulated "
        "time and write geoplan-demo.png and planned.plan into DIR.",
    )
    p.add_argument("--out", type=Path, default=Path("."), metavar="DIR", help="output folder (default: .)")
    p.add_argument(
        "--profile",
        choices=("copter", "plane", "plane-legacy"),
        default="copter",
        help="simulated airframe (default copter)",
    )
    p.set_defaults(handler=run_demo_command)


async def run_service(args: argparse.Namespace) -> int:
    from companion.service.service import Service

    config = config_from_args(args)
    _logging(config.log_level)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    logging.getLogger("geoplan.service").info("geoplan service starting on %s", config.connection.url)
    await Service(config).run(stop)
    return 0


async def run_plan_once(args: argparse.Namespace) -> int:
    from companion.service.service import plan_once

    config = config_from_args(args)
    _logging(config.log_level)
    out = args.out or (Path("geoplan-planned.plan") if args.dry_run else None)
    result = await plan_once(config, dry_run=args.dry_run, out_plan=out)
    print(result.report.text, flush=True)
    return result.status.exit_code


async def run_demo_command(args: argparse.Namespace) -> int:
    from companion.service.demo import main_demo

    _logging("WARNING")
    return await main_demo(args.out, args.profile)
