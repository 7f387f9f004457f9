"""What the vehicle is doing now: armed, mode, landed, mission item, position (`read_flight_state`).

Read from the autopilot's own messages on the connection:

- HEARTBEAT: armed (base_mode's MAV_MODE_FLAG_SAFETY_ARMED) and the mode
  (custom_mode: ArduCopter's and ArduPlane's mode numbers, PX4's main and
  sub mode);
- EXTENDED_SYS_STATE (where the autopilot sends it): the landed state;
- MISSION_CURRENT: the item the vehicle flies to and the mission state;
- GLOBAL_POSITION_INT: position and velocity.

A value the vehicle does not send is None; an unknown landed state is
treated as airborne whenever the vehicle is armed (`FlightState.airborne`).
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.connection import Connection
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.link import Message
from companion.mavlink.telemetry import MissionCurrent, Position, TelemetryError, TelemetryResult

COPTER_MODES = {
    0: "STABILIZE",
    1: "ACRO",
    2: "ALT_HOLD",
    3: "AUTO",
    4: "GUIDED",
    5: "LOITER",
    6: "RTL",
    7: "CIRCLE",
    9: "LAND",
    11: "DRIFT",
    13: "SPORT",
    15: "AUTOTUNE",
    16: "POSHOLD",
    17: "BRAKE",
    18: "THROW",
    21: "SMART_RTL",
    27: "AUTO_RTL",
}
PLANE_MODES = {
    0: "MANUAL",
    1: "CIRCLE",
    2: "STABILIZE",
    3: "TRAINING",
    4: "ACRO",
    5: "FBWA",
    6: "FBWB",
    7: "CRUISE",
    8: "AUTOTUNE",
    10: "AUTO",
    11: "RTL",
    12: "LOITER",
    13: "TAKEOFF",
    15: "GUIDED",
    17: "QSTABILIZE",
    18: "QHOVER",
    19: "QLOITER",
    20: "QLAND",
    21: "QRTL",
}
COPTER_AUTO, PLANE_AUTO = 3, 10
PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED"}
PX4_AUTO_SUB = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND", 8: "FOLLOW"}
PX4_MAIN_AUTO, PX4_SUB_MISSION = 4, 4

_PLANE_TYPES = frozenset({mavlink.MAV_TYPE_FIXED_WING, *range(19, 26)})  # fixed wing and the VTOLs


class Landed(Enum):
    """MAV_LANDED_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


def is_plane(autopilot: Autopilot) -> bool:
    return autopilot.vehicle_type in _PLANE_TYPES


def mode_name(autopilot: Autopilot, base_mode: int, custom_mode: int) -> str:
    """The mode as the ground station names it ("AUTO", "GUIDED", "AUTO.MISSION"; "mode N" if unknown)."""
    if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return f"base mode {base_mode}"
    if autopilot.flavour is Flavour.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        name = PX4_MAIN.get(main, f"main {main}")
        return f"{name}.{PX4_AUTO_SUB.get(sub, sub)}" if main == PX4_MAIN_AUTO else name
    table = PLANE_MODES if is_plane(autopilot) else COPTER_MODES
    return table.get(custom_mode, f"mode {custom_mode}")


def is_auto(autopilot: Autopilot, custom_mode: int) -> bool:
    """Flying the mission: ArduPilot's AUTO, PX4's AUTO.MISSION."""
    if autopilot.flavour is Flavour.PX4:
        return (custom_mode >> 16) & 0xFF == PX4_MAIN_AUTO and (custom_mode >> 24) & 0xFF == PX4_SUB_MISSION
    return custom_mode == (PLANE_AUTO if is_plane(autopilot) else COPTER_AUTO)


@dataclass(frozen=True)
class FlightState:
    """The vehicle's state as the in-flight decision needs it (`companion.service.inflight`)."""

    armed: bool
    mode: str
    auto: bool  # in the mission mode (AUTO / AUTO.MISSION)
    base_mode: int
    custom_mode: int
    landed: Landed | None = None  # None: EXTENDED_SYS_STATE not sent
    mission: MissionCurrent | None = None
    position: Position | None = None

    @property
    def airborne(self) -> bool:
        """Armed and not known to be on the ground (an armed vehicle without a landed state counts)."""
        if not self.armed:
            return False
        return self.landed not in (Landed.ON_GROUND,)

    def describe(self) -> str:
        parts = ["armed" if self.armed else "disarmed", self.mode]
        if self.landed is not None:
            parts.append(self.landed.name.lower().replace("_", " "))
        if self.mission is not None:
            parts.append(f"item {self.mission.seq}/{self.mission.total} state {self.mission.mission_state}")
        if self.position is not None:
            p = self.position
            parts.append(f"at {p.lat_deg:.6f} {p.lon_deg:.6f} {p.rel_alt_m:.0f} m above home")
        return ", ".join(parts)


def from_messages(
    autopilot: Autopilot,
    heartbeat: Message,
    ext_state: Message | None = None,
    mission: MissionCurrent | None = None,
    position: Position | None = None,
) -> FlightState:
    base, custom = int(heartbeat.base_mode), int(heartbeat.custom_mode)
    landed = None
    if ext_state is not None:
        try:
            landed = Landed(int(ext_state.landed_state))
        except ValueError:
            landed = Landed.UNDEFINED
        if landed is Landed.UNDEFINED:
            landed = None
    return FlightState(
        armed=bool(base & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
        mode=mode_name(autopilot, base, custom),
        auto=is_auto(autopilot, custom),
        base_mode=base,
        custom_mode=custom,
        landed=landed,
        mission=mission,
        position=position,
    )


FLIGHT_STREAMS_HZ = {  # asked for on the service's link (`Telemetry.stream`): what the decision reads
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 4.0,
    mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: 2.0,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
}
HEARTBEAT_MAX_AGE_S = 1.5  # ArduPilot and PX4 beat at 1 Hz
EXT_STATE_MAX_AGE_S = 5.0  # older than this: taken as not sent
STREAM_MAX_AGE_S = 1.0  # position, mission current: a fresh one is waited for


async def read_flight_state(conn: Connection, timeout_s: float = 3.0) -> FlightState:
    """The vehicle's flight state now, from messages at most about a second old; raises LinkError
    when the autopilot's HEARTBEAT does not come. Position and mission item are None when not given."""
    tel = conn.telemetry
    hb = tel.latest.get("HEARTBEAT")
    if hb is None or tel.age_s("HEARTBEAT") > HEARTBEAT_MAX_AGE_S:
        try:
            hb = await conn.link.recv(
                "HEARTBEAT",
                predicate=lambda m: (
                    m.get_srcSystem() == conn.autopilot.system_id
                    and m.get_srcComponent() == conn.autopilot.component_id
                ),
                timeout_s=timeout_s,
            )
        except TimeoutError:
            raise TelemetryError(
                TelemetryResult.TIMEOUT, "no HEARTBEAT from the autopilot to read its flight state"
            ) from None
    ext = (
        tel.latest.get("EXTENDED_SYS_STATE")
        if tel.age_s("EXTENDED_SYS_STATE") <= EXT_STATE_MAX_AGE_S
        else None
    )

    async def mission() -> MissionCurrent | None:
        try:
            fresh = tel.age_s("MISSION_CURRENT") > STREAM_MAX_AGE_S
            return await tel.mission_current(timeout_s=timeout_s, fresh=fresh)
        except LinkError:
            return None

    async def position() -> Position | None:
        try:
            fresh = tel.age_s("GLOBAL_POSITION_INT") > STREAM_MAX_AGE_S
            return await tel.position(timeout_s=timeout_s, fresh=fresh)
        except LinkError:
            return None

    current, pos = await asyncio.gather(mission(), position())
    return from_messages(conn.autopilot, hb, ext, current, pos)
