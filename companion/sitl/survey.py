"""The fence and survey mission the real-autopilot tests and the flight benchmark fly.

Everything is laid out in east/north metres around home and converted to
items here, so a reader sees the geometry: an inclusion polygon, a
non-convex (L-shaped) exclusion polygon, a quadrilateral, a triangle and two
circles, each across a survey lane; a mission with TAKEOFF, DO_CHANGE_SPEED,
DO_SET_CAM_TRIGG_DIST, four serpentine lanes, a leg west of them that a
DO_JUMP re-flies once, a LOITER_TIME and a closing RTL.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.files.plans import Plan, home_item
from companion.geo.geodesy import GeoPoint, enu_to_horizontal
from companion.mavlink.items import FENCE, MISSION, MissionItem

M = mavlink
HOME = GeoPoint(-35.3632621, 149.1652374, 584.0)  # ArduPilot's CMAC test field

INCLUSION = [(-300.0, -250.0), (1350.0, -250.0), (1450.0, 600.0), (1350.0, 1350.0), (-300.0, 1350.0)]
L_SHAPE = [(300.0, 400.0), (460.0, 400.0), (460.0, 480.0), (360.0, 480.0), (360.0, 570.0), (300.0, 570.0)]
QUAD = [(600.0, 700.0), (700.0, 690.0), (710.0, 800.0), (590.0, 790.0)]
TRIANGLE = [(650.0, 100.0), (750.0, 130.0), (680.0, 200.0)]
CIRCLES = [((250.0, 1050.0), 50.0), ((820.0, 450.0), 40.0)]
LANES_Y = (150.0, 450.0, 750.0, 1050.0)
LANE_X = (0.0, 1000.0)


@dataclass(frozen=True)
class SurveyProfile:
    """What differs between the vehicles: altitude, takeoff and the loiter."""

    alt_m: float
    takeoff_pitch_deg: float  # param1 of a plane's NAV_TAKEOFF; 0 for a copter
    speed_ms: float
    loiter_s: float


COPTER = SurveyProfile(alt_m=40.0, takeoff_pitch_deg=0.0, speed_ms=10.0, loiter_s=5.0)
PLANE = SurveyProfile(alt_m=80.0, takeoff_pitch_deg=15.0, speed_ms=22.0, loiter_s=5.0)


def _at(home: GeoPoint, east: float, north: float) -> tuple[float, float]:
    lat, lon = enu_to_horizontal(east, north, home)
    return float(lat), float(lon)


def fence_items(home: GeoPoint = HOME) -> list[MissionItem]:
    """The inclusion polygon, the four exclusion polygons and the two exclusion circles."""
    items: list[MissionItem] = []

    def polygon(vertices: list[tuple[float, float]], command: int) -> None:
        for east, north in vertices:
            lat, lon = _at(home, east, north)
            items.append(
                MissionItem(
                    len(items),
                    command,
                    M.MAV_FRAME_GLOBAL,
                    (float(len(vertices)), 0, 0, 0),
                    lat,
                    lon,
                    0.0,
                    mission_type=FENCE,
                )
            )

    polygon(INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION)
    for shape in (L_SHAPE, QUAD, TRIANGLE):
        polygon(shape, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    for (east, north), radius in CIRCLES:
        items.append(exclusion_circle(east, north, radius, home, seq=len(items)))
    return items


def exclusion_circle(
    east: float, north: float, radius_m: float, home: GeoPoint = HOME, seq: int = 0
) -> MissionItem:
    """An exclusion circle fence item centred `east`, `north` metres from `home`."""
    lat, lon = _at(home, east, north)
    return MissionItem(
        seq,
        M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
        M.MAV_FRAME_GLOBAL,
        (radius_m, 0, 0, 0),
        lat,
        lon,
        0.0,
        mission_type=FENCE,
    )


def mission_items(profile: SurveyProfile, home: GeoPoint = HOME) -> list[MissionItem]:
    """Home, takeoff, speed, camera, the lanes, a DO_JUMP over the last lane, a loiter, RTL."""
    rel = M.MAV_FRAME_GLOBAL_RELATIVE_ALT
    items: list[MissionItem] = [home_item(home)]

    def add(
        command: int,
        frame: int = M.MAV_FRAME_MISSION,
        params=(0.0, 0.0, 0.0, 0.0),
        east: float | None = None,
        north: float | None = None,
        alt: float = 0.0,
    ) -> int:
        lat, lon = _at(home, east, north) if east is not None and north is not None else (0.0, 0.0)
        items.append(
            MissionItem(
                len(items),
                command,
                frame,
                (float(params[0]), float(params[1]), float(params[2]), float(params[3])),
                lat,
                lon,
                alt,
                mission_type=MISSION,
            )
        )
        return len(items) - 1

    add(M.MAV_CMD_NAV_TAKEOFF, rel, (profile.takeoff_pitch_deg, 0, 0, 0), 0.0, 0.0, profile.alt_m)
    add(M.MAV_CMD_DO_CHANGE_SPEED, params=(1, profile.speed_ms, -1, 0))
    add(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, params=(25, 0, 1, 0))
    for k, north in enumerate(LANES_Y):
        a, b = LANE_X if k % 2 == 0 else LANE_X[::-1]
        add(M.MAV_CMD_NAV_WAYPOINT, rel, (0, 0, 0, 0), a, north, profile.alt_m)
        add(M.MAV_CMD_NAV_WAYPOINT, rel, (0, 0, 0, 0), b, north, profile.alt_m)
    # West of the lanes, clear of every zone: a leg flown twice through the DO_JUMP, then the loiter.
    again = add(M.MAV_CMD_NAV_WAYPOINT, rel, (0, 0, 0, 0), -150.0, 1200.0, profile.alt_m)
    add(M.MAV_CMD_NAV_WAYPOINT, rel, (0, 0, 0, 0), -150.0, 850.0, profile.alt_m)
    add(M.MAV_CMD_DO_JUMP, params=(again, 1, 0, 0))
    add(M.MAV_CMD_NAV_LOITER_TIME, rel, (profile.loiter_s, 0, 0, 0), -150.0, 1050.0, profile.alt_m)
    add(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, params=(0, 0, 1, 0))
    add(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    return items


def survey_plan(profile: SurveyProfile, home: GeoPoint = HOME) -> Plan:
    return Plan(home=home, mission=mission_items(profile, home), fence=fence_items(home))
