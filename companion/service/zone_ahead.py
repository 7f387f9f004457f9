"""The zone a flying vehicle is heading into when its route is not replanned, and when to say so again.

Whenever a change in flight leaves the route ahead as it is (an `[inflight]`
policy that defers or refuses, a mission that is not the service's, a hold
that is not safe, a replan that failed), the operator is told which zone the
route comes into, how far along the route and how soon at the vehicle's
ground speed: a CRITICAL STATUSTEXT at once, and again as the vehicle closes
in (each time-to-zone mark passed, or the distance halved), until the route
ahead is clear or the vehicle is on the ground.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from companion.geo.fence_items import FenceZone
from companion.geo.fence_world import FenceWorld
from companion.geo.geodesy import GeoPoint, horizontal_to_enu
from companion.geo.track import zone_distances
from companion.mavlink.connection import Connection
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.items import MissionItem
from companion.service import inflight, report
from companion.service.config import ServiceConfig
from companion.service.flight_state import FlightState, read_flight_state
from companion.service.route_ahead import TOLERANCE_M, route_ahead, sampled
from companion.transfer.vehicle_form import from_vehicle, has_home_item

log = logging.getLogger("geoplan.service")

MARKS_S = (120.0, 60.0, 30.0, 15.0, 10.0, 5.0)  # time to the zone at which the warning is repeated
MOVING_MPS = 0.5  # slower than this the time to the zone is not given


@dataclass(frozen=True)
class ZoneAhead:
    """The first zone the route ahead comes within the clearance of."""

    index: int  # in FenceWorld.zones
    zone: FenceZone
    distance_m: float  # along the route, from the vehicle to the first point within the clearance
    speed_mps: float  # the vehicle's ground speed when measured

    @property
    def time_s(self) -> float | None:
        return self.distance_m / self.speed_mps if self.speed_mps >= MOVING_MPS else None

    def short_name(self) -> str:
        z = self.zone
        return "fence radius" if z.is_home_circle else f"{z.kind} seq {z.first_seq}"

    def when(self) -> str:
        t = self.time_s
        return (
            f"{self.distance_m:.0f} m, {t:.0f} s" if t is not None else f"{self.distance_m:.0f} m, hovering"
        )

    def warning(self, why_not: str) -> report.Report:
        """The CRITICAL STATUSTEXT (under 50 characters) and the log line saying why it is not avoided."""
        t = self.time_s
        soon = f"{t:.0f} s at {self.speed_mps:.1f} m/s" if t is not None else "the vehicle is not moving"
        return report.Report(
            f"{report.PREFIX}ZONE AHEAD {self.short_name()}: {self.when()}",
            f"the route ahead comes within the clearance of {self.zone.describe()} in {self.distance_m:.0f} m "
            f"along the route ({soon}); not avoided: {why_not}",
            report.CRITICAL,
        )


def first_zone_ahead(
    world: FenceWorld, route_enu: np.ndarray, speed_mps: float, clearance_m: float | None = None
) -> ZoneAhead | None:
    """The zone whose clearance (the world's, less the planner's tolerance) the polyline `route_enu`
    (starting at the vehicle) enters first, measured along the route; None when it keeps it throughout."""
    if not world.zones or len(route_enu) == 0:
        return None
    pts = sampled(np.asarray(route_enu, dtype=float)[:, :2])
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    need = (world.clearance_m if clearance_m is None else clearance_m) - TOLERANCE_M
    inside = zone_distances(world, pts) < need
    best: ZoneAhead | None = None
    for i, row in enumerate(inside):
        if row.any():
            d = float(along[int(np.argmax(row))])
            if best is None or d < best.distance_m:
                best = ZoneAhead(i, world.zones[i], d, speed_mps)
    return best


def zone_ahead_of(
    state: FlightState,
    mission: Sequence[MissionItem],
    autopilot: Autopilot,
    world: FenceWorld,
    home: GeoPoint,
) -> ZoneAhead | None:
    """The first zone on the route the vehicle flies from where it is (its current item and on, in the
    vehicle's stored `mission`), or None: clear, or no position or current item to judge by."""
    if state.position is None or state.mission is None:
        return None
    p = state.position
    e, n = horizontal_to_enu(p.lat_deg, p.lon_deg, home)
    home_first = from_vehicle(list(mission), autopilot, home)
    current = state.mission.seq + (0 if has_home_item(autopilot) else 1)
    ahead = route_ahead(home_first, current, (float(e), float(n)), home)
    return first_zone_ahead(world, ahead, math.hypot(p.vn_mps, p.ve_mps))


def _mark(found: ZoneAhead) -> int:
    """How many of the time marks the vehicle is within (0 when it is not moving)."""
    t = found.time_s
    return 0 if t is None else sum(1 for m in MARKS_S if t <= m)


def due(last: ZoneAhead | None, now: ZoneAhead) -> bool:
    """Whether `now` is to be said again after `last` was: another zone, a time mark passed, or half
    the distance flown (at least 20 m of it)."""
    if last is None or last.index != now.index or last.zone != now.zone:
        return True
    if _mark(now) > _mark(last):
        return True
    return now.distance_m <= last.distance_m / 2 and last.distance_m - now.distance_m >= 20.0


@dataclass
class ZoneWatch:
    """A route left as it is after a change in flight: the zones it is judged against, why it was not
    replanned, and what was last said (`Service` checks it every poll while the vehicle flies)."""

    world: FenceWorld
    why_not: str
    last: ZoneAhead | None = None


def watch_for(rep: report.Report, mem: Any, config: ServiceConfig) -> ZoneWatch | None:
    """The watch after a change that left the route as it was and said so with a WARNING or worse (a
    NOTICE says the route was found clear); `mem` is the service's memory (its fence, home, parameters)."""
    if rep.severity > report.WARNING or None in (mem.seen_fence, mem.home, mem.params):
        return None
    world = inflight.world_of(mem.seen_fence, mem.home, mem.params, config)
    return ZoneWatch(world, rep.log) if world is not None and world.zones else None


async def warn(
    conn: Connection, watch: ZoneWatch, mission: list[MissionItem], home: GeoPoint
) -> ZoneWatch | None:
    """Tell the operator the zone the route ahead comes into, at once and again as the vehicle closes in
    (`due`); the watch, or None once the vehicle is on the ground or the route ahead is clear."""
    try:
        state = await read_flight_state(conn)
    except LinkError:
        return watch  # asked again next poll
    if not state.airborne:
        return None
    found = zone_ahead_of(state, mission, conn.autopilot, watch.world, home)
    if found is None:
        if state.position is None or state.mission is None:
            return watch  # nothing to judge by yet
        if watch.last is not None:
            log.info("the route ahead is clear of the zones again (%s)", state.describe())
        return None
    if due(watch.last, found):
        rep = found.warning(watch.why_not)
        log.critical("%s", rep.log)
        try:
            conn.telemetry.send_statustext(rep.text, rep.severity)
        except Exception as exc:  # reporting must not end the watch
            log.warning("could not send STATUSTEXT: %s", exc)
        watch.last = found
    return watch
