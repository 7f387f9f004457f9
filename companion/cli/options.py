"""The options every `companion` command shares: the vehicle connection, `--json`, the exit codes.

Every command that talks to a vehicle (`run`, `plan-once`, `params`,
`mission|fence|rally`) takes the same connection options from
`add_vehicle_options`. Their defaults are None so that `run` and `plan-once`
can tell a flag from its absence (a flag overrides the configuration file);
the integrator commands turn the options into a `ConnectConfig` with
`connect_config`, filling what is absent with the companion's defaults.

A signing key is only ever read from a file: a key given on the command line
shows in the process list and the shell history.
"""

from __future__ import annotations

import argparse
import importlib.metadata
from collections.abc import Sequence
from typing import Any

from companion.errors import InputError
from companion.mavlink.connection import ConnectConfig
from companion.mavlink.link import MAV_COMP_ID_ONBOARD_COMPUTER
from companion.mavlink.mission import TransferConfig
from companion.mavlink.signing import SigningConfig, read_key_file

DEFAULT_CONNECT = "udpout:127.0.0.1:14550"  # the integrator commands: a ground station's forwarded port
DEFAULT_SYSTEM_ID = 1
DEFAULT_WAIT_S = 10.0
DEFAULT_TIMEOUT_S = 1.5

URL_FORMS = "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or /dev/ttyX,BAUD (serial)"

EXIT_CODES = """exit status:
  0    done
  1    failed: the link (no autopilot heard, a transfer refused or timed
       out) or the input (a file that breaks a rule); stderr says why
  2    usage error (unknown option, missing argument)
  130  interrupted (Ctrl-C)"""


class HelpFormatter(argparse.HelpFormatter):
    """argparse's wrapping for descriptions and help, with an epilog table (`exit status:`) kept as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("exit status:"):
            return "\n".join(indent + line for line in text.splitlines())
        return super()._fill_text(text, width, indent)


def package_version() -> str:
    """geoplan's installed version (the package metadata), or "unknown" when run from a bare tree."""
    try:
        return importlib.metadata.version("geoplan")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


class _SigningKeyRemoved(argparse.Action):
    """`--signing-key KEY` is refused: the key would show in the process list."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        kwargs.setdefault("help", argparse.SUPPRESS)
        kwargs.setdefault("metavar", "KEY")
        super().__init__(option_strings, dest, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        parser.error(
            "--signing-key is no longer accepted: a key on the command line shows in the process "
            "list; write the key (64 hex digits or a passphrase) to a file readable only by you "
            "and pass --signing-key-file FILE"
        )


def add_signing_key_file(parser: argparse.ArgumentParser | argparse._ArgumentGroup, help: str) -> None:
    """`--signing-key-file FILE`, and the refusal of the removed `--signing-key KEY`."""
    parser.add_argument("--signing-key-file", metavar="FILE", help=help)
    parser.add_argument("--signing-key", action=_SigningKeyRemoved)


def add_vehicle_options(parser: argparse.ArgumentParser, *, default_connect: str = DEFAULT_CONNECT) -> None:
    """The connection options of every command that talks to a vehicle, in one group."""
    g = parser.add_argument_group("vehicle connection")
    g.add_argument(
        "--connect",
        "-c",
        metavar="URL",
        help=f"the autopilot's link: {URL_FORMS} (default {default_connect})",
    )
    add_signing_key_file(
        g,
        help="sign with the MAVLink 2 key in FILE (64 hex digits, or a passphrase hashed with SHA-256 "
        "as MAVProxy and Mission Planner do); default: unsigned",
    )
    g.add_argument(
        "--system-id",
        type=int,
        metavar="N",
        help=f"our MAVLink system id, 1..255 (default {DEFAULT_SYSTEM_ID}, the vehicle's own)",
    )
    g.add_argument(
        "--component-id",
        type=int,
        metavar="N",
        help=f"our MAVLink component id, 1..255 (default {MAV_COMP_ID_ONBOARD_COMPUTER}, onboard "
        "computer; 195 is the path planner)",
    )
    g.add_argument(
        "--wait",
        type=float,
        metavar="S",
        help=f"seconds to wait for the autopilot's heartbeat (default {DEFAULT_WAIT_S:g})",
    )
    g.add_argument(
        "--timeout",
        type=float,
        metavar="S",
        help=f"mission protocol timeout per step, seconds (default {DEFAULT_TIMEOUT_S:g})",
    )


def add_json(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--json", action="store_true", help=f"print {what} as JSON on stdout")


def _positive(name: str, value: float | None, default: float) -> float:
    if value is None:
        return default
    if not value > 0:
        raise InputError(f"{name} {value:g}: must be positive")
    return value


def _id(name: str, value: int | None, default: int) -> int:
    if value is None:
        return default
    if not 1 <= value <= 255:
        raise InputError(f"{name} {value}: a MAVLink id is 1..255")
    return value


def connect_url(args: argparse.Namespace, default: str = DEFAULT_CONNECT) -> str:
    return str(args.connect or default)


def signing_config(args: argparse.Namespace) -> SigningConfig | None:
    """The signing from `--signing-key-file`, or None (unsigned); InputError names the file."""
    path = getattr(args, "signing_key_file", None)
    if not path:
        return None
    try:
        return SigningConfig(read_key_file(path))
    except InputError as exc:
        raise InputError(f"--signing-key-file {exc}") from None


def connect_config(args: argparse.Namespace) -> ConnectConfig:
    """The integrator commands' `ConnectConfig` from the vehicle options (absent ones: the defaults)."""
    return ConnectConfig(
        system_id=_id("--system-id", args.system_id, DEFAULT_SYSTEM_ID),
        component_id=_id("--component-id", args.component_id, MAV_COMP_ID_ONBOARD_COMPUTER),
        signing=signing_config(args),
        heartbeat_timeout_s=_positive("--wait", args.wait, DEFAULT_WAIT_S),
        transfer=TransferConfig(timeout_s=_positive("--timeout", args.timeout, DEFAULT_TIMEOUT_S)),
    )
