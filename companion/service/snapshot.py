"""What planning needs, read from the vehicle in one go: parameters, home, fence and mission (`read_vehicle`)."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from companion.geo.geodesy import GeoPoint
from companion.mavlink.connection import Connection
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import Download, MissionError, MissionType
from companion.transfer.vehicle_form import from_vehicle

log = logging.getLogger("geoplan.service")


@dataclass(frozen=True)
class Snapshot:
    """Everything planning needs, as read from the vehicle."""

    autopilot: Autopilot
    params: dict[str, float]
    home: GeoPoint
    fence: list[MissionItem]
    mission: list[MissionItem]  # as stored: ArduPilot's seq 0 is home
    mission_id: int = 0  # the vehicle's opaque ids (0: none given)
    fence_id: int = 0
    rally: list[MissionItem] = field(default_factory=list)  # where RTL may go instead of home

    @property
    def mission_with_home(self) -> list[MissionItem]:
        """The mission with seq 0 = home, the shape mission.py plans (PX4 stores no home item:
        home is put in front and its DO_JUMP targets move up by one, `vehicle_form`)."""
        return from_vehicle(list(self.mission), self.autopilot, self.home)


async def read_vehicle(conn: Connection, timeout_s: float = 5.0) -> Snapshot:
    """Parameters, home, fence and mission (raises LinkError)."""
    params = {name: float(p.value) for name, p in (await conn.params.get_all()).items()}
    fence = await conn.mission.download_with_id(MissionType.FENCE)
    mission = await conn.mission.download_with_id(MissionType.MISSION)
    home = _ardupilot_home(conn.autopilot, mission.items)
    if (
        home is None
    ):  # PX4, or ArduPilot before home is set: HOME_POSITION (streamed about 1 Hz, or requested)
        h = await conn.telemetry.home(timeout_s=timeout_s)
        home = GeoPoint(h.lat_deg, h.lon_deg, h.alt_msl_m)
    rally = await read_rally(conn)
    return Snapshot(
        conn.autopilot, params, home, fence.items, mission.items, mission.opaque_id, fence.opaque_id, rally
    )


async def read_rally(conn: Connection) -> list[MissionItem]:
    """The rally points; none (logged) where the autopilot keeps none or refuses the transfer."""
    try:
        return (await conn.mission.download_with_id(MissionType.RALLY)).items
    except MissionError as exc:
        log.info("rally points not read (%s): the way home is checked to home only", exc)
        return []


def _ardupilot_home(autopilot: Autopilot, mission: list[MissionItem]) -> GeoPoint | None:
    """ArduPilot stores home as mission seq 0 (AMSL); (0, 0) there means home is not set yet."""
    if autopilot.flavour is not Flavour.ARDUPILOT or not mission:
        return None
    h = mission[0]
    if h.lat_deg == 0.0 and h.lon_deg == 0.0:
        return None
    return GeoPoint(h.lat_deg, h.lon_deg, h.alt_m)


async def read_plans(
    conn: Connection, params: dict[str, float], home: GeoPoint, fence_known: Download | None = None
) -> Snapshot:
    """Fence and mission only, with the parameters and home of the last full read: what an in-flight
    replan needs while the vehicle is held (a full parameter download takes tens of seconds on a lossy link).
    `fence_known`: the fence just read, taken again without its items when the vehicle's id of it is
    unchanged (PX4 names its plans; ArduPilot does not, and its fence is read again)."""
    fence = await conn.mission.download_with_id(MissionType.FENCE, known=fence_known)
    mission = await conn.mission.download_with_id(MissionType.MISSION)
    return Snapshot(
        conn.autopilot, params, home, fence.items, mission.items, mission.opaque_id, fence.opaque_id
    )
