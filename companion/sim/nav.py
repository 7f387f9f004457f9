"""Missions as the model flies them: position items in the order flown, RTL's flight home, the track.

`nav_items` turns a mission (seq 0 = home) into the `NavItem`s the
kinematic model flies (companion/sim/kinematics.py), following DO_JUMP
and DO_CHANGE_SPEED; an RTL ends the list with the flight home
(`rtl_home`). `fly_states` flies a whole mission.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.geodesy import GeoPoint, to_enu
from companion.mavlink.items import MissionItem
from companion.sim.kinematics import RTL_CIRCLES_MODELLED, Limits, NavItem, State, fly_nav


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


MAX_JUMPS = 100  # DO_JUMPs followed in one flight (a repeat count of -1 repeats forever)


def nav_items(items: list[MissionItem], home: GeoPoint, limits: Limits | None = None) -> list[NavItem]:
    """The position items in the order flown (DO_JUMP followed) with what the model needs of each;
    an RTL ends the list with the flight home (`rtl_home`)."""
    targets = dict(mission_targets(items, home))
    index = {item.seq: i for i, item in enumerate(items)}
    out: list[NavItem] = []
    speed: float | None = None
    jumps_left: dict[int, int] = {}
    jumps = 0
    i = 1
    while i < len(items):
        item = items[i]
        i += 1
        p = item.params
        if item.command == mavlink.MAV_CMD_DO_JUMP:
            left = jumps_left.setdefault(item.seq, int(p[1]))
            target = index.get(int(p[0]))
            if target is not None and left != 0 and jumps < MAX_JUMPS:
                jumps_left[item.seq] = left - 1 if left > 0 else left
                jumps += 1
                i = target
            continue
        if item.command == mavlink.MAV_CMD_DO_CHANGE_SPEED and p[1] > 0:
            speed = float(p[1])
            continue
        if item.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            up = out[-1].target[2] if out else 0.0
            out += rtl_home(item.seq, up, limits or Limits(0.0, 0.0, 0.0, 0.0, 0.0))
            break
        if item.seq not in targets:
            continue
        waypoint = item.command == mavlink.MAV_CMD_NAV_WAYPOINT
        loiter = item.command == mavlink.MAV_CMD_NAV_LOITER_TIME
        out.append(
            NavItem(
                item.seq,
                item.command,
                targets[item.seq],
                accept_m=float(int(p[1]) & 0xFF) if waypoint and p[1] > 0 else 0.0,
                hold_s=max(0.0, float(p[0])) if waypoint or loiter else 0.0,
                loiter_radius_m=float(p[2]) if loiter else 0.0,
                speed_mps=speed,
            )
        )
        speed = None
    return out


def rtl_home(seq: int, up_m: float, limits: Limits) -> list[NavItem]:
    """The flight home of an RTL begun at altitude `up_m` (module docstring), as nav items under `seq`."""
    up = limits.rtl_up_m(up_m)
    if limits.kind == "copter":
        climb = [NavItem(seq, mavlink.MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, up))] if up > up_m else []
        home = NavItem(seq, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0.0, 0.0, up))
        return climb + [home, NavItem(seq, mavlink.MAV_CMD_NAV_LAND, (0.0, 0.0, 0.0))]
    radius = limits.rtl_loiter_radius_m or limits.loiter_radius_m
    circles = RTL_CIRCLES_MODELLED * 2 * math.pi * radius / max(limits.speed_mps, 1.0)
    return [
        NavItem(seq, mavlink.MAV_CMD_NAV_LOITER_TIME, (0.0, 0.0, up), hold_s=circles, loiter_radius_m=radius)
    ]


def fly_states(
    items: list[MissionItem],
    home: GeoPoint,
    limits: Limits,
    dt: float = 0.2,
    start: State = State(),
    max_time_s: float = 7200.0,
) -> list[tuple[State, int]]:
    """(state, target seq) every `dt` seconds flying `items` (seq 0 = home) from `start`."""
    return fly_nav(nav_items(items, home, limits), limits, dt, start, max_time_s)
