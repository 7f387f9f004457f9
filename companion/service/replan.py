"""In flight, `[inflight] policy = "replan"`: a fence changed under a vehicle flying the service's plan.

`react` runs as soon as the watch has downloaded the new fence, before the
service's full read of the vehicle, so that the vehicle is held early:

1. the route ahead (companion/service/route_ahead.py) against the zones the
   new fence adds: clear of their margin plus the corner buffer, nothing is
   touched (the current item stays), a NOTICE says so and the operator's
   mission is replanned once the vehicle has landed;
2. otherwise hold: an ArduCopter in BRAKE, waiting until it has stopped; an
   ArduPlane in LOITER round where it is; PX4 in AUTO.LOITER (a multicopter
   brakes to a stop, a fixed wing circles NAV_LOITER_RAD). A plane is held
   only when its loiter circle (grown by its corner buffer) keeps the margin
   from every zone. Held, the vehicle never flies toward a half-written item
   (ArduPilot writes an upload in place; PX4 keeps the item number, not the
   item, across an upload);
3. the fence and mission read again (parameters and home are the last full
   read's: a full parameter download takes tens of seconds on a lossy link),
   then the continuation: the current item mapped back to the
   operator's mission through the previous plan's seq_map (the first operator
   item at or after it); the operator's mission gets a waypoint at the held
   position just before it, so every item already flown stays and the first
   leg is planned from the vehicle to the continuation;
4. upload verified, MAV_CMD_DO_SET_MISSION_CURRENT (the copter: the item after
   its held position; the plane: the held position, the centre of its loiter),
   confirmed from MISSION_CURRENT, then AUTO again.

An armed vehicle that is not in AUTO (GUIDED, LOITER, a manual mode) is not
held and keeps its mode: the mission is replanned from where it is and the
current item set to the waypoint there, so that AUTO resumes on the new route.

Any failure leaves the vehicle held (BRAKE or LOITER, commanded again) with a
CRITICAL STATUSTEXT: never a half mission flown. Anything else (no previous
plan, a vehicle inside a zone) goes through the service's pass, which defers
it as "defer" does. Item numbers are the vehicle's on the link (PX4 counts
from its first item) and home-first in plans and seq_map.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.fence_world import FenceWorld
from companion.geo.geodesy import GeoPoint, horizontal_to_enu
from companion.mavlink.command_ids import CMD_DO_JUMP
from companion.mavlink.commands import CommandError, CommandResult, command_long
from companion.mavlink.connection import Connection
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import Download, MissionType
from companion.planning.corner_cut import corner_buffer_m
from companion.planning.leg_planner import vehicle_limits
from companion.planning.limits import LimitsError
from companion.service import inflight, own_uploads, report
from companion.service.flight_state import COPTER_AUTO, PLANE_AUTO, FlightState, is_plane, read_flight_state
from companion.service.route_ahead import clear_of, disk_blockers, disk_clear, new_zones, route_ahead
from companion.service.snapshot import read_plans
from companion.transfer.compare import plans_equal
from companion.transfer.vehicle_form import from_vehicle, has_home_item
from companion.transfer.verified import UploadOutcome, UploadStatus, upload_verified

log = logging.getLogger("geoplan.service")

COPTER_BRAKE, PLANE_LOITER = 17, 12
PX4_AUTO_LOITER, PX4_AUTO_MISSION = (4 << 16) | (3 << 24), (4 << 16) | (4 << 24)  # custom_mode: main, sub
STOPPED_MPS = 0.5
PLANE_LEAD_S = (
    4.0  # flight (simulated or real seconds) between the hold's decision and the LOITER taking hold
)
DEFAULT_LOITER_RAD_M = 60.0
COMMAND_RETRIES = 10  # a mode or current-item command is idempotent: on a lossy link, ask until it lands
# each after the link's transfer step timeout (`connection.transfer_timeout_s`): a lost LOITER costs a
# plane that much flight beyond PLANE_LEAD_S


@dataclass(frozen=True)
class Hold:
    """How this vehicle is held while its mission is rewritten."""

    mode: int
    auto: int
    name: str
    loiter_radius_m: float  # 0: stops where it is (copter)
    commands: bool = True  # False: armed but not in AUTO; the mode is left as it is

    @property
    def stops(self) -> bool:
        return self.loiter_radius_m == 0.0


def as_it_is(state: FlightState) -> Hold:
    """An armed vehicle not flying its mission (GUIDED, LOITER, manual...): nothing to hold, no mode change."""
    return Hold(-1, -1, state.mode, 0.0, commands=False)


def hold_for(autopilot: Autopilot, params: dict[str, float]) -> Hold:
    """ArduCopter BRAKE, ArduPlane LOITER, PX4 AUTO.LOITER (a multicopter brakes to a stop there, a fixed
    wing circles NAV_LOITER_RAD round where it is)."""
    if autopilot.flavour is Flavour.PX4:
        radius = abs(params.get("NAV_LOITER_RAD", 80.0)) if is_plane(autopilot) else 0.0
        return Hold(PX4_AUTO_LOITER, PX4_AUTO_MISSION, "AUTO.LOITER", radius)
    if is_plane(autopilot):
        radius = abs(params.get("WP_LOITER_RAD", DEFAULT_LOITER_RAD_M)) or DEFAULT_LOITER_RAD_M
        return Hold(PLANE_LOITER, PLANE_AUTO, "LOITER", radius)
    return Hold(COPTER_BRAKE, COPTER_AUTO, "BRAKE", 0.0)


def can_replan(state: FlightState, autopilot: Autopilot, seq_map: dict[int, int] | None) -> bool:
    return (
        autopilot.flavour in (Flavour.ARDUPILOT, Flavour.PX4)
        and state.airborne
        and state.mission is not None
        and state.position is not None
        and bool(seq_map)
    )


def continuation(source: list[MissionItem], seq_map: dict[int, int], current: int) -> int | None:
    """The operator's item the vehicle's current item leads to (the first position item at or after it)."""
    later = [o for o, n in seq_map.items() if n >= current and o < len(source) and source[o].is_position]
    return min(later) if later else None


def with_vehicle_waypoint(source: list[MissionItem], c: int, lat: float, lon: float, rel_alt: float):
    """`source` with a waypoint at the vehicle before item `c`; later items and DO_JUMP targets shift by one."""
    wp = MissionItem(
        c,
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        (0, 0, 0, 0),
        lat,
        lon,
        rel_alt,
    )
    out = list(source[:c]) + [wp]
    for it in source[c:]:
        it = it.with_seq(it.seq + 1)
        if it.command == CMD_DO_JUMP and it.params[0] >= c:
            it = replace(it, params=(it.params[0] + 1, *it.params[1:]))
        out.append(it)
    for k, it in enumerate(source[:c]):
        if it.command == CMD_DO_JUMP and it.params[0] >= c:
            out[k] = replace(it, params=(it.params[0] + 1, *it.params[1:]))
    return out


def _home_offset(autopilot: Autopilot) -> int:
    """What to add to the vehicle's item numbers for the home-first numbering plans and seq_map use."""
    return 0 if has_home_item(autopilot) else 1


def _enu(state: FlightState, home: GeoPoint) -> np.ndarray:
    assert state.position is not None
    e, n = horizontal_to_enu(state.position.lat_deg, state.position.lon_deg, home)
    return np.array([float(e), float(n)])


def _velocity(state: FlightState) -> np.ndarray:
    assert state.position is not None
    return np.array([state.position.ve_mps, state.position.vn_mps])


# ---------------------------------------------------------------- the messages


def failed(detail: str, hold: Hold) -> report.Report:
    return report.Report(
        f"{report.PREFIX}IN-FLIGHT REPLAN FAILED: {'holding' if hold.commands else 'in'} ({hold.name})",
        f"in-flight replan failed: {detail}; the vehicle is {'held ' if hold.commands else ''}in {hold.name}: "
        "take control, check the mission",
        report.CRITICAL,
    )


def replanned(seq: int, orig: int, reaction_s: float, inserted: int) -> report.Report:
    return report.Report(
        f"{report.PREFIX}replanned in flight, resuming at item {seq}",
        f"replanned in flight from the held position: {inserted} waypoints added, resuming at item {seq} "
        f"toward the operator's item {orig} ({reaction_s:.1f} s from the change)",
        report.NOTICE,
    )


def route_kept(zones: int) -> report.Report:
    return report.Report(
        f"{report.PREFIX}new fence clear of route: mission kept",
        f"fence changed in flight: the route ahead keeps the margin from the {zones} new zone(s); the mission "
        "and its current item are untouched; geoplan replans once the vehicle has landed or disarmed",
        report.NOTICE,
    )


def no_hold(detail: str) -> report.Report:
    return report.Report(
        f"{report.PREFIX}ZONE ON ROUTE, CANNOT HOLD: not replanned",
        f"a new fence zone lies on the route ahead, but {detail}: nothing uploaded, the mission on the vehicle "
        "is untouched; take control; the autopilot's fence action stays in charge",
        report.CRITICAL,
    )


# ---------------------------------------------------------------- the commands


async def upload_backed_up(
    conn: Connection,
    config: Any,
    items: list[MissionItem],
    original: list[MissionItem],
    home: GeoPoint,
    fence: list[MissionItem],
) -> UploadOutcome:
    """`items` uploaded and verified, the vehicle's `original` backed up first, as the config says."""
    return await upload_verified(
        conn.mission,
        items,
        backup_dir=config.backup.dir,
        original=original,
        home=home,
        fence=fence,
        config=config.upload,
        keep_backups=config.backup.keep,
    )


async def _mode(conn: Connection, custom_mode: int) -> None:
    """MAV_CMD_DO_SET_MODE: ArduPilot's mode number, or PX4's main and sub mode (custom_mode's bytes 2, 3)."""
    ap = conn.autopilot
    if ap.flavour is Flavour.PX4:
        params: tuple[float, ...] = (
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            (custom_mode >> 16) & 0xFF,
            (custom_mode >> 24) & 0xFF,
        )
    else:
        params = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)
    await command_long(
        conn.link,
        (ap.system_id, ap.component_id),
        mavlink.MAV_CMD_DO_SET_MODE,
        params,
        timeout_s=conn.mission.config.timeout_s,
        retries=COMMAND_RETRIES,
    )


async def _set_current(conn: Connection, seq: int, timeout_s: float = 10.0) -> None:
    """MAV_CMD_DO_SET_MISSION_CURRENT (MISSION_SET_CURRENT where the command is not supported), confirmed
    from MISSION_CURRENT."""
    ap = conn.autopilot
    try:
        await command_long(
            conn.link,
            (ap.system_id, ap.component_id),
            mavlink.MAV_CMD_DO_SET_MISSION_CURRENT,
            (seq,),
            timeout_s=conn.mission.config.timeout_s,
            retries=COMMAND_RETRIES,
        )
        unacked = None
    except CommandError as exc:
        if exc.result is not CommandResult.UNSUPPORTED:
            raise
        # PX4: the message, which has no ack, sent again until MISSION_CURRENT shows it taken
        unacked = conn.link.mav.mission_set_current_encode(ap.system_id, ap.component_id, seq)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if unacked is not None:
            conn.link.send(unacked)
        try:
            if (await conn.telemetry.mission_current(timeout_s=1.0, fresh=True)).seq == seq:
                return
        except LinkError:
            continue  # lost on a lossy link: asked again
    raise LinkError(inflight.Verdict.REFUSE, f"MISSION_CURRENT did not confirm item {seq}")


async def _full_state(conn: Connection, reads: int = 3) -> FlightState:
    """The flight state with its mission item and position, read again (up to `reads` times) while a
    lossy link leaves either out."""
    state = await read_flight_state(conn)
    for _ in range(reads - 1):
        if not state.armed or (state.mission is not None and state.position is not None):
            break
        state = await read_flight_state(conn)
    return state


async def _held(conn: Connection, hold: Hold, timeout_s: float = 15.0) -> FlightState:
    """The flight state once held (with its mission item and position): a copter stopped, a plane
    (circling) at once."""
    deadline = time.monotonic() + timeout_s
    while True:
        state = await read_flight_state(conn)
        p = state.position
        moving = hold.commands and hold.stops and math.hypot(p.vn_mps, p.ve_mps) >= STOPPED_MPS if p else True
        if p is not None and state.mission is not None and not moving:
            return state
        if time.monotonic() > deadline:
            what = (
                "did not stop" if p is not None and state.mission is not None else "sent no position or item"
            )
            raise LinkError(inflight.Verdict.REFUSE, f"the vehicle {what} in {hold.name}")
        await asyncio.sleep(0.2)


async def _safe(conn: Connection, hold: Hold, detail: str) -> report.Report:
    """Hold again (best effort) and the CRITICAL report."""
    try:
        if hold.commands:
            await _mode(conn, hold.mode)
    except LinkError as exc:
        detail += f"; {hold.name} not confirmed: {exc}"
    log.critical("in-flight replan failed: %s", detail)
    return failed(detail, hold)


# ---------------------------------------------------------------- the reaction

Outcome = tuple[str, report.Report, Any]  # (PassStatus value, report, Planned or None)


def _passed_on(why: str) -> None:
    """No in-flight reaction: the service's pass handles the change (and defers it in flight)."""
    log.info("in-flight replan not applicable: %s; the service's pass decides", why)
    return None


async def react(conn: Connection, service: Any, why: str, plan_vehicle: Callable):
    """The in-flight reaction to a new fence (`Outcome`), or None when the service's pass is to handle it.

    `service` is the Service (its memory: `new_fence`, `seen_fence`, `ours`, `source`, `seq_map`, `home`,
    `params`, updated here); `plan_vehicle(snap, config, source)`
    plans a mission (raises PlanRefused)."""
    mem, config = service.memory, service.config
    if config.inflight.policy != "replan" or "new fence" not in why or "new mission" in why:
        return None
    if None in (mem.new_fence, mem.home, mem.params, mem.ours, mem.source, mem.seen_mission):
        return _passed_on("no plan of the service's to replan from")
    try:
        state = await _full_state(conn)
    except LinkError as exc:
        return _passed_on(f"flight state not read: {exc}")
    if not can_replan(state, conn.autopilot, mem.seq_map):
        return _passed_on(f"not replanned in flight from this state ({state.describe()})")
    if not plans_equal(mem.ours, mem.seen_mission, MissionType.MISSION, conn.autopilot):
        return _passed_on("the vehicle flies a mission that is not the service's plan")
    world = inflight.world_of(mem.new_fence, mem.home, mem.params, config)
    if world is None:
        return _passed_on("the new fence is not valid")  # the pass refuses it and says why
    zone = inflight.inside_zone(state, world, mem.home)
    if zone is not None:  # told at once; nothing uploaded; replanned once landed
        mem.seen_fence, mem.fence_id, mem.deferred = list(mem.new_fence), mem.new_fence_id, why
        return "deferred", inflight.in_zone(zone, state), None
    try:
        limits = vehicle_limits(conn.autopilot, mem.params, config.limits)
    except LimitsError as exc:
        return _passed_on(f"no limits: {exc}")
    buffer_m = corner_buffer_m(limits.kind, mem.params, limits.speed_ms)
    added = new_zones(world, inflight.world_of(mem.seen_fence or [], mem.home, mem.params, config))
    here = _enu(state, mem.home)
    assert state.mission is not None
    home_first = from_vehicle(mem.seen_mission, conn.autopilot, mem.home)
    ahead = route_ahead(home_first, state.mission.seq + _home_offset(conn.autopilot), here, mem.home)
    # From here on the new fence is known: the watch does not react to it again; the operator's
    # mission is replanned round it once the vehicle has landed, unless the replan below does it now.
    mem.seen_fence, mem.fence_id, mem.deferred = list(mem.new_fence), mem.new_fence_id, why
    if clear_of(added, ahead, world.clearance_m + buffer_m):
        log.info("fence changed in flight: the route ahead (%d points) is clear of the new zones", len(ahead))
        return "deferred", route_kept(len(added.zones)), None
    hold = hold_for(conn.autopilot, mem.params) if state.auto else as_it_is(state)
    if hold.commands and not hold.stops:
        reach = np.vstack([here, here + _velocity(state) * PLANE_LEAD_S])
        if blockers := disk_blockers(world, reach, hold.loiter_radius_m + buffer_m):
            where = f"at {here[0]:.0f} m E, {here[1]:.0f} m N of home"
            return (
                "refused",
                no_hold(
                    f"the {hold.loiter_radius_m:.0f} m loiter circle {where} is not clear: {'; '.join(blockers)}"
                ),
                None,
            )
    t0 = time.monotonic()
    return await _replan(conn, service, hold, world, buffer_m, t0, plan_vehicle)


async def _replan(
    conn: Connection,
    service: Any,
    hold: Hold,
    world: FenceWorld,
    buffer_m: float,
    t0: float,
    plan_vehicle,
):
    mem, config = service.memory, service.config
    try:
        if hold.commands:
            await _mode(conn, hold.mode)
    except LinkError as exc:
        return "failed", await _safe(conn, hold, f"could not hold the vehicle: {exc}"), None
    # the plans are read while the vehicle comes to a stop: on a lossy link each takes seconds
    stopping = asyncio.ensure_future(_held(conn, hold))
    try:
        snap = await read_plans(conn, mem.params, mem.home, Download(list(mem.seen_fence), mem.fence_id))
    except LinkError as exc:
        stopping.cancel()
        await asyncio.gather(stopping, return_exceptions=True)
        return "failed", await _safe(conn, hold, f"could not read the fence and mission: {exc}"), None
    try:
        held = await stopping
    except LinkError as exc:
        return "failed", await _safe(conn, hold, f"could not hold the vehicle: {exc}"), None
    assert held.position is not None and held.mission is not None
    mem.seen_fence, mem.fence_id = list(snap.fence), snap.fence_id
    mem.home, mem.params, mem.counts = snap.home, snap.params, (len(snap.mission), len(snap.fence))
    world = inflight.world_of(snap.fence, snap.home, snap.params, config) or world
    zone = inflight.inside_zone(held, world, snap.home)
    if zone is not None:
        return "deferred", inflight.in_zone(zone, held), None
    if (
        hold.commands
        and not hold.stops
        and not disk_clear(world, _enu(held, snap.home)[None, :], hold.loiter_radius_m + buffer_m)
    ):
        return (
            "failed",
            await _safe(conn, hold, "the loiter circle where the plane is held is not clear"),
            None,
        )
    source, seq_map = mem.source, mem.seq_map
    off = _home_offset(
        conn.autopilot
    )  # MISSION_CURRENT counts from the first item on PX4, from home on ArduPilot
    c = continuation(source, seq_map, held.mission.seq + off)
    if c is None:
        return (
            "failed",
            await _safe(conn, hold, f"item {held.mission.seq} is past the operator's last waypoint"),
            None,
        )
    p = held.position
    new_source = with_vehicle_waypoint(source, c, p.lat_deg, p.lon_deg, p.rel_alt_m)
    try:
        planned = await asyncio.to_thread(plan_vehicle, snap, config, new_source)
    except Exception as exc:  # PlanRefused or a planner error: nothing sent, the vehicle held
        return "failed", await _safe(conn, hold, f"not planned from the vehicle: {exc}"), None
    at_vehicle = planned.mission.seq_map[c]
    resume = (
        at_vehicle + 1 if hold.commands and hold.stops else at_vehicle
    ) - off  # else it may have moved on
    items = planned.items_for(snap.autopilot)
    try:
        outcome = await upload_backed_up(conn, config, items, snap.mission, snap.home, snap.fence)
    except (LinkError, OSError) as exc:
        return "failed", await _safe(conn, hold, f"upload: {exc}"), planned
    if outcome.status is not UploadStatus.UPLOADED:
        return "failed", await _safe(conn, hold, f"upload not verified: {outcome.detail}"), planned
    mem.ours, mem.seen_mission = items, list(outcome.stored) or items
    mem.mission_id = outcome.mission_id
    mem.seq_map = {o: planned.mission.seq_map[o if o < c else o + 1] for o in seq_map}
    mem.deferred = None
    own_uploads.remember(mem, items, source)  # ours, planned from the operator's mission
    try:
        await _set_current(conn, resume)
        if hold.commands:
            await _mode(conn, hold.auto)
    except LinkError as exc:
        return "failed", await _safe(conn, hold, f"resuming at item {resume}: {exc}"), planned
    return "uploaded", replanned(resume, c, time.monotonic() - t0, planned.summary.inserted), planned
