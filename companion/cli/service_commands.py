"""The service's subcommands: `companion run`, `companion plan-once`, `companion demo`.

Registered in companion/cli/main.py's REGISTRARS; each handler returns the exit status.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import os
import signal
import sys
import threading
import time
from pathlib import Path

from companion.cli.options import EXIT_CODES, HelpFormatter, add_json, add_vehicle_options
from companion.service.config import DEFAULT_URL, add_config_arguments, config_from_args

LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def _logging(level: str) -> None:
    logging.basicConfig(level=getattr(logging, level), format=LOG_FORMAT, stream=sys.stderr, force=True)


PLAN_ONCE_EXIT_CODES = """exit status:
  0    uploaded and verified, or nothing to change, or --dry-run
  1    link error: the vehicle could not be read (nothing uploaded)
  2    refused: a bad fence, mission or limits, or an unreachable leg (nothing uploaded);
       also a usage error (unknown option, missing argument)
  3    the upload failed and the original mission was restored and verified
  4    the upload failed and the vehicle's mission is unknown
  5    deferred: the vehicle is flying ([inflight] policy "defer"; nothing uploaded)
  130  interrupted (Ctrl-C)"""

RUN_EXIT_CODES = """exit status:
  0    stopped by SIGINT or SIGTERM
  1    the configuration or a flag breaks a rule (one line on stderr names the key)
  2    usage error (unknown option, missing argument)"""


def register_service_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="the onboard service: plan every new mission around the fence, forever",
        description="Connect to the autopilot, plan its mission around its fence, upload it "
        "verified (backing up the original), report by STATUSTEXT, then watch for a new "
        "mission or fence and replan. Reconnects on a lost link; stops on SIGINT/SIGTERM.",
        epilog=RUN_EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    add_vehicle_options(p, default_connect=DEFAULT_URL)
    add_config_arguments(p)
    p.set_defaults(handler=run_service)

    p = sub.add_parser(
        "plan-once",
        help="one pass of the service, then exit (0 uploaded, else the reason)",
        description="Read the vehicle, plan its mission around its fence, upload it verified and "
        "exit; the exit status says what happened.",
        epilog=PLAN_ONCE_EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    add_vehicle_options(p, default_connect=DEFAULT_URL)
    add_config_arguments(p)
    p.add_argument("--dry-run", action="store_true", help="plan and write the .plan, upload nothing")
    p.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="write the planned mission (with the fence) to this .plan "
        "(default with --dry-run: ./geoplan-planned.plan)",
    )
    add_json(p, "the outcome (status, exit code, report, the .plan written, timings)")
    p.set_defaults(handler=run_plan_once)

    p = sub.add_parser(
        "demo",
        help="simulated vehicle + service + flight, picture and .plan into DIR",
        description="Start the simulated vehicle with the bundled fence and survey mission, run "
        "one pass of the service against it over loopback, fly the result in simulated "
        "time and write geoplan-demo.png and planned.plan into DIR. With --sitl, ArduPilot's own "
        "SITL flies it instead of the simulated vehicle.",
        epilog=EXIT_CODES,
        formatter_class=HelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("."), metavar="DIR", help="output folder (default: .)")
    p.add_argument(
        "--profile",
        choices=("copter", "plane", "plane-legacy"),
        default="copter",
        help="airframe (default copter; plane-legacy: the simulated vehicle only)",
    )
    p.add_argument(
        "--sitl",
        type=Path,
        metavar="DIR",
        default=None,
        help="fly real ArduPilot SITL from DIR (arducopter or arduplane and copter.parm or plane.parm, "
        "e.g. an ArduPilot build/sitl/bin with the .parm files beside); about a minute at speedup 10-20",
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
    await run_until_stopped(Service(config).run(stop), stop)
    return 0


STOP_GRACE_S = 1.2  # after SIGINT/SIGTERM: time for a transfer in progress to finish, then it is cancelled


async def run_until_stopped(coro, stop: asyncio.Event, grace_s: float = STOP_GRACE_S) -> None:
    """Run `coro` until it ends or `stop` is set; then give it `grace_s` to end by itself (the service
    checks `stop` between steps) and cancel it (a transfer in progress sends MISSION_ACK
    OPERATION_CANCELLED). A planner still busy in its worker thread does not hold the exit up: the
    process ends within 2 s of the signal at any moment."""
    task = asyncio.ensure_future(coro)
    stopper = asyncio.ensure_future(stop.wait())
    cancelled = False
    try:
        await asyncio.wait({task, stopper}, return_when=asyncio.FIRST_COMPLETED)
        if not task.done():
            done, _ = await asyncio.wait({task}, timeout=grace_s)
            if not done:
                cancelled = True
                task.cancel()
                await asyncio.wait({task}, timeout=0.5)
        error = task.exception() if task.done() and not task.cancelled() else None
        if error is not None:
            raise error
    finally:
        stopper.cancel()
    if cancelled and any(t.name.startswith("asyncio_") for t in threading.enumerate()):
        # asyncio.run would wait for the planner's worker thread (asyncio.to_thread) to finish
        logging.getLogger("geoplan.service").info("stopped (the planner's worker thread is abandoned)")
        logging.shutdown()
        os._exit(0)


async def run_plan_once(args: argparse.Namespace) -> int:
    from companion.service.service import plan_once

    config = config_from_args(args)
    _logging(config.log_level)
    out = args.out or (Path("geoplan-planned.plan") if args.dry_run else None)
    result = await plan_once(config, dry_run=args.dry_run, out_plan=out)
    if args.json:
        doc = {
            "status": result.status.value,
            "exit_code": result.status.exit_code,
            "report": result.report.text,
            "plan": str(result.plan_path) if result.plan_path is not None else None,
            "timings_s": result.timings_s,
        }
        print(json.dumps(doc), flush=True)
    else:
        print(result.report.text, flush=True)
    return result.status.exit_code


async def run_demo_command(args: argparse.Namespace) -> int:
    """The simulated vehicle's demo, or with --sitl the same flown by real ArduPilot SITL."""
    from companion.service.demo import describe, run_demo

    _logging("WARNING")
    t0 = time.perf_counter()
    if args.sitl is not None:
        from companion.service.demo_sitl import SitlUnavailable, run_demo_sitl

        if args.profile not in ("copter", "plane"):
            print(f"demo: --sitl flies copter or plane, not {args.profile}", file=sys.stderr)
            return 2
        try:
            demo = await run_demo_sitl(args.out, args.profile, args.sitl)
        except SitlUnavailable as exc:
            print(f"demo: {exc}", file=sys.stderr)
            return 2
    else:
        demo = await run_demo(args.out, args.profile)
    for line in describe(demo, time.perf_counter() - t0):
        print(line, flush=True)
    return demo.result.status.exit_code
