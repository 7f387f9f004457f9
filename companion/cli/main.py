"""The `companion` command line: the parser of every subcommand, and `main`.

Each subcommand is one `register_*` function (`companion.cli.commands` for
the integrator commands, `companion.cli.service_commands` for the service's)
that adds its parser and sets `handler`, an async function taking the parsed
args and returning the exit status. Add a subcommand by writing one such
function and listing it in `REGISTRARS`. Failures are one line on stderr and
exit 1; a usage error exits 2 (argparse); each command's --help lists its exit
status. No input gives a traceback: a bad file, value or link is one line
naming the item and the rule (`InputError`, `LinkError`, ...), and anything
else that escapes a command is one line naming the exception (exit 1; with
GEOPLAN_DEBUG=1 in the environment it is raised, traceback and all).
"""

from __future__ import annotations

import argparse
import asyncio
import os
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from companion.cli.check_command import register_check
from companion.cli.commands import CliError, Handler, register_params, register_plan_commands, register_sim
from companion.cli.offline_plan import register_offline_plan
from companion.cli.options import EXIT_CODES, HelpFormatter, package_version
from companion.cli.service_commands import register_service_commands
from companion.errors import CompanionError
from companion.mavlink.errors import LinkError

REGISTRARS: list[Callable[[argparse._SubParsersAction], None]] = [
    register_params,
    register_plan_commands,
    register_sim,
    register_check,
    register_service_commands,
    register_offline_plan,
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="companion",
        description="geoplan companion: the onboard service that plans the mission around the "
        "geofence (run, plan-once), the integrator's MAVLink tools (params, mission, fence, rally) "
        "and the simulated vehicle (sim, demo). `companion COMMAND --help` for each.",
        epilog=EXIT_CODES + "\n  (plan-once has its own: companion plan-once --help)",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s (geoplan) {package_version()}")
    sub = parser.add_subparsers(
        dest="command", metavar="COMMAND", required=True, help="what to do (each has its own --help)"
    )
    for register in REGISTRARS:
        register(sub)
    return parser


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    # argparse gives an optional positional (FILE) its empty value when options
    # stand between it and the action (`mission upload --connect URL FILE`).
    if len(extra) == 1 and not extra[0].startswith("-") and getattr(args, "file", "") is None:
        args.file = Path(extra[0])
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def _default_signals() -> None:
    """SIGINT raises KeyboardInterrupt, SIGTERM ends the process (`python -m companion` stops at once
    on either while it loads); `companion run` installs its own handlers on the event loop."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def main(argv: list[str] | None = None) -> int:
    _default_signals()
    args = parse_args(argv)
    handler: Handler = args.handler
    try:
        return asyncio.run(handler(args))
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        return 0
    except (LinkError, CliError, CompanionError, OSError, ValueError) as exc:
        message = str(exc) or type(exc).__name__
        print(f"companion {args.command}: error: {message}", file=sys.stderr)
        return 1
    except Exception as exc:  # an input no rule above names: still one line, never a traceback
        if os.environ.get("GEOPLAN_DEBUG"):
            raise
        print(f"companion {args.command}: error: {type(exc).__name__}: {str(exc)[:300]}", file=sys.stderr)
        return 1
