"""An RTL whose straight way home crosses a zone, taken over and flown round it (`take_over`).

ArduCopter, ArduPlane and PX4 fly an RTL commanded outside the mission (the
operator's switch; a battery, RC or GCS failsafe) straight from where the
vehicle is to home or the nearest rally point. The service watches the
mode (`[inflight] return_route`, on by default); when the vehicle enters RTL
in the air (ArduPilot RTL, PX4 AUTO.RTL) and that straight flight comes
within the clearance of a zone:

1. hold, as the in-flight replan does: ArduCopter BRAKE, ArduPlane LOITER
   (only where its circle is clear), PX4 AUTO.LOITER;
2. plan the way home from the held position with the mission's leg planner
   and corner buffer, at the autopilot's return altitude (return_home.py);
3. upload, backed up and verified, the vehicle's mission with the return
   appended (the planned waypoints, then an RTL item);
4. the current item set to the first of them, confirmed, then AUTO: the
   vehicle flies round the zones and the autopilot's own RTL flies the
   last, clear stretch home (and lands or circles as it always does).

Why this is safe: the vehicle is held (stopped, or circling a circle checked
clear) before the first byte is sent, so it never flies toward a half-written
item; it goes where the operator or the failsafe sent it, only by another
path; the service reacts only to the vehicle entering RTL, so any mode the
operator chooses afterwards is left alone; and any failure hands the
vehicle back to the autopilot's RTL (what was asked for) with a CRITICAL
STATUSTEXT naming the zones on its way. SMART_RTL (which retraces the flown
path), AUTO_RTL (the mission's landing sequence) and PX4's return along the
mission path (RTL_TYPE 2) are left alone. What
this does not cover: a return flown while the companion or its link is down.
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.fence_world import FenceWorld
from companion.geo.geodesy import GeoPoint, enu_to_horizontal
from companion.geo.track import segments_break
from companion.mavlink.command_ids import CMD_RTL, CMD_WAYPOINT
from companion.mavlink.connection import Connection
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Flavour, Heartbeat
from companion.mavlink.items import MissionItem
from companion.planning.corner_cut import corner_buffer_m, with_turn_acceptance
from companion.planning.leg_planner import LegPlanner, vehicle_limits
from companion.planning.limits import LimitsError, VehicleKind, VehicleLimits
from companion.planning.mission import LegFailure, PlannedMission
from companion.planning.return_home import (
    TOLERANCE_M,
    follows_mission,
    includes_home,
    rally_enu,
    return_settings,
    rtl_destinations,
)
from companion.service import inflight, report
from companion.service.flight_state import FlightState, is_plane, read_flight_state
from companion.service.replan import (
    _enu,
    _held,
    _mode,
    _set_current,
    _velocity,
    hold_for,
    upload_backed_up,
)
from companion.service.route_ahead import disk_blockers
from companion.transfer.vehicle_form import from_vehicle
from companion.transfer.verified import UploadStatus

log = logging.getLogger("geoplan.service")

NO_HOLD_LEAD_S = 2.0  # flight from the RTL seen to AUTO on the way home: the read, the upload, two commands
RTL_MODES = frozenset({"RTL", "AUTO.RTL"})  # ArduPilot's RTL, PX4's return
COPTER_RTL, PLANE_RTL, PX4_AUTO_RTL = 6, 11, (4 << 16) | (5 << 24)


@dataclass(frozen=True)
class WayHome:
    """Where an RTL from `here` goes and the zones its straight flight meets."""

    here: tuple[float, float]
    destination: tuple[float, float]
    blockers: tuple[str, ...]


def way_home(world: FenceWorld, here: np.ndarray, rally_xy: np.ndarray, include_home: bool) -> WayHome:
    """The autopilot's RTL destination from `here` (the nearest rally point, or home) and the zones the
    straight flight there enters or comes within the clearance of."""
    dests, _ = rtl_destinations(rally_xy, include_home)
    dest = dests[int(np.argmin(np.linalg.norm(dests - here[:2], axis=1)))]
    broken = segments_break(world, here[None, :2], dest[None, :], world.clearance_m - TOLERANCE_M)[:, 0]
    names = tuple(world.zones[i].describe() for i in np.flatnonzero(broken))
    return WayHome((float(here[0]), float(here[1])), (float(dest[0]), float(dest[1])), names)


def entered_rtl(previous_mode: str | None, state: FlightState) -> bool:
    return state.airborne and state.mode in RTL_MODES and previous_mode != state.mode


async def wake(stop: asyncio.Event, heartbeat: Heartbeat, poll_s: float) -> str:
    """Wait for the next watch poll: "stop", "mode" (the autopilot's heartbeat changed mode: an RTL is
    seen within its heartbeat period, not the poll interval) or "poll"."""
    heartbeat.mode_changed.clear()
    waits = [asyncio.ensure_future(stop.wait()), asyncio.ensure_future(heartbeat.mode_changed.wait())]
    try:
        await asyncio.wait(waits, timeout=poll_s, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for w in waits:
            w.cancel()
        await asyncio.gather(*waits, return_exceptions=True)
    if stop.is_set():
        return "stop"
    return "mode" if heartbeat.mode_changed.is_set() else "poll"


# ---------------------------------------------------------------- the messages


def taken_over(inserted: int, zones: tuple[str, ...], seconds: float) -> report.Report:
    return report.Report(
        f"{report.PREFIX}RTL rerouted round zones: {inserted} wp",
        f"RTL: the straight way home crossed {', '.join(zones)}; held, planned round them and uploaded "
        f"verified ({inserted} waypoints, then RTL), flying it in AUTO ({seconds:.1f} s from RTL seen). "
        "Any mode change hands the vehicle back to you",
        report.WARNING,
    )


def given_back(detail: str, zones: tuple[str, ...]) -> report.Report:
    return report.Report(
        f"{report.PREFIX}RTL STRAIGHT ACROSS A ZONE: take control",
        f"RTL not rerouted ({detail}); the vehicle is back in RTL, whose straight way home crosses "
        f"{', '.join(zones)}: take control",
        report.CRITICAL,
    )


# ---------------------------------------------------------------- the take-over


async def watch(conn: Connection, service: Any) -> tuple[str, report.Report] | None:
    """One watch poll: the take-over's outcome when the vehicle has just entered RTL, else None."""
    state = await read_flight_state(conn)
    entered = entered_rtl(service.memory.mode, state)
    service.memory.mode = state.mode
    if not entered:
        return None
    done = await take_over(conn, service, state)
    service.memory.mode = (await read_flight_state(conn)).mode  # AUTO, or RTL given back: no new edge
    return done


async def take_over(conn: Connection, service: Any, state: FlightState) -> tuple[str, report.Report] | None:
    """Reroute the RTL the vehicle has just entered when its straight way home crosses a zone
    (the module docstring): ("uploaded" or "failed", the report); None when it does not (or nothing is
    known to plan with)."""
    mem, config = service.memory, service.config
    if None in (mem.seen_fence, mem.home, mem.params, mem.seen_mission) or state.position is None:
        log.info("RTL seen: nothing read yet to check its way home against")
        return None
    if follows_mission(conn.autopilot.flavour is Flavour.PX4, mem.params):
        log.info("RTL seen: PX4 returns along the mission path (RTL_TYPE=2): left to the autopilot")
        return None
    world = inflight.world_of(mem.seen_fence, mem.home, mem.params, config)
    if world is None or not world.zones:
        return None
    rally_xy = rally_enu(mem.rally or [], mem.home)
    home_way = way_home(world, _enu(state, mem.home), rally_xy, includes_home(mem.params))
    if not home_way.blockers:
        log.info("RTL seen at %.0f m E, %.0f m N: the straight way home is clear", *home_way.here)
        return None
    t0 = time.monotonic()
    log.warning("RTL seen: its straight way home crosses %s: rerouting", ", ".join(home_way.blockers))
    try:
        limits = vehicle_limits(conn.autopilot, mem.params, config.limits)
    except LimitsError as exc:
        return await _give_back(conn, f"no limits: {exc}", home_way)
    buffer_m = corner_buffer_m(limits.kind, mem.params, limits.speed_ms)
    hold = hold_for(conn.autopilot, mem.params)
    circle_m = hold.loiter_radius_m + buffer_m
    planner = LegPlanner(world, limits.r1_m, limits.r2_m, config.planning.method, buffer_m)
    if not hold.stops and (blockers := disk_blockers(world, np.array([home_way.here]), circle_m)):
        why = f"the loiter circle is not clear: {'; '.join(blockers)}"
        return await _without_hold(conn, service, state, home_way, planner, limits, hold.auto, why)
    try:
        await _mode(conn, hold.mode)
        held = await _held(conn, hold)
    except LinkError as exc:
        return await _give_back(conn, f"could not hold the vehicle: {exc}", home_way)
    assert held.position is not None
    here = _enu(held, mem.home)
    start = np.array((here[0], here[1], held.position.rel_alt_m))
    return await _fly_home_from(conn, service, start, home_way, planner, limits, hold.auto, "", t0)


async def _fly_home_from(
    conn: Connection,
    service: Any,
    start: np.ndarray,
    home_way: WayHome,
    planner: LegPlanner,
    limits: VehicleLimits,
    auto: int,
    why_prefix: str,
    t0: float,
) -> tuple[str, report.Report]:
    """Plan the way home from `start` (east, north, up) at the return altitude, upload the mission with it
    appended, set the current item to its first waypoint and switch to `auto`; RTL given back on failure."""
    mem = service.memory
    z = return_settings(limits.kind, mem.params).z_from(float(start[2]))
    mid = planner(start, np.array((*home_way.destination, z)))
    if isinstance(mid, LegFailure) or not mid:
        why = mid.reason if isinstance(mid, LegFailure) else "the straight way is clear from there"
        return await _give_back(conn, f"{why_prefix}way home not planned: {why}", home_way)
    items, first = _with_return(mem.seen_mission, mid, conn, mem.home, limits)
    if (failure := await _upload(conn, service, items, home_way)) is not None:
        return failure
    try:
        await _set_current(conn, first)
        await _mode(conn, auto)
    except LinkError as exc:
        return await _give_back(conn, f"resuming at item {first}: {exc}", home_way)
    return "uploaded", taken_over(len(mid), home_way.blockers, time.monotonic() - t0)


async def _without_hold(
    conn: Connection,
    service: Any,
    state: FlightState,
    home_way: WayHome,
    planner: LegPlanner,
    limits: VehicleLimits,
    auto: int,
    no_circle: str,
) -> tuple[str, report.Report]:
    """A plane with no clear circle to hold on: left in RTL, which flies straight for home and no
    mission item while the upload is written; the way home is planned from where the plane will be
    when AUTO takes over (NO_HOLD_LEAD_S at its speed toward the RTL's destination), uploaded, then
    AUTO at its first waypoint. Handed back when that straight stretch, or twice it, meets a zone."""
    t0 = time.monotonic()
    assert state.position is not None
    here = np.array(home_way.here)
    # RTL turns the plane for its destination at once: it flies that way, at its speed, meanwhile
    heading = np.array(home_way.destination) - here
    velocity = heading / max(float(np.linalg.norm(heading)), 1.0) * float(np.linalg.norm(_velocity(state)))
    start, beyond = here + velocity * NO_HOLD_LEAD_S, here + velocity * 2 * NO_HOLD_LEAD_S
    world = planner.world
    if segments_break(world, here[None, :], beyond[None, :], world.clearance_m - TOLERANCE_M).any():
        return await _give_back(conn, f"{no_circle}; too near a zone to reroute without a hold", home_way)
    begin = np.array((start[0], start[1], state.position.rel_alt_m))
    done = await _fly_home_from(conn, service, begin, home_way, planner, limits, auto, f"{no_circle}; ", t0)
    if done[0] == "uploaded":
        log.info("RTL: no clear circle to hold on; rerouted without a hold (%.1f s)", time.monotonic() - t0)
    return done


async def _upload(
    conn: Connection, service: Any, items: list[MissionItem], home_way: WayHome
) -> tuple[str, report.Report] | None:
    """The mission with the way home, uploaded backed up and verified and remembered; the failure's
    outcome (RTL given back) or None."""
    mem, config = service.memory, service.config
    try:
        outcome = await upload_backed_up(conn, config, items, mem.seen_mission, mem.home, mem.seen_fence)
    except (LinkError, OSError) as exc:
        return await _give_back(conn, f"upload: {exc}", home_way)
    if outcome.status is not UploadStatus.UPLOADED:
        return await _give_back(conn, f"upload not verified: {outcome.detail}", home_way)
    mem.seen_mission = list(outcome.stored) or items
    mem.mission_id, mem.counts = outcome.mission_id, (len(mem.seen_mission), len(mem.seen_fence))
    mem.ours, mem.source, mem.seq_map = None, None, None  # no plan of the operator's mission now
    return None


def _with_return(
    mission: list[MissionItem], points: list, conn: Connection, home: GeoPoint, limits: VehicleLimits
) -> tuple[list[MissionItem], int]:
    """The vehicle's mission (as stored) with the planned waypoints and an RTL appended; the first one's seq."""
    out = list(mission)
    first = len(out)
    rel = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    for x, y, up in points:
        lat, lon = enu_to_horizontal(x, y, home)
        out.append(MissionItem(len(out), CMD_WAYPOINT, rel, (0, 0, 0, 0), float(lat), float(lon), float(up)))
    out.append(MissionItem(len(out), CMD_RTL, mavlink.MAV_FRAME_MISSION, (0, 0, 0, 0)))
    if (
        limits.kind is VehicleKind.ARDUPLANE
    ):  # the planned corners turned as ArduPlane turns them (corner_cut.py)
        home_first = from_vehicle(out, conn.autopilot, home)
        kept = {i: i for i in range(len(home_first)) if i < len(home_first) - len(points) - 1}
        turned = with_turn_acceptance(PlannedMission(home_first, (), kept), home, limits.tightest_turn_m)
        out = [
            replace(it, params=t.params) for it, t in zip(out, turned.items[len(turned.items) - len(out) :])
        ]
    return out, first


async def _give_back(conn: Connection, detail: str, home_way: WayHome) -> tuple[str, report.Report]:
    """RTL again (what the operator or the failsafe asked for) and the CRITICAL report."""
    if conn.autopilot.flavour is Flavour.PX4:
        mode = PX4_AUTO_RTL
    else:
        mode = PLANE_RTL if is_plane(conn.autopilot) else COPTER_RTL
    try:
        await _mode(conn, mode)
    except LinkError as exc:
        detail += f"; RTL not confirmed: {exc}"
    log.critical("RTL not rerouted: %s", detail)
    return "failed", given_back(detail, home_way.blockers)
