"""Telemetry: position, home, mission current (with plan ids), STATUSTEXT in and out.

The latest HEARTBEAT and EXTENDED_SYS_STATE of the autopilot are kept too
(`Telemetry.latest`), for `companion.service.flight_state`.
"""

from __future__ import annotations

import time
from collections.abc import AsyncIterator
from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink import extensions
from companion.mavlink.commands import CommandError, command_long
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.link import Link, Message, from_system

_E7 = 1e7


class TelemetryResult(Enum):
    SUCCESS = "success"
    TIMEOUT = "timeout"
    DENIED = "denied"  # the vehicle refused to send the message on request


class TelemetryError(LinkError):
    """A telemetry value that did not arrive."""


@dataclass(frozen=True)
class Position:
    """GLOBAL_POSITION_INT in domain units."""

    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    rel_alt_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    heading_deg: float | None
    time_boot_ms: int

    @classmethod
    def from_msg(cls, msg: Message) -> Position:
        return cls(
            msg.lat / _E7,
            msg.lon / _E7,
            msg.alt / 1000.0,
            msg.relative_alt / 1000.0,
            msg.vx / 100.0,
            msg.vy / 100.0,
            msg.vz / 100.0,
            None if msg.hdg == 65535 else msg.hdg / 100.0,
            int(msg.time_boot_ms),
        )


@dataclass(frozen=True)
class Home:
    lat_deg: float
    lon_deg: float
    alt_msl_m: float

    @classmethod
    def from_msg(cls, msg: Message) -> Home:
        return cls(msg.latitude / _E7, msg.longitude / _E7, msg.altitude / 1000.0)


@dataclass(frozen=True)
class MissionCurrent:
    """MISSION_CURRENT with the plan ids that change whenever a plan changes (0 when not sent)."""

    seq: int
    total: int
    mission_state: int
    mission_id: int
    fence_id: int
    rally_id: int

    @classmethod
    def from_msg(cls, msg: Message) -> MissionCurrent:
        return cls(
            int(msg.seq),
            int(msg.total),
            int(msg.mission_state),
            extensions.read(msg, extensions.CURRENT_MISSION_ID),
            extensions.read(msg, extensions.CURRENT_FENCE_ID),
            extensions.read(msg, extensions.CURRENT_RALLY_ID),
        )


@dataclass(frozen=True)
class StatusText:
    severity: int  # MAV_SEVERITY
    text: str
    system_id: int
    component_id: int


_STATUSTEXT_LEN = 50


class Telemetry:
    """Latest values of one autopilot's telemetry, waited for or requested when missing."""

    def __init__(self, link: Link, autopilot: Autopilot) -> None:
        self.link = link
        self.autopilot = autopilot
        self._is_ours = from_system(autopilot.system_id, autopilot.component_id)
        self.latest: dict[str, Message] = {}
        self.received_at: dict[str, float] = {}  # time.monotonic() of each latest message
        self._remove = link.add_listener(self._on_message)
        self._statustext_id = 0

    def _on_message(self, msg: Message) -> None:
        if self._is_ours(msg) and msg.get_type() in (
            "GLOBAL_POSITION_INT",
            "HOME_POSITION",
            "MISSION_CURRENT",
            "HEARTBEAT",
            "EXTENDED_SYS_STATE",
        ):
            self.latest[msg.get_type()] = msg
            self.received_at[msg.get_type()] = time.monotonic()

    def close(self) -> None:
        self._remove()

    async def stream(self, rates_hz: dict[int, float]) -> list[str]:
        """Ask for these messages (id -> Hz) on this link with MAV_CMD_SET_MESSAGE_INTERVAL; the
        autopilot's per-link rates (ArduPilot's SRn_ defaults can leave a companion's port quiet).
        Returns the messages whose rate was not accepted ("MISSION_CURRENT (FAILED)"), for the log: such a
        message is then requested each time it is needed."""
        ap, refused = self.autopilot, []
        for msg_id, hz in rates_hz.items():
            try:
                await command_long(
                    self.link,
                    (ap.system_id, ap.component_id),
                    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                    (msg_id, 1e6 / hz),
                    timeout_s=0.5,
                    retries=2,
                )
            except CommandError as exc:
                name = getattr(mavlink.mavlink_map.get(msg_id), "msgname", f"message {msg_id}")
                refused.append(f"{name} ({exc.result.name})")
        return refused

    async def _wait(self, msg_type: str, timeout_s: float, fresh: bool) -> Message | None:
        if not fresh and msg_type in self.latest:
            return self.latest[msg_type]
        try:
            return await self.link.recv(msg_type, predicate=self._is_ours, timeout_s=timeout_s)
        except TimeoutError:
            return None

    async def _get(self, msg_type: str, msg_id: int, timeout_s: float, fresh: bool) -> Message:
        msg = await self._wait(msg_type, timeout_s / 2, fresh)
        if msg is not None:
            return msg
        ap = self.autopilot
        with self.link.subscribe(msg_type, predicate=self._is_ours) as sub:
            try:
                await command_long(
                    self.link,
                    (ap.system_id, ap.component_id),
                    mavlink.MAV_CMD_REQUEST_MESSAGE,
                    (msg_id,),
                    timeout_s=max(timeout_s / 6, 0.1),
                    retries=2,
                )
            except CommandError as exc:
                raise TelemetryError(TelemetryResult.DENIED, f"{msg_type}: {exc}") from exc
            try:
                return await sub.get(timeout_s / 2)
            except TimeoutError:
                raise TelemetryError(TelemetryResult.TIMEOUT, f"no {msg_type}") from None

    async def position(self, timeout_s: float = 3.0, fresh: bool = False) -> Position:
        """The vehicle's position (GLOBAL_POSITION_INT), requested when not streamed."""
        msg = await self._get(
            "GLOBAL_POSITION_INT", mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, timeout_s, fresh
        )
        return Position.from_msg(msg)

    async def home(self, timeout_s: float = 3.0, fresh: bool = False) -> Home:
        """Home (HOME_POSITION), requested with MAV_CMD_REQUEST_MESSAGE when not streamed."""
        msg = await self._get("HOME_POSITION", mavlink.MAVLINK_MSG_ID_HOME_POSITION, timeout_s, fresh)
        return Home.from_msg(msg)

    async def mission_current(self, timeout_s: float = 3.0, fresh: bool = False) -> MissionCurrent:
        msg = await self._get("MISSION_CURRENT", mavlink.MAVLINK_MSG_ID_MISSION_CURRENT, timeout_s, fresh)
        return MissionCurrent.from_msg(msg)

    def age_s(self, msg_type: str) -> float:
        """Seconds since the latest `msg_type` arrived (inf: never)."""
        at = self.received_at.get(msg_type)
        return time.monotonic() - at if at is not None else float("inf")

    async def statustexts(self) -> AsyncIterator[StatusText]:
        """Every STATUSTEXT the vehicle sends from now on, chunks joined."""
        chunks: dict[int, list[str]] = {}
        with self.link.subscribe("STATUSTEXT", predicate=self._is_ours) as sub:
            while True:
                msg = await sub.get()
                text = msg.text if isinstance(msg.text, str) else msg.text.decode("utf-8", "replace")
                text = text.rstrip("\x00")
                msg_id = getattr(msg, "id", 0)
                if msg_id == 0:
                    yield StatusText(int(msg.severity), text, msg.get_srcSystem(), msg.get_srcComponent())
                    continue
                parts = chunks.setdefault(msg_id, [])
                parts.append(text)
                if len(text) < _STATUSTEXT_LEN:
                    del chunks[msg_id]
                    yield StatusText(
                        int(msg.severity), "".join(parts), msg.get_srcSystem(), msg.get_srcComponent()
                    )

    def send_statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        """Send a STATUSTEXT to the ground station; long text goes in chunks sharing one id."""
        data = text.encode("utf-8")
        if len(data) <= _STATUSTEXT_LEN:
            self.link.send(self.link.mav.statustext_encode(severity, data.ljust(_STATUSTEXT_LEN, b"\0")))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        pieces = [data[i : i + _STATUSTEXT_LEN] for i in range(0, len(data), _STATUSTEXT_LEN)]
        if len(pieces[-1]) == _STATUSTEXT_LEN:
            pieces.append(b"")
        for seq, piece in enumerate(pieces):
            self.link.send(
                self.link.mav.statustext_encode(
                    severity, piece.ljust(_STATUSTEXT_LEN, b"\0"), self._statustext_id, seq
                )
            )
