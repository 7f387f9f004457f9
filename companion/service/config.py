"""The service's configuration: one TOML file, every field with a default, flags for the common ones.

A file needs only the fields it changes; an unknown section or key is an
error (a typo must not silently fall back to a default). The reference of
every field is in docs/deploy.md.

    [connection]
    url = "udpin:0.0.0.0:14550"    # or "/dev/ttyAMA0,921600", "tcp:127.0.0.1:5760"
    system_id = 1                 # our MAVLink system id (the vehicle's)
    component_id = 191            # MAV_COMP_ID_ONBOARD_COMPUTER
    signing_key_file = ""         # 64 hex digits or a passphrase; "" = unsigned

    [planning]
    margin_m = 5.0                # least clearance from every zone (FENCE_MARGIN wins when larger)

    [limits]                      # overrides of what the vehicle's parameters give
    r1_m = 30.0

    [backup]
    dir = "/var/lib/geoplan/backups"

    [inflight]
    policy = "replan"             # or "defer", "refuse"
    return_route = true           # reroute an RTL whose straight way home crosses a zone
"""

from __future__ import annotations

import argparse
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from companion.errors import InputError, read_bounded
from companion.planning.limits import LimitsConfig
from companion.transfer.verified import UploadConfig

DEFAULT_URL = "udpin:0.0.0.0:14550"


class ConfigError(InputError):
    """A configuration file or flag that breaks a rule; the message names the key."""


@dataclass(frozen=True)
class ConnectionConfig:
    """How to reach the autopilot and who we are on the link."""

    url: str = DEFAULT_URL
    system_id: int = 1
    component_id: int = 191  # MAV_COMP_ID_ONBOARD_COMPUTER
    target_system: int = 0  # 0: the first autopilot heard
    signing_key_file: str = ""  # "" = no MAVLink 2 signing
    heartbeat_timeout_s: float = 10.0
    transfer_timeout_s: float = 1.5  # the mission protocol's per-step timeout
    transfer_retries: int = 5
    transfer_patience_s: float = 30.0  # then on asking while the heartbeat comes: loss slows a transfer down
    param_timeout_s: float = 1.0


@dataclass(frozen=True)
class PlanningConfig:
    """How legs are planned."""

    margin_m: float = 5.0  # least clearance; the vehicle's FENCE_MARGIN wins when larger
    method: str = "subgoal"
    circle_sagitta_m: float = 0.5  # inclusion circles become inscribed polygons within this of the circle


@dataclass(frozen=True)
class WatchConfig:
    """Noticing a new mission or fence, and surviving a lost link."""

    poll_interval_s: float = 2.0  # how often ids (MISSION_CURRENT) or counts are checked
    use_plan_ids: bool = True  # false: ignore MISSION_CURRENT's plan ids, poll counts instead
    full_check_every: int = 15  # polls between full downloads when the vehicle gives no plan ids
    backoff_initial_s: float = 1.0  # first wait before reconnecting, doubling
    backoff_max_s: float = 30.0


@dataclass(frozen=True)
class InflightConfig:
    """What a change while the vehicle flies does (companion.service.inflight, docs/deploy.md "In flight")."""

    policy: str = "replan"  # "replan": round a new zone, from where it flies; "defer": once landed; "refuse"
    return_route: bool = True  # an RTL whose straight way home crosses a zone is rerouted (return_watch.py)


@dataclass(frozen=True)
class BackupConfig:
    dir: str = "geoplan-backups"  # relative paths are relative to the working directory
    keep: int = 50  # newest backups kept; 0 = keep all


@dataclass(frozen=True)
class ServiceConfig:
    """Everything the service reads; `ServiceConfig()` is a working default."""

    connection: ConnectionConfig = field(default_factory=ConnectionConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    upload: UploadConfig = field(default_factory=UploadConfig)
    watch: WatchConfig = field(default_factory=WatchConfig)
    backup: BackupConfig = field(default_factory=BackupConfig)
    inflight: InflightConfig = field(default_factory=InflightConfig)
    log_level: str = "INFO"

    def signing_key(self) -> bytes | None:
        """The 32-byte signing key from `signing_key_file`, or None when signing is off."""
        path = self.connection.signing_key_file
        if not path:
            return None
        from companion.mavlink.signing import read_key_file

        try:
            return read_key_file(path)
        except InputError as exc:
            raise ConfigError(f"connection.signing_key_file: {exc}") from None


_SECTIONS: dict[str, type] = {
    "connection": ConnectionConfig,
    "planning": PlanningConfig,
    "limits": LimitsConfig,
    "upload": UploadConfig,
    "watch": WatchConfig,
    "backup": BackupConfig,
    "inflight": InflightConfig,
}


def _show(value: Any) -> str:
    """A value for a message: its repr, cut short (a 5000-digit number or a deep list stays one line)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _where(section: str, key: Any) -> str:
    """The dotted name of a key as the file spells it (quoted when it is not a plain word)."""
    name = key if isinstance(key, str) and key.isprintable() and key.strip() == key and key else repr(key)
    return f"{section}.{name}" if section else name


def _coerce(where: str, value: Any, annotation: str) -> Any:
    """Check a TOML value against the field's type (as written in the dataclass)."""
    if annotation == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {_show(value)}")
        return value
    if "float" in annotation:
        if annotation.endswith("| None") and value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {_show(value)}")
        try:
            return float(value)
        except OverflowError:
            raise ConfigError(f"{where}: {_show(value)} is too large for a number") from None
    if annotation.startswith("int"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {_show(value)}")
        return value
    if annotation.startswith("str"):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {_show(value)}")
        return value
    return value


def _section(section: str, cls: type, table: Any) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(
            f"[{section}]: must be a table ([{section}] and key = value lines), got {_show(table)}"
        )
    known = {f.name: f for f in fields(cls)}
    values = {}
    for key, value in table.items():
        if key not in known:
            raise ConfigError(f"{_where(section, key)}: unknown key (known: {', '.join(sorted(known))})")
        values[key] = _coerce(_where(section, key), value, str(known[key].type))
    return cls(**values)


def config_from_dict(doc: dict[str, Any]) -> ServiceConfig:
    """A ServiceConfig from a parsed TOML document; raises ConfigError naming the key."""
    cfg = ServiceConfig()
    changes: dict[str, Any] = {}
    for key, value in doc.items():
        if key in _SECTIONS:
            changes[key] = _section(key, _SECTIONS[key], value)
        elif key == "log_level":
            if not isinstance(value, str):
                raise ConfigError(f"log_level: expected a string, got {_show(value)}")
            changes[key] = value.upper()
        else:
            known = f"{', '.join(sorted(_SECTIONS))}, log_level"
            raise ConfigError(f"{_where('', key)}: unknown section (known: {known})")
    cfg = replace(cfg, **changes)
    validate(cfg)
    return cfg


MAX_FILE_BYTES = 1 << 20  # a configuration is a few hundred bytes; more is the wrong file


def _read_text(p: Path) -> str:
    """The file's text; a file that is too big, or not UTF-8, is refused before TOML sees it."""
    raw = read_bounded(p, MAX_FILE_BYTES, "a configuration file", ConfigError)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{p}: not UTF-8 text (TOML files are UTF-8): byte 0x{raw[exc.start]:02x} at offset {exc.start}"
        ) from None


def load_config(path: str | Path | None) -> ServiceConfig:
    """Read a TOML file (None: the defaults); raises ConfigError."""
    if path is None:
        return ServiceConfig()
    p = Path(path)
    text = _read_text(p)
    try:
        doc = tomllib.loads(text)
    except RecursionError:
        raise ConfigError(f"{p}: not valid TOML: arrays or tables nested too deeply") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    except ValueError:  # an integer of more digits than Python converts (sys.get_int_max_str_digits)
        raise ConfigError(f"{p}: not valid TOML: an integer of over 4300 digits") from None
    return config_from_dict(doc)


# ---------------------------------------------------------------- rules

DAY_S = 86400.0  # the longest timeout, interval or back-off a field takes
MAX_M = 1e6  # the longest distance a field takes (1000 km: far past any flight)
MAX_COUNT = 1_000_000  # the largest count (retries, attempts, backups kept, polls)
PARAM_ID_LEN = 16  # a MAVLink parameter name has at most 16 characters

INFLIGHT_POLICIES = ("defer", "refuse", "replan")
LOG_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")

Rule = tuple[Callable[[Any], bool], str]


def _num(v: float) -> str:
    return f"{int(v)}" if v == int(v) else f"{v:g}"


def _range(lo: float, hi: float, unit: str = "", *, open_lo: bool = False) -> Rule:
    """A rule: lo <= v <= hi (lo < v when open_lo); NaN and infinities break it."""
    unit = f" {unit}" if unit else ""
    if open_lo:
        return (lambda v: lo < v <= hi), f"must be over {_num(lo)} and at most {_num(hi)}{unit}"
    return (lambda v: lo <= v <= hi), f"must be {_num(lo)} .. {_num(hi)}{unit}"


def _optional(rule: Rule) -> Rule:
    check, text = rule
    return (lambda v: v is None or check(v)), f"{text} (or left out)"


def _param_name(v: Any) -> bool:
    return v is None or (0 < len(v) <= PARAM_ID_LEN and v.isascii() and v.isprintable())


SECONDS = _range(0, DAY_S, "s", open_lo=True)
METRES = _range(0, MAX_M, "m")
SCALE = _range(0, 1e9, open_lo=True)
PARAM: Rule = (_param_name, f"must be a parameter name of 1..{PARAM_ID_LEN} printable ASCII characters")
NONEMPTY: Rule = (lambda v: bool(v.strip()) and "\0" not in v, "must be a non-empty string without NUL")


def _url_problem(url: str) -> str | None:
    """Why the connection string cannot be opened, or None (the link's own parser says)."""
    from companion.mavlink.errors import ConnectError
    from companion.mavlink.transport import parse_url

    try:
        parse_url(url)
    except ConnectError as exc:
        return exc.detail or str(exc)
    return None


#: section.key -> rule, checked by `validate` after the types (and after flags, which skip the types).
RULES: dict[str, Rule] = {
    "connection.url": (
        lambda v: "\0" not in v and _url_problem(v) is None,
        "is not a connection string (use "
        "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or /dev/ttyX,BAUD)",
    ),
    "connection.system_id": _range(1, 255),
    "connection.component_id": _range(1, 255),
    "connection.target_system": _range(0, 255),
    "connection.signing_key_file": ((lambda v: "\0" not in v), "must be a path without NUL (or empty)"),
    "connection.heartbeat_timeout_s": SECONDS,
    "connection.transfer_timeout_s": SECONDS,
    "connection.transfer_retries": _range(0, 1000),
    "connection.transfer_patience_s": _range(0, DAY_S, "s"),
    "connection.param_timeout_s": SECONDS,
    "planning.margin_m": METRES,
    "planning.circle_sagitta_m": _range(0, MAX_M, "m", open_lo=True),
    "limits.r1_m": _optional(METRES),
    "limits.r2_m": _optional(METRES),
    "limits.speed_ms": _optional(_range(0, 1000, "m/s", open_lo=True)),
    "limits.r1_param": PARAM,
    "limits.r2_param": PARAM,
    "limits.speed_param": PARAM,
    "limits.r1_scale": SCALE,
    "limits.r2_scale": SCALE,
    "limits.speed_scale": SCALE,
    "limits.clearance_m": METRES,
    "upload.attempts": _range(1, 1000),
    "upload.restore_attempts": _range(1, 1000),
    "upload.restore_backoff_s": _range(0, DAY_S, "s"),
    "watch.poll_interval_s": SECONDS,
    "watch.full_check_every": _range(1, MAX_COUNT),
    "watch.backoff_initial_s": SECONDS,
    "watch.backoff_max_s": SECONDS,
    "backup.dir": NONEMPTY,
    "backup.keep": _range(0, MAX_COUNT),
    "inflight.policy": ((lambda v: v in INFLIGHT_POLICIES), 'must be "defer", "refuse" or "replan"'),
}


def _broken(where: str, value: Any, rule: Rule) -> str | None:
    """The message when `value` breaks `rule`, else None (a comparison that raises breaks it too)."""
    check, text = rule
    try:
        ok = check(value)
    except (TypeError, ValueError):
        ok = False
    return None if ok else f"{where}: {_show(value)} {text}"


def validate(cfg: ServiceConfig) -> None:
    """The value rules (`RULES`) and the rules between fields; raises ConfigError naming the key."""
    for where, rule in RULES.items():
        section, key = where.split(".")
        problem = _broken(where, getattr(getattr(cfg, section), key), rule)
        if problem:
            raise ConfigError(problem)
    w = cfg.watch
    if not w.backoff_max_s >= w.backoff_initial_s:
        raise ConfigError(f"watch.backoff_max_s: {w.backoff_max_s:g} must be >= watch.backoff_initial_s")
    from planner.planning import methods

    if cfg.planning.method not in methods():
        known = ", ".join(sorted(methods()))
        raise ConfigError(f"planning.method: {_show(cfg.planning.method)} is not a planner method ({known})")
    if cfg.log_level not in LOG_LEVELS:
        raise ConfigError(f"log_level: {_show(cfg.log_level)} is not DEBUG, INFO, WARNING or ERROR")


# ---------------------------------------------------------------- command line


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of `companion run` and `companion plan-once` beside the vehicle connection
    (`companion.cli.options.add_vehicle_options`); each overrides the file."""
    g = parser.add_argument_group("service")
    g.add_argument(
        "--config", metavar="FILE", help="TOML configuration file (docs/deploy.md); flags override it"
    )
    g.add_argument(
        "--margin",
        type=float,
        metavar="M",
        help="least clearance from every zone, metres (default 5; FENCE_MARGIN wins when larger)",
    )
    g.add_argument(
        "--r1",
        type=float,
        metavar="M",
        help="fix the horizontal turning radius, metres (default: from parameters)",
    )
    g.add_argument(
        "--r2",
        type=float,
        metavar="M",
        help="fix the vertical turning radius, metres (default: from parameters)",
    )
    g.add_argument(
        "--backup-dir",
        metavar="DIR",
        help="where the vehicle's missions are backed up before each upload (default ./geoplan-backups)",
    )
    g.add_argument(
        "--log-level",
        choices=("DEBUG", "INFO", "WARNING", "ERROR"),
        help="log on stderr from this level (default INFO)",
    )


def config_from_args(args: argparse.Namespace) -> ServiceConfig:
    """The file named by --config (or the defaults) with the flags applied on top."""
    cfg = load_config(getattr(args, "config", None))
    conn, plan, lim, backup = cfg.connection, cfg.planning, cfg.limits, cfg.backup
    if getattr(args, "connect", None):
        conn = replace(conn, url=args.connect)
    if getattr(args, "system_id", None) is not None:
        conn = replace(conn, system_id=args.system_id)
    if getattr(args, "component_id", None) is not None:
        conn = replace(conn, component_id=args.component_id)
    if getattr(args, "wait", None) is not None:
        conn = replace(conn, heartbeat_timeout_s=args.wait)
    if getattr(args, "timeout", None) is not None:
        conn = replace(conn, transfer_timeout_s=args.timeout)
    if getattr(args, "signing_key_file", None):
        conn = replace(conn, signing_key_file=args.signing_key_file)
    if getattr(args, "margin", None) is not None:
        plan = replace(plan, margin_m=args.margin)
    if getattr(args, "r1", None) is not None:
        lim = replace(lim, r1_m=args.r1)
    if getattr(args, "r2", None) is not None:
        lim = replace(lim, r2_m=args.r2)
    if getattr(args, "backup_dir", None):
        backup = replace(backup, dir=args.backup_dir)
    cfg = replace(cfg, connection=conn, planning=plan, limits=lim, backup=backup)
    if getattr(args, "log_level", None):
        cfg = replace(cfg, log_level=args.log_level)
    validate(cfg)
    return cfg
