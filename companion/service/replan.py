"""In flight, `[inflight] policy = "replan"`: hold, replan from where the vehicle is, upload, set the item, resume.

For an ArduCopter in AUTO flying the service's own plan (`can_replan`):

1. hold: BRAKE, and wait until the copter has stopped; the vehicle never
   flies toward a half-written item (ArduPilot writes an upload in place);
2. read the held position and MISSION_CURRENT again; a vehicle inside a zone
   or its margin stays held (CRITICAL);
3. the continuation: the current item mapped back to the operator's mission
   through the previous plan's seq_map (the first operator item at or after
   it); the operator's mission gets a waypoint at the held position just
   before it, so every item already flown stays and the first leg is planned
   from the vehicle to the continuation;
4. upload verified, MAV_CMD_DO_SET_MISSION_CURRENT to the first item after
   the held position, confirmed from MISSION_CURRENT, then AUTO again.

Any failure leaves the copter in BRAKE (commanded again) with a CRITICAL
STATUSTEXT: never a half mission flown. Anything else (a plane, PX4, another
mode, no previous plan) is deferred as with "defer".
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.command_ids import CMD_DO_JUMP
from companion.mavlink.commands import command_long
from companion.mavlink.connection import Connection
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionType
from companion.service import inflight, report
from companion.service.flight_state import COPTER_AUTO, FlightState, is_plane, read_flight_state
from companion.transfer.compare import plans_equal
from companion.transfer.verified import UploadStatus, upload_verified

log = logging.getLogger("geoplan.service")

COPTER_BRAKE = 17
STOPPED_MPS = 0.5


def can_replan(state: FlightState, autopilot: Autopilot, seq_map: dict[int, int] | None) -> bool:
    return (
        autopilot.flavour is Flavour.ARDUPILOT
        and not is_plane(autopilot)
        and state.auto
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


async def _mode(conn: Connection, custom_mode: int) -> None:
    ap = conn.autopilot
    await command_long(
        conn.link,
        (ap.system_id, ap.component_id),
        mavlink.MAV_CMD_DO_SET_MODE,
        (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode),
    )


async def _set_current(conn: Connection, seq: int, timeout_s: float = 5.0) -> None:
    ap = conn.autopilot
    await command_long(
        conn.link, (ap.system_id, ap.component_id), mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, (seq,)
    )
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if (await conn.telemetry.mission_current(timeout_s=2.0, fresh=True)).seq == seq:
            return
    raise LinkError(inflight.Verdict.REFUSE, f"MISSION_CURRENT did not confirm item {seq}")


async def _held(conn: Connection, timeout_s: float = 15.0) -> FlightState:
    deadline = time.monotonic() + timeout_s
    while True:
        state = await read_flight_state(conn)
        p = state.position
        if p is not None and math.hypot(p.vn_mps, p.ve_mps) < STOPPED_MPS:
            return state
        if time.monotonic() > deadline:
            raise LinkError(inflight.Verdict.REFUSE, "the vehicle did not stop in BRAKE")
        await asyncio.sleep(0.2)


def failed(detail: str) -> report.Report:
    return report.Report(
        f"{report.PREFIX}IN-FLIGHT REPLAN FAILED: holding (BRAKE)",
        f"in-flight replan failed: {detail}; the copter is held in BRAKE: take control, check the mission",
        report.CRITICAL,
    )


def replanned(seq: int, orig: int, reaction_s: float, inserted: int) -> report.Report:
    return report.Report(
        f"{report.PREFIX}replanned in flight, resuming at item {seq}",
        f"replanned in flight from the held position: {inserted} waypoints added, resuming at item {seq} "
        f"toward the operator's item {orig} ({reaction_s:.1f} s from the change)",
        report.NOTICE,
    )


async def attempt(
    conn: Connection, snap, state: FlightState, decision: inflight.Decision, service, planned, plan_vehicle
):
    """("uploaded" or "failed", report, planned) of an in-flight replan, or None when there is none to make
    (not "replan", not deferred, or `can_replan` says no: the caller defers). `snap` is the pass's Snapshot,
    `planned` its plan from the operator's mission, `service` the Service (its memory's `ours`, `seq_map`...
    updated on success), `plan_vehicle(snap, config, source)` plans a mission (raises PlanRefused)."""
    memory, config = service.memory, service.config
    if decision.verdict is not inflight.Verdict.DEFER or decision.in_zone or planned is None:
        return None  # on the ground (nothing to do here), refused, or inside a zone: held, CRITICAL
    if config.inflight.policy != "replan":
        return None
    if not can_replan(state, conn.autopilot, memory.seq_map) or memory.source is None:
        return None
    if memory.ours is None or not plans_equal(memory.ours, snap.mission, MissionType.MISSION, snap.autopilot):
        return None  # the vehicle flies a mission that is not our plan: its items mean nothing to seq_map
    t0 = time.monotonic()
    ok, rep, got = await _run(conn, snap, memory, config, lambda src: plan_vehicle(snap, config, src), t0)
    return ("uploaded" if ok else "failed"), rep, got or planned


async def _run(conn: Connection, snap, memory, config, plan_fn, t_change: float):
    try:
        await _mode(conn, COPTER_BRAKE)
        held = await _held(conn)
    except LinkError as exc:
        return False, await _safe(conn, f"could not hold the vehicle: {exc}"), None
    assert held.position is not None and held.mission is not None
    world = inflight.world_of(snap.fence, snap.home, snap.params, config)
    zone = inflight.inside_zone(held, world, snap.home) if world is not None else None
    if zone is not None:
        return False, inflight.in_zone(zone, held), None
    source, seq_map = memory.source, memory.seq_map
    c = continuation(source, seq_map, held.mission.seq)
    if c is None:
        return False, await _safe(conn, f"item {held.mission.seq} is past the operator's last waypoint"), None
    p = held.position
    new_source = with_vehicle_waypoint(source, c, p.lat_deg, p.lon_deg, p.rel_alt_m)
    try:
        planned = await asyncio.to_thread(plan_fn, new_source)
    except Exception as exc:  # PlanRefused or a planner error: nothing sent, the vehicle held
        return False, await _safe(conn, f"not planned from the vehicle: {exc}"), None
    resume = planned.mission.seq_map[c] + 1  # the first item after the held position
    items = planned.items_for(snap.autopilot)
    try:
        outcome = await upload_verified(
            conn.mission,
            items,
            backup_dir=config.backup.dir,
            original=snap.mission,
            home=snap.home,
            fence=snap.fence,
            config=config.upload,
            keep_backups=config.backup.keep,
        )
    except (LinkError, OSError) as exc:
        return False, await _safe(conn, f"upload: {exc}"), planned
    if outcome.status is not UploadStatus.UPLOADED:
        return False, await _safe(conn, f"upload not verified: {outcome.detail}"), planned
    memory.ours, memory.seen_mission = items, list(outcome.stored) or items
    memory.mission_id = outcome.mission_id
    memory.seq_map = {o: planned.mission.seq_map[o if o < c else o + 1] for o in seq_map}
    try:
        await _set_current(conn, resume)
        await _mode(conn, COPTER_AUTO)
    except LinkError as exc:
        return False, await _safe(conn, f"resuming at item {resume}: {exc}"), planned
    rep = replanned(resume, c, time.monotonic() - t_change, planned.summary.inserted)
    return True, rep, planned


async def _safe(conn: Connection, detail: str) -> report.Report:
    """BRAKE again (best effort) and the CRITICAL report."""
    try:
        await _mode(conn, COPTER_BRAKE)
    except LinkError as exc:
        detail += f"; BRAKE not confirmed: {exc}"
    log.critical("in-flight replan failed: %s", detail)
    return failed(detail)
