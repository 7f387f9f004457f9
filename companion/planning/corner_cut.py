"""How far inside a corner each autopilot flies, and the extra clearance the planned path keeps for it.

An autopilot does not fly through a waypoint: it counts it reached early
and rounds the corner inside it, towards the obstacle the corner goes round.
The planner's path keeps the fence's clearance at its corners, so the path
is planned with this buffer on top, and the flown track keeps the margin.
The rules are fitted to corners flown on the real autopilots' SITL (turns
of 15 to 135 degrees, docs/limits.md "Corners as flown"):

- ArduCopter (S-curve waypoint navigation): the track passes every corner
  within WPNAV_RADIUS (WP_RADIUS_M on 4.7+) of the waypoint and its inward
  cut stayed under 0.85 of it at every turn angle (1.7 m for 2 m at 10 m/s;
  sharper turns are flown slower and cut less): the buffer is that radius.
- ArduPlane (L1): 0.3 of its L1 distance, see `plane_buffer_m`; its planned
  waypoints carry the acceptance radius of their turn (`with_turn_acceptance`).
- PX4 multicopter (trajectory generator, NAV_ACC_RAD): see `px4_multicopter_buffer_m`.
- PX4 fixed wing (NPFG): see `px4_fixed_wing_buffer_m`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from companion.geo.geodesy import GeoPoint, horizontal_to_enu
from companion.mavlink.command_ids import CMD_WAYPOINT
from companion.planning.limits import VehicleKind
from companion.planning.mission import PlannedMission

log = logging.getLogger("geoplan.plan")


def _param(params: Mapping[str, float], *names_scales: tuple[str, float]) -> float | None:
    for name, scale in names_scales:
        value = params.get(name)
        if value is not None and math.isfinite(float(value)):
            return abs(float(value)) * scale
    return None


def copter_buffer_m(params: Mapping[str, float]) -> float:
    """ArduCopter: the waypoint radius (WP_RADIUS_M [m] on 4.7+, WPNAV_RADIUS [cm] before)."""
    radius = _param(params, ("WP_RADIUS_M", 1.0), ("WPNAV_RADIUS", 0.01))
    return radius if radius is not None else 2.0  # ArduCopter's default, 200 cm


def corner_buffer_m(kind: VehicleKind, params: Mapping[str, float], speed_ms: float) -> float:
    """The extra clearance the path keeps so that the flown corners keep the fence's."""
    if kind is VehicleKind.ARDUCOPTER:
        return copter_buffer_m(params)
    if kind is VehicleKind.ARDUPLANE:
        return plane_buffer_m(params, speed_ms)
    if kind is VehicleKind.PX4_MULTICOPTER:
        return px4_multicopter_buffer_m(params)
    return px4_fixed_wing_buffer_m(params)


def px4_multicopter_buffer_m(params: Mapping[str, float]) -> float:
    """PX4 multicopter: the acceptance radius NAV_ACC_RAD [m] (PX4's default 2 m when absent).

    Measured on the SIH quad X at 10 m/s (bench/px4_flight.py corners): the
    trajectory slows for every corner and passes within 0.3 m of the vertex
    at 15..135 degrees; on the survey the track lost 0.2 m against the plan.
    The cut grows with the distance at which PX4 switches (NAV_ACC_RAD), so
    the buffer is that distance, which covers the measured cut more than six
    times over.
    """
    accept = _param(params, ("NAV_ACC_RAD", 1.0))
    return accept if accept is not None else 2.0


PX4_FW_MIN_BUFFER_M = 1.0


def px4_fixed_wing_buffer_m(params: Mapping[str, float]) -> float:
    """PX4 fixed wing: 1 m, or a tenth of NAV_ACC_RAD when that is larger.

    Measured on the SIH airplane at 15 m/s (bench/px4_flight.py corners):
    NPFG does not round a corner inside its waypoint; it flies through the
    vertex (inward cut under 0.7 m at every angle from 15 to 135 degrees)
    and turns after it at its bank-limited radius (18 m, V^2 / (g tan
    FW_R_LIM)), so the track overshoots outwards, away from the zone the
    corner goes round, by up to 31 m at 135 degrees. The inward buffer is
    small; the outward swing is kept inside R1 >= NAV_LOITER_RAD by the
    planner's corner fixes.
    """
    accept = _param(params, ("NAV_ACC_RAD", 1.0))
    return max(PX4_FW_MIN_BUFFER_M, 0.1 * accept) if accept is not None else PX4_FW_MIN_BUFFER_M


PLANE_L1_FRACTION = 0.3  # flown: 23 m outward and 12 m inward at a 90 degree corner with L1 = 79 m


def l1_distance_m(params: Mapping[str, float], speed_ms: float) -> float:
    """ArduPlane's L1 look-ahead, NAVL1_PERIOD * NAVL1_DAMPING * V / pi (defaults 17 s and 0.75)."""
    period = _param(params, ("NAVL1_PERIOD", 1.0)) or 17.0
    damping = _param(params, ("NAVL1_DAMPING", 1.0)) or 0.75
    return period * damping * speed_ms / math.pi


def plane_buffer_m(params: Mapping[str, float], speed_ms: float) -> float:
    """ArduPlane: how far off its lines L1 flies after a turn, about 0.3 of its look-ahead distance.

    L1 converges on a new leg over about its look-ahead distance: after a
    corner of 90 degrees (a survey's lane end) the real plane was 23 m
    outside the new line and had cut 12 m inside the corner (L1 = 79 m at
    22 m/s); gentler turns less (4 to 5 m inward at 60 degrees). A zone just
    after a corner meets the plane off its line, so the path keeps this much
    more clearance everywhere.
    """
    return PLANE_L1_FRACTION * l1_distance_m(params, speed_ms)


def turn_angle_rad(before: np.ndarray, at: np.ndarray, after: np.ndarray) -> float:
    """The heading change at `at` flying before -> at -> after (0 straight on, pi straight back)."""
    u, v = at[:2] - before[:2], after[:2] - at[:2]
    nu, nv = float(np.hypot(*u)), float(np.hypot(*v))
    if nu < 1e-9 or nv < 1e-9:
        return 0.0
    return float(math.acos(max(-1.0, min(1.0, float(u @ v) / (nu * nv)))))


def with_turn_acceptance(planned: PlannedMission, home: GeoPoint, turn_radius_m: float) -> PlannedMission:
    """A fixed wing's planned waypoints, each with the acceptance radius (param2) its turn needs.

    ArduPlane counts a waypoint reached within its param2 (else WP_RADIUS,
    scaled by the turn) and then turns for the next one. Reached at
    d = r tan(theta / 2) before the corner, a turn of radius r ends on the
    outgoing line: the plane flies the tangent arc, which lies between the
    corner and the planner's own arc of R1 >= r, so it keeps the planner's
    clearance. With WP_RADIUS (50 m in ArduPilot's plane defaults) it turns
    far earlier and cuts inside. Only the waypoints the planner inserted are
    changed; the operator's own keep their params.
    """
    items = list(planned.items)
    original = set(planned.seq_map.values())
    positions = [i for i, it in enumerate(items) if it.is_position and i > 0]
    if not positions:
        return planned
    lat = [items[i].lat_deg for i in positions]
    lon = [items[i].lon_deg for i in positions]
    east, north = horizontal_to_enu(lat, lon, home)
    xy = np.c_[np.atleast_1d(east), np.atleast_1d(north)]
    for k in range(1, len(positions) - 1):
        i = positions[k]
        if i in original or items[i].command != CMD_WAYPOINT:
            continue
        theta = turn_angle_rad(xy[k - 1], xy[k], xy[k + 1])
        accept = max(1.0, min(255.0, turn_radius_m * math.tan(min(theta, math.radians(170.0)) / 2)))
        p = items[i].params
        items[i] = replace(items[i], params=(p[0], float(round(accept)), p[2], p[3]))
    return replace(planned, items=items)
