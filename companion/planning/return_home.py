"""The flight home as each autopilot flies its RTL: the return altitude, the circle at home, the rally points.

A mission's RTL item (and the RTL an operator or a failsafe commands) flies
straight from where the vehicle is to home or the nearest rally point; no
autopilot plans round the fence on the way. What each one does, from the
parameters that decide it:

- ArduCopter (mode_rtl.cpp): climbs to RTL_ALT [cm] above home when below it
  (0: its current altitude), returns at the higher of the two, then lands.
- ArduPlane (mode_rtl.cpp): returns at RTL_ALTITUDE [m] (-1: its current
  altitude), descending linearly on the way when above it, then circles
  home at RTL_RADIUS [m] (0: WP_LOITER_RAD); RTL_AUTOLAND > 0 flies to a
  DO_LAND_START landing instead.
- PX4 (RTL_TYPE 0): climbs to RTL_RETURN_ALT [m] when below it, returns at
  the higher of the two; a multicopter lands, a fixed wing circles home at
  RTL_LOITER_RAD (NAV_LOITER_RAD). With RTL_TYPE 2 it returns along the
  mission path instead (forward to the mission's landing, or back through
  the mission to its start and home; seen on the SIH quad: rtl_status
  FOLLOW_MISSION_REVERSE), so a return from anywhere keeps to the planned
  route even with the companion down: `follows_mission`.

`ReturnSettings` holds these for one vehicle; `z_from` is the altitude the
return is flown at, which mission.py gives the planned return's waypoints.
`route_keeping_setting` names what to set so that a return flown without the
companion keeps to the planned route, where the autopilot has such a setting.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from companion.geo.fence_world import FenceWorld
from companion.geo.geodesy import GeoPoint, horizontal_to_enu
from companion.geo.track import sampled, segments_break, zone_distances
from companion.mavlink.items import MissionItem
from companion.planning.limits import VehicleKind
from companion.planning.mission import Leg


@dataclass(frozen=True)
class ReturnSettings:
    """How the vehicle flies home after RTL, and the parameters that said so."""

    altitude_m: float | None  # above home; None: at the altitude the return starts from
    keeps_higher: bool  # returns at the higher of its altitude and `altitude_m` (copters, PX4)
    loiter_radius_m: float  # the circle a fixed wing flies at home (0: it lands there)
    sources: tuple[str, ...] = ()
    follows_mission: bool = False  # PX4 RTL_TYPE 2: the return flies the mission path, not straight
    route_setting: RouteSetting | None = None  # what keeps a return without the companion on the route

    def z_from(self, z_m: float) -> float:
        """The altitude above home the return from `z_m` is flown at."""
        if self.altitude_m is None:
            return z_m
        return max(z_m, self.altitude_m) if self.keeps_higher else self.altitude_m

    def describe(self) -> str:
        alt = "its altitude" if self.altitude_m is None else f"{self.altitude_m:g} m"
        if self.altitude_m is not None and self.keeps_higher:
            alt = f"{self.altitude_m:g} m or its altitude when higher"
        circle = f", circles home at {self.loiter_radius_m:g} m" if self.loiter_radius_m > 0 else ", lands"
        used = f" ({', '.join(self.sources)})" if self.sources else ""
        path = "along the mission path " if self.follows_mission else ""
        return f"return {path}at {alt}{circle}{used}"


def _value(params: Mapping[str, float], name: str) -> float | None:
    raw = params.get(name)
    if raw is None or not math.isfinite(float(raw)):
        return None
    return float(raw)


def return_settings(kind: VehicleKind, params: Mapping[str, float]) -> ReturnSettings:
    """The vehicle's RTL altitude and loiter circle from its parameters (module docstring)."""
    used: list[str] = []

    def read(name: str) -> float | None:
        got = _value(params, name)
        if got is not None:
            used.append(f"{name}={got:g}")
        return got

    if kind is VehicleKind.ARDUCOPTER:
        cm = read("RTL_ALT")
        return ReturnSettings(
            cm / 100.0 if cm else None, True, 0.0, tuple(used), False, route_keeping_setting(kind)
        )
    if kind is VehicleKind.ARDUPLANE:
        alt = read("RTL_ALTITUDE")
        if alt is None:
            cm = read("ALT_HOLD_RTL")  # before 4.5, in cm; -1: the current altitude
            alt = cm / 100.0 if cm is not None and cm >= 0 else None
        radius = read("RTL_RADIUS") or 0.0
        if radius == 0.0:
            radius = read("WP_LOITER_RAD") or 0.0
        return ReturnSettings(alt if alt is not None and alt >= 0 else None, False, abs(radius), tuple(used))
    alt = read("RTL_RETURN_ALT")
    radius = 0.0
    if kind is VehicleKind.PX4_FIXED_WING:
        radius = read("RTL_LOITER_RAD") or read("NAV_LOITER_RAD") or 0.0
    follows = read("RTL_TYPE") == PX4_MISSION_PATH
    return ReturnSettings(alt, True, abs(radius), tuple(used), follows, route_keeping_setting(kind))


PX4_MISSION_PATH = 2  # RTL_TYPE: return along the mission path


def follows_mission(px4: bool, params: Mapping[str, float]) -> bool:
    """Whether the autopilot's RTL flies the mission path rather than straight (PX4 RTL_TYPE 2)."""
    return px4 and _value(params, "RTL_TYPE") == PX4_MISSION_PATH


@dataclass(frozen=True)
class RouteSetting:
    """What to set so that a return flown without the companion keeps to the planned route."""

    short: str  # for the STATUSTEXT
    advice: str  # for the log, a sentence


def route_keeping_setting(kind: VehicleKind) -> RouteSetting | None:
    """The autopilot's own way to keep a return on the planned route when the companion is not there (a
    failsafe, the link down); None where it has none for the service's missions (docs/return.md)."""
    if kind in (VehicleKind.PX4_MULTICOPTER, VehicleKind.PX4_FIXED_WING):
        return RouteSetting(
            f"RTL_TYPE={PX4_MISSION_PATH}",
            f"set RTL_TYPE={PX4_MISSION_PATH}: PX4 then returns along the mission path, the planned route",
        )
    if kind is VehicleKind.ARDUCOPTER:
        return RouteSetting(
            "SMART_RTL",
            "set the failsafe actions (FS_THR_ENABLE, FS_GCS_ENABLE, BATT_FS_LOW_ACT) to SmartRTL and "
            "switch to SMART_RTL rather than RTL: it retraces the flown, planned route (longer, but clear)",
        )
    return None


# ---------------------------------------------------------------- what a straight return would cross


def includes_home(params: Mapping[str, float]) -> bool:
    """Whether an RTL may go home when rally points exist (ArduPilot's RALLY_INCL_HOME; PX4: always)."""
    return params.get("RALLY_INCL_HOME", 1.0) != 0.0


def rtl_destinations(rally_xy: np.ndarray, include_home: bool) -> tuple[np.ndarray, list[str]]:
    """Where an RTL may go (N x 2 east/north, the nearest is chosen) and their names: the rally points,
    and home unless rally points exist and home is left out."""
    with_home = include_home or not len(rally_xy)
    dests = np.vstack([rally_xy, [[0.0, 0.0]]]) if with_home else rally_xy
    names = [f"rally point {k + 1}" for k in range(len(rally_xy))] + (["home"] if with_home else [])
    return dests, names


def rally_enu(rally: Sequence[MissionItem], home: GeoPoint) -> np.ndarray:
    """East/north metres of the rally points (N x 2)."""
    if not rally:
        return np.zeros((0, 2))
    e, n = horizontal_to_enu([it.lat_deg for it in rally], [it.lon_deg for it in rally], home)
    return np.c_[np.atleast_1d(e), np.atleast_1d(n)]


TOLERANCE_M = 0.5  # a planned detour touches its clearance exactly
ROUTE_SAMPLE_M = 20.0  # spacing of the route points a return from anywhere is checked from


@dataclass(frozen=True)
class ReturnCheck:
    """Where the autopilot's own straight return would not keep the clearance, for the operator."""

    settings: ReturnSettings
    route_m: float  # length of the planned route checked
    crossing_m: float  # of it, the length from which a straight return crosses a zone
    # the leg (from seq, to seq, the operator's numbering) the first such point lies on
    first_crossing: tuple[int, int] | None
    crossed_zones: tuple[str, ...]  # the zones a straight return crosses, as the operator finds them
    rally_problems: tuple[str, ...] = ()  # rally points in a zone or its margin
    circle_problems: tuple[str, ...] = ()  # a fixed wing's circle at home or a rally point near a zone

    @property
    def crossing_share(self) -> float:
        return self.crossing_m / self.route_m if self.route_m > 0 else 0.0

    @property
    def clear(self) -> bool:
        return not (self.crossed_zones or self.rally_problems or self.circle_problems)

    def problems(self) -> list[str]:
        """One sentence per problem, for the log and the pass's report."""
        out = list(self.rally_problems) + list(self.circle_problems)
        if self.crossed_zones:
            where = ""
            if self.first_crossing is not None:
                where = (
                    f" (first on the leg from seq {self.first_crossing[0]} to seq {self.first_crossing[1]})"
                )
            out.append(
                f"an RTL from {100 * self.crossing_share:.0f} % of the planned route{where} flies straight "
                f"across {', '.join(self.crossed_zones)}: the autopilot's return is not planned round the fence"
            )
        return out


def check_returns(
    world: FenceWorld,
    legs: Sequence[Leg],
    settings: ReturnSettings,
    rally_xy_m: Sequence[Sequence[float]] | np.ndarray = (),
    include_home: bool = True,
) -> ReturnCheck:
    """Where an RTL flown straight (to home or the nearest rally point) from any point of the planned
    legs would cross a zone (none where the return follows the mission path); rally points in a zone's
    margin; a fixed wing's circle at its destination."""
    c = world.clearance_m
    rally_xy = np.asarray(rally_xy_m, dtype=float).reshape(-1, 2) if len(rally_xy_m) else np.zeros((0, 2))
    dests, names = rtl_destinations(rally_xy, include_home)
    rally_problems = tuple(
        f"rally point {k + 1} ({x:.0f} E, {y:.0f} N m) is {why}"
        for k, (x, y) in enumerate(rally_xy)
        if (why := world.violation((x, y))) is not None
    )
    circle_problems: tuple[str, ...] = ()
    if settings.loiter_radius_m > 0 and world.zones:
        need = c + settings.loiter_radius_m
        d = zone_distances(world, dests)  # zones x destinations
        circle_problems = tuple(
            f"the {settings.loiter_radius_m:g} m circle at {names[j]} comes "
            f"{need - float(d[i, j]):.0f} m into the clearance of {world.zones[i].describe()}"
            for i in range(len(world.zones))
            for j in range(len(dests))
            if d[i, j] < need - TOLERANCE_M
        )
    points, labels, weights = [], [], []
    for leg in legs:
        pts = sampled(np.asarray(leg.polyline_m, dtype=float)[:, :2], ROUTE_SAMPLE_M)
        step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        points.append(pts[1:])
        weights.append(step)
        labels += [(leg.from_seq, leg.to_seq)] * len(step)
    if not points or not world.zones or settings.follows_mission:
        return ReturnCheck(settings, 0.0, 0.0, None, (), rally_problems, circle_problems)
    starts, lengths = np.vstack(points), np.concatenate(weights)
    nearest = np.argmin(np.linalg.norm(starts[:, None, :] - dests[None], axis=-1), axis=1)
    broken = segments_break(world, starts, dests[nearest], c - TOLERANCE_M)  # zones x points
    any_broken = broken.any(axis=0)
    first = int(np.argmax(any_broken)) if any_broken.any() else None
    return ReturnCheck(
        settings,
        float(lengths.sum()),
        float(lengths[any_broken].sum()),
        labels[first] if first is not None else None,
        tuple(world.zones[int(i)].describe() for i in np.flatnonzero(broken.any(axis=1))),
        rally_problems,
        circle_problems,
    )
