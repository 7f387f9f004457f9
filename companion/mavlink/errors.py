"""The one base class of every MAVLink service error.

    LinkError                 base: carries `.result`, an enum member in domain words
    ├── ConnectError          the connection string is bad or the endpoint cannot open
    ├── HeartbeatError        no autopilot heard (HeartbeatResult)
    ├── CommandError          COMMAND_LONG refused or unanswered (CommandResult)
    ├── ParamError            parameter protocol (ParamResult)
    ├── TelemetryError        position / home / mission current (TelemetryResult)
    └── MissionError          mission, fence and rally transfer (MissionResult)

Each service module defines its Result enum and its exception; callers catch
the service's exception and branch on `.result` (MAVSDK's plugin shape).
"""

from __future__ import annotations

from enum import Enum

from companion.errors import CompanionError


class LinkError(CompanionError):
    """A MAVLink operation that did not succeed; `result` says why."""

    def __init__(self, result: Enum, detail: str = "") -> None:
        self.result = result
        self.detail = detail
        text = result.name.lower().replace("_", " ")
        super().__init__(f"{text}: {detail}" if detail else text)


class ConnectResult(Enum):
    BAD_URL = "bad_url"
    OPEN_FAILED = "open_failed"


class ConnectError(LinkError):
    """The connection string cannot be parsed or the endpoint cannot be opened."""
