"""Fly the vehicle's mission in AUTO as a ground station would, and record the track.

The ground station here is pymavlink on SITL's SERIAL0; the companion talks
to SERIAL1. A multicopter is armed in AUTO and told MISSION_START (it needs
ArduCopter's AUTO_OPTIONS 3 without an RC transmitter); a plane is put in
AUTO and armed, and launches by itself. The flight ends when the mission is
complete (ArduPlane: "Mission complete"; ArduCopter: disarmed after landing,
or the last item reached), or when the simulated-time budget runs out.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from pymavlink import mavutil

from companion.geo.fence_world import fence_to_world
from companion.geo.geodesy import to_enu
from companion.geo.track import TrackClearance, track_clearance
from companion.sitl import survey
from companion.sitl.ardupilot import ArduPilotSitl

M = mavutil.mavlink
ARMED = M.MAV_MODE_FLAG_SAFETY_ARMED
KINDS = ("GLOBAL_POSITION_INT", "MISSION_CURRENT", "MISSION_ITEM_REACHED", "STATUSTEXT", "HEARTBEAT")


def flight_params(vehicle: str, margin_m: float) -> dict[str, float]:
    """Parameters a SITL vehicle flies a fenced mission with, on top of ArduPilot's defaults file.

    The fence is the uploaded polygons and circles (FENCE_TYPE 4: no circle
    round home, no altitude fence), enabled with the report-only action so
    that the flight is judged by its track, not stopped by a breach; a copter
    arms in AUTO and takes off without an RC throttle (AUTO_OPTIONS 3).
    """
    params = {"FENCE_ENABLE": 1.0, "FENCE_TYPE": 4.0, "FENCE_ACTION": 0.0, "FENCE_MARGIN": margin_m}
    if vehicle == "copter":
        params["AUTO_OPTIONS"] = 3.0
    return params


@dataclass
class Flight:
    """What one flight recorded; `track` rows are (t_s, lat_deg, lon_deg, rel_alt_m, vn_ms, ve_ms)."""

    track: np.ndarray
    current: list[tuple[float, int]] = field(default_factory=list)  # (t_s, MISSION_CURRENT.seq) on change
    reached: list[int] = field(default_factory=list)  # MISSION_ITEM_REACHED seqs in order
    texts: list[str] = field(default_factory=list)
    completed: bool = False
    armed: bool = False
    wall_s: float = 0.0

    @property
    def sim_s(self) -> float:
        return float(self.track[-1, 0] - self.track[0, 0]) if len(self.track) > 1 else 0.0


def track_row(msg: Any) -> tuple[float, ...]:
    """A GLOBAL_POSITION_INT as a `Flight.track` row: t_s, lat_deg, lon_deg, rel_alt_m, vn_ms, ve_ms."""
    return (
        msg.time_boot_ms / 1e3,
        msg.lat / 1e7,
        msg.lon / 1e7,
        msg.relative_alt / 1e3,
        msg.vx / 100,
        msg.vy / 100,
    )


def survey_clearance(flight: Flight, margin_m: float = 0.0) -> TrackClearance:
    """The flown track's airborne part against the survey fence (companion/sitl/survey.py)."""
    world = fence_to_world(survey.fence_items(), survey.HOME, None, margin_m)
    home = survey.HOME
    airborne = flight.track[flight.track[:, 3] > 2.0]
    enu = to_enu(list(zip(airborne[:, 1], airborne[:, 2], airborne[:, 3] + home.alt_m)), home)
    return track_clearance(world, enu)


class Commands(Protocol):
    def command(self, cmd: int, *params: float, wait: bool = True, timeout_s: float = ...) -> int | None: ...


def arm(sitl: Commands, wall_timeout_s: float = 60.0, pause_s: float = 0.5) -> bool:
    """Arm, retrying while the pre-arm checks still fail (the EKF settles, the fence loads)."""
    deadline = time.monotonic() + wall_timeout_s
    while time.monotonic() < deadline:
        if sitl.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED:
            return True
        time.sleep(pause_s)
    return False


def fly_mission(
    sitl: ArduPilotSitl,
    last_seq: int,
    lands: bool,
    sim_budget_s: float = 3600.0,
    wall_budget_s: float = 600.0,
    rate_hz: float = 10.0,
    home_radius_m: float = 150.0,
) -> Flight:
    """Arm in AUTO, start the mission, record GLOBAL_POSITION_INT until it completes or a budget runs out.

    `last_seq` is the mission's last item and `lands` whether it ends with
    RTL or LAND: a multicopter has completed it when it disarms after
    starting that item, a plane (which circles home after an RTL) when it is
    back within `home_radius_m` of home; a mission without either is
    complete when its last item is reached.
    """
    gcs = sitl.gcs
    sitl.request_streams(rate_hz)
    gcs.set_mode("AUTO")
    time.sleep(0.3)
    flight = Flight(track=np.zeros((0, 6)))
    flight.armed = arm(sitl)
    if not flight.armed:
        return flight
    if sitl.vehicle == "copter":
        sitl.command(M.MAV_CMD_MISSION_START, 0, 0)
    rows: list[tuple[float, ...]] = []
    t0 = time.monotonic()
    was_armed = False
    while time.monotonic() - t0 < wall_budget_s:
        msg = gcs.recv(KINDS, 1.0)
        if msg is None:
            continue
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            rows.append(track_row(msg))
            if rows[-1][0] - rows[0][0] > sim_budget_s:
                break
            if (
                lands
                and sitl.vehicle == "plane"
                and _started(flight, last_seq)
                and _near_home(rows[-1], sitl, home_radius_m)
            ):
                flight.completed = True
                break
        elif kind == "MISSION_CURRENT":
            if not flight.current or flight.current[-1][1] != msg.seq:
                flight.current.append((rows[-1][0] if rows else math.nan, int(msg.seq)))
        elif kind == "MISSION_ITEM_REACHED":
            if not flight.reached or flight.reached[-1] != msg.seq:
                flight.reached.append(int(msg.seq))
        elif kind == "STATUSTEXT":
            flight.texts.append(msg.text)
            if "Mission complete" in msg.text:
                flight.completed = True
                break
        elif (  # the autopilot's own: not a companion's or a ground station's on the same system
            kind == "HEARTBEAT"
            and msg.get_srcSystem() == gcs.target_system
            and msg.type != M.MAV_TYPE_GCS
            and msg.autopilot != M.MAV_AUTOPILOT_INVALID
        ):
            if msg.base_mode & ARMED:
                was_armed = True
            elif was_armed:  # landed and disarmed
                flight.completed = lands and _started(flight, last_seq)
                break
        if not lands and flight.reached and flight.reached[-1] >= last_seq:
            flight.completed = True
            break
    flight.track = np.array(rows) if rows else np.zeros((0, 6))
    flight.wall_s = time.monotonic() - t0
    return flight


def _started(flight: Flight, seq: int) -> bool:
    return max((s for _, s in flight.current), default=-1) >= seq


def _near_home(row: tuple[float, ...], sitl: ArduPilotSitl, radius_m: float) -> bool:
    lat0, lon0 = sitl.home[0], sitl.home[1]
    north = (row[1] - lat0) * 111_320.0
    east = (row[2] - lon0) * 111_320.0 * math.cos(math.radians(lat0))
    return math.hypot(north, east) < radius_m
