"""Identity: our HEARTBEAT at 1 Hz, the autopilot found from its own heartbeat, a lost link noticed."""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.errors import LinkError
from companion.mavlink.link import Link, Message

_NOT_AUTOPILOTS = {mavlink.MAV_AUTOPILOT_INVALID}
_NOT_VEHICLES = {
    mavlink.MAV_TYPE_GCS,
    mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
    mavlink.MAV_TYPE_GIMBAL,
    mavlink.MAV_TYPE_CAMERA,
    mavlink.MAV_TYPE_ADSB,
    mavlink.MAV_TYPE_ANTENNA_TRACKER,
}


class HeartbeatResult(Enum):
    SUCCESS = "success"
    NO_AUTOPILOT = "no_autopilot"


class HeartbeatError(LinkError):
    """No autopilot heartbeat within the wait."""


class Flavour(Enum):
    """Which firmware family: it decides parameter encoding and mission habits."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"
    OTHER = "other"


@dataclass(frozen=True)
class Autopilot:
    """The autopilot as its heartbeat describes it."""

    system_id: int
    component_id: int
    autopilot: int  # MAV_AUTOPILOT
    vehicle_type: int  # MAV_TYPE

    @property
    def flavour(self) -> Flavour:
        if self.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
            return Flavour.ARDUPILOT
        if self.autopilot == mavlink.MAV_AUTOPILOT_PX4:
            return Flavour.PX4
        return Flavour.OTHER

    @property
    def vehicle_name(self) -> str:
        entry = mavlink.enums["MAV_TYPE"].get(self.vehicle_type)
        return entry.name.removeprefix("MAV_TYPE_").lower() if entry else str(self.vehicle_type)

    @classmethod
    def from_heartbeat(cls, msg: Message) -> Autopilot:
        return cls(msg.get_srcSystem(), msg.get_srcComponent(), int(msg.autopilot), int(msg.type))


def is_autopilot_heartbeat(msg: Message) -> bool:
    return (
        msg.get_type() == "HEARTBEAT"
        and msg.autopilot not in _NOT_AUTOPILOTS
        and msg.type not in _NOT_VEHICLES
    )


class Heartbeat:
    """Sends our heartbeat and tracks the autopilot's.

    `found` is set at the first autopilot heartbeat; `lost` is set when none
    has arrived for `lost_after_s` and cleared when one arrives again;
    `mode_changed` is set when its custom_mode differs from the last one
    (whoever waits on it clears it), so a mode change is seen at the next
    heartbeat rather than at the next poll.
    """

    def __init__(
        self,
        link: Link,
        *,
        mav_type: int = mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
        interval_s: float = 1.0,
        lost_after_s: float = 3.5,
        target_system: int | None = None,
    ) -> None:
        self.link = link
        self.mav_type = mav_type
        self.interval_s = interval_s
        self.lost_after_s = lost_after_s
        self.target_system = target_system
        self.autopilot: Autopilot | None = None
        self.found = asyncio.Event()
        self.lost = asyncio.Event()
        self.last_seen: float | None = None
        self.custom_mode: int | None = None
        self.mode_changed = asyncio.Event()
        self._task: asyncio.Task | None = None
        self._remove_listener = link.add_listener(self._on_message)

    def _on_message(self, msg: Message) -> None:
        if not is_autopilot_heartbeat(msg):
            return
        if self.target_system is not None and msg.get_srcSystem() != self.target_system:
            return
        if self.autopilot is None:
            self.autopilot = Autopilot.from_heartbeat(msg)
        elif (
            msg.get_srcSystem() != self.autopilot.system_id
            or msg.get_srcComponent() != self.autopilot.component_id
        ):
            return
        self.last_seen = time.monotonic()
        if self.custom_mode is not None and msg.custom_mode != self.custom_mode:
            self.mode_changed.set()
        self.custom_mode = msg.custom_mode
        self.found.set()
        self.lost.clear()

    def start(self) -> None:
        if self._task is None:
            self._task = asyncio.create_task(self._run(), name="heartbeat")

    async def stop(self) -> None:
        self._remove_listener()
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except asyncio.CancelledError:
                pass
            self._task = None

    def send_once(self) -> None:
        self.link.send(
            self.link.mav.heartbeat_encode(
                self.mav_type, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
            )
        )

    async def _run(self) -> None:
        while True:
            self.send_once()
            if self.last_seen is not None and time.monotonic() - self.last_seen > self.lost_after_s:
                self.lost.set()
            await asyncio.sleep(self.interval_s)

    @property
    def alive(self) -> bool:
        return self.last_seen is not None and time.monotonic() - self.last_seen <= self.lost_after_s

    async def wait_autopilot(self, timeout_s: float = 10.0) -> Autopilot:
        """The first autopilot heard; raises HeartbeatError(NO_AUTOPILOT)."""
        try:
            async with asyncio.timeout(timeout_s):
                await self.found.wait()
        except TimeoutError:
            raise HeartbeatError(
                HeartbeatResult.NO_AUTOPILOT, f"no autopilot heartbeat in {timeout_s:g} s"
            ) from None
        assert self.autopilot is not None
        return self.autopilot
