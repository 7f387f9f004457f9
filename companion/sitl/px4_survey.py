"""The survey of `companion.sitl.survey` as PX4 flies it: a fixed-wing variant that ends with a landing.

PX4 refuses (MISSION_CURRENT mission_state 1, MISSION_START denied) a
fixed-wing mission without a landing, so the plane's survey ends with a
landing pattern instead of RTL: DO_LAND_START, an approach waypoint and
NAV_LAND, south along the west edge, clear of every zone. The glide from the
approach (40 m, 500 m out) is 4.6 degrees, inside FW_LND_ANG (5 degrees on
PX4's defaults). The SIH airplane flies 15 m/s (its FW_AIRSPD_TRIM): at 18 m/s
it circles the approach waypoint instead of landing. Its NAV_TAKEOFF has a
position 400 m north of home: PX4's fixed wing climbs out along the course
to the takeoff position, or along whatever heading it launched on when the
takeoff sits at home (seen: north-west, into the inclusion fence 300 m away,
where PX4's geofence held it). The fence, lanes and DO_JUMP are the same as
the copter's.
"""

from __future__ import annotations

from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.files.plans import Plan
from companion.geo.geodesy import GeoPoint, enu_to_horizontal
from companion.mavlink.items import MISSION, MissionItem
from companion.sitl import survey
from companion.sitl.survey import HOME, SurveyProfile

M = mavlink
PX4_QUAD = survey.COPTER
PX4_PLANE = SurveyProfile(alt_m=80.0, takeoff_pitch_deg=15.0, speed_ms=15.0, loiter_s=5.0)
TAKEOFF_EN = (0.0, 400.0)  # the climb-out course: north, between the lanes, clear of every zone
APPROACH_EN = (-150.0, 600.0)
APPROACH_ALT_M = 40.0
TOUCHDOWN_EN = (-150.0, 100.0)


def landing_items(home: GeoPoint = HOME) -> list[MissionItem]:
    """DO_LAND_START, the approach waypoint and NAV_LAND (seq numbers to be set by the caller)."""
    rel = M.MAV_FRAME_GLOBAL_RELATIVE_ALT

    def at(east_north: tuple[float, float]) -> tuple[float, float]:
        lat, lon = enu_to_horizontal(east_north[0], east_north[1], home)
        return float(lat), float(lon)

    a_lat, a_lon = at(APPROACH_EN)
    t_lat, t_lon = at(TOUCHDOWN_EN)
    return [
        MissionItem(0, M.MAV_CMD_DO_LAND_START, M.MAV_FRAME_MISSION, mission_type=MISSION),
        MissionItem(0, M.MAV_CMD_NAV_WAYPOINT, rel, (0, 0, 0, 0), a_lat, a_lon, APPROACH_ALT_M),
        MissionItem(0, M.MAV_CMD_NAV_LAND, rel, (0, 0, 0, 0), t_lat, t_lon, 0.0),
    ]


def plane_mission_items(home: GeoPoint = HOME) -> list[MissionItem]:
    """The plane's survey (home at seq 0, as plan files hold it) ending in the landing, not RTL."""
    items = survey.mission_items(PX4_PLANE, home)
    assert items[-1].command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH
    k = next(i for i, it in enumerate(items) if it.command == M.MAV_CMD_NAV_TAKEOFF)
    lat, lon = enu_to_horizontal(TAKEOFF_EN[0], TAKEOFF_EN[1], home)
    items[k] = replace(items[k], lat_deg=float(lat), lon_deg=float(lon))
    items = items[:-1] + landing_items(home)
    return [replace(it, seq=i) for i, it in enumerate(items)]


def mission_items(vehicle: str, home: GeoPoint = HOME) -> list[MissionItem]:
    """The survey for PX4's "quad" (the copter's, RTL at the end) or "plane" (with the landing)."""
    return plane_mission_items(home) if vehicle == "plane" else survey.mission_items(PX4_QUAD, home)


def survey_plan(vehicle: str, home: GeoPoint = HOME) -> Plan:
    return Plan(home=home, mission=mission_items(vehicle, home), fence=survey.fence_items(home))


def lane_mission(vehicle: str, home: GeoPoint = HOME) -> list[MissionItem]:
    """One lane of the survey (the third, north 750 m, flown eastward across the quadrilateral), the short
    mission the in-flight tests fly: takeoff, speed, the lane's two ends, RTL (quad) or the landing (plane)."""
    full = mission_items(vehicle, home)
    lane = [survey.LANE_X[0], survey.LANE_X[1]]
    ends = []
    for east in lane:
        lat, lon = enu_to_horizontal(east, survey.LANES_Y[2], home)
        ends.append((float(lat), float(lon)))
    head = [it for it in full if it.command in (M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_DO_CHANGE_SPEED)]
    wp = next(it for it in full[1:] if it.command == M.MAV_CMD_NAV_WAYPOINT)  # [0] is home
    lanes = [replace(wp, lat_deg=lat, lon_deg=lon) for lat, lon in ends]
    tail = landing_items(home) if vehicle == "plane" else [full[-1]]
    items = [full[0], *head, *lanes, *tail]
    return [replace(it, seq=i) for i, it in enumerate(items)]
