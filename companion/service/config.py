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
    policy = "defer"              # or "refuse"
"""

from __future__ import annotations

import argparse
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from companion.errors import InputError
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

    policy: str = "defer"  # "defer": replan once landed; "refuse": never while armed; "replan": in flight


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


def _coerce(section: str, key: str, value: Any, default: Any, annotation: str) -> Any:
    """Check a TOML value against the field's type (as written in the dataclass)."""
    where = f"{section}.{key}" if section else key
    if annotation == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if "float" in annotation:
        if annotation.endswith("| None") and value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if annotation.startswith("int"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if annotation.startswith("str"):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def _section(section: str, cls: type, table: Any) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(f"[{section}] must be a table")
    known = {f.name: f for f in fields(cls)}
    values = {}
    for key, value in table.items():
        if key not in known:
            raise ConfigError(f"{section}.{key}: unknown key (known: {', '.join(sorted(known))})")
        f = known[key]
        values[key] = _coerce(section, key, value, f.default, str(f.type))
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
                raise ConfigError(f"log_level: expected a string, got {value!r}")
            changes[key] = value.upper()
        else:
            raise ConfigError(f"{key}: unknown section (known: {', '.join(sorted(_SECTIONS))}, log_level)")
    cfg = replace(cfg, **changes)
    validate(cfg)
    return cfg


def load_config(path: str | Path | None) -> ServiceConfig:
    """Read a TOML file (None: the defaults); raises ConfigError."""
    if path is None:
        return ServiceConfig()
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    return config_from_dict(doc)


def validate(cfg: ServiceConfig) -> None:
    """Rules a type check cannot express."""
    c = cfg.connection
    if not 1 <= c.system_id <= 255:
        raise ConfigError(f"connection.system_id: {c.system_id} must be 1..255")
    if not 1 <= c.component_id <= 255:
        raise ConfigError(f"connection.component_id: {c.component_id} must be 1..255")
    if not 0 <= c.target_system <= 255:
        raise ConfigError(f"connection.target_system: {c.target_system} must be 0..255")
    for name in ("heartbeat_timeout_s", "transfer_timeout_s", "param_timeout_s"):
        if not getattr(c, name) > 0:
            raise ConfigError(f"connection.{name}: must be positive")
    if c.transfer_retries < 0:
        raise ConfigError("connection.transfer_retries: must be >= 0")
    if not cfg.planning.margin_m >= 0:
        raise ConfigError(f"planning.margin_m: {cfg.planning.margin_m} must be >= 0")
    if not cfg.planning.circle_sagitta_m > 0:
        raise ConfigError("planning.circle_sagitta_m: must be positive")
    if cfg.upload.attempts < 1 or cfg.upload.restore_attempts < 1:
        raise ConfigError("upload.attempts and upload.restore_attempts: must be >= 1")
    w = cfg.watch
    if not (w.poll_interval_s > 0 and w.backoff_initial_s > 0 and w.backoff_max_s >= w.backoff_initial_s):
        raise ConfigError(
            "watch: poll_interval_s and backoff_initial_s must be positive, "
            "backoff_max_s >= backoff_initial_s"
        )
    if w.full_check_every < 1:
        raise ConfigError("watch.full_check_every: must be >= 1")
    if cfg.backup.keep < 0:
        raise ConfigError("backup.keep: must be >= 0")
    if cfg.inflight.policy not in ("defer", "refuse", "replan"):
        raise ConfigError(f'inflight.policy: {cfg.inflight.policy!r} is not "defer", "refuse" or "replan"')
    if cfg.log_level not in ("DEBUG", "INFO", "WARNING", "ERROR"):
        raise ConfigError(f"log_level: {cfg.log_level!r} is not DEBUG, INFO, WARNING or ERROR")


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
