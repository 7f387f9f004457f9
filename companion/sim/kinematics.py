"""A kinematic model that flies a mission: constant speed, bounded turn rate and climb.

Pure functions on local east/north/up metres, so a whole mission flies in
simulated time as fast as the CPU allows; the vehicle wraps them to fly in
(scaled) real time and stream its position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.geodesy import GeoPoint, to_enu, to_geodetic
from companion.mavlink.items import MissionItem


@dataclass(frozen=True)
class Limits:
    speed_mps: float
    turn_radius_m: float
    climb_mps: float
    sink_mps: float
    accept_radius_m: float

    @property
    def turn_rate_rad_s(self) -> float:
        return self.speed_mps / max(self.turn_radius_m, 1e-6)


@dataclass(frozen=True)
class State:
    """Position in metres east/north/up of home; heading clockwise from north."""

    east_m: float = 0.0
    north_m: float = 0.0
    up_m: float = 0.0
    heading_rad: float = 0.0
    t_s: float = 0.0


@dataclass(frozen=True)
class TrackPoint:
    t_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL
    heading_deg: float
    target_seq: int


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def step(state: State, target: tuple[float, float, float], limits: Limits, dt: float) -> State:
    """Advance `dt` seconds toward `target` (east, north, up)."""
    de, dn = target[0] - state.east_m, target[1] - state.north_m
    heading = state.heading_rad
    if math.hypot(de, dn) > 1e-6:
        error = _wrap(math.atan2(de, dn) - heading)
        max_turn = limits.turn_rate_rad_s * dt
        heading = _wrap(heading + max(-max_turn, min(max_turn, error)))
    dist = limits.speed_mps * dt
    dz = target[2] - state.up_m
    dz = max(-limits.sink_mps * dt, min(limits.climb_mps * dt, dz))
    return State(
        state.east_m + dist * math.sin(heading),
        state.north_m + dist * math.cos(heading),
        state.up_m + dz,
        heading,
        state.t_s + dt,
    )


def reached(state: State, target: tuple[float, float, float], limits: Limits) -> bool:
    """Within the acceptance radius, or passing it abeam inside one turn diameter (as ArduPlane does)."""
    de, dn = target[0] - state.east_m, target[1] - state.north_m
    dist = math.hypot(de, dn)
    if dist <= limits.accept_radius_m:
        return True
    ahead = de * math.sin(state.heading_rad) + dn * math.cos(state.heading_rad)
    return dist <= 2 * limits.turn_radius_m and ahead < 0


def mission_targets(items: list[MissionItem], home: GeoPoint) -> list[tuple[int, tuple[float, float, float]]]:
    """(seq, ENU target) of each position item after home; relative frames are above home."""
    out: list[tuple[int, tuple[float, float, float]]] = []
    rows: list[tuple[float, float, float]] = []
    seqs: list[int] = []
    for item in items[1:]:
        if not (item.is_position and item.is_global):
            continue
        if item.frame in (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT):
            alt = item.alt_m
        else:
            alt = home.alt_m + item.alt_m
        if item.command in (mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_VTOL_LAND):
            alt = home.alt_m
        lat, lon = item.lat_deg, item.lon_deg
        if (
            item.command in (mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_VTOL_TAKEOFF)
            and lat == 0
            and lon == 0
        ):
            lat, lon = (rows[-1][0], rows[-1][1]) if rows else (home.lat_deg, home.lon_deg)
        rows.append((lat, lon, alt))
        seqs.append(item.seq)
    if rows:
        enu = to_enu(np.array(rows), home)
        out = [(s, (float(e), float(n), float(u))) for s, (e, n, u) in zip(seqs, enu)]
    return out


def fly(
    items: list[MissionItem],
    home: GeoPoint,
    limits: Limits,
    dt: float = 0.2,
    start: State = State(),
    max_time_s: float = 7200.0,
) -> list[TrackPoint]:
    """The track of flying `items` (seq 0 = home) from `start`, recorded every step."""
    states: list[tuple[State, int]] = [(start, -1)]
    state = start
    for seq, target in mission_targets(items, home):
        while not reached(state, target, limits) and state.t_s < max_time_s:
            state = step(state, target, limits, dt)
            states.append((state, seq))
    return to_track(states, home)


def to_track(states: list[tuple[State, int]], home: GeoPoint) -> list[TrackPoint]:
    if not states:
        return []
    enu = np.array([(s.east_m, s.north_m, s.up_m) for s, _ in states])
    lla = to_geodetic(enu, home)
    return [
        TrackPoint(s.t_s, float(p[0]), float(p[1]), float(p[2]), math.degrees(s.heading_rad) % 360, seq)
        for (s, seq), p in zip(states, lla)
    ]
