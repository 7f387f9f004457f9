"""QGroundControl `.plan` files (JSON): the top level, and the text.

A `.plan` is {fileType "Plan", version 1, groundStation, mission,
geoFence, rallyPoints}. The sections are read by `qgc_mission` and
`qgc_geofence`. A plan may have no `mission` section (a fence or rally
file saved from QGC's Plan view): it is read as a plan without a mission.

Written as QGC's format rules want it (PlanMasterController,
MissionController::_loadJsonMissionFileV2, GeoFenceController,
RallyPointController): every section present, mission version 2 with
plannedHomePosition, firmwareType and items, geoFence and rallyPoints
version 2, NaN params as null; MAVSDK's `import_qgroundcontrol_mission`
reads the same rules (it refuses a plan whose geoFence or rallyPoints is
missing or not version 2).
"""

from __future__ import annotations

import json
import math
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.files.model import Plan, PlanError
from companion.files.qgc_geofence import fence_from_dict, fence_to_dict, rally_from_dict, rally_to_dict
from companion.files.qgc_mission import mission_from_dict, mission_to_dict
from companion.files.values import integer, opt_num, short, version
from companion.geo.geodesy import GeoPoint
from companion.mavlink.items import MissionItem

FORMAT = "QGroundControl .plan"


def plan_from_dict(doc: Any) -> Plan:
    """Plan from a parsed QGC `.plan` document."""
    if not isinstance(doc, dict):
        raise PlanError("plan: top level must be a JSON object")
    if doc.get("fileType") != "Plan":
        raise PlanError(f"plan: fileType must be 'Plan', got {short(doc.get('fileType'))}")
    version(doc.get("version"), (1,), "plan")
    notes: list[str] = []
    mission = doc.get("mission")
    home: GeoPoint | None = None
    items: list[MissionItem] = []
    if mission is None:
        notes.append("the plan has no 'mission' section: it holds no mission")
        mission = {}
    else:
        home, items = mission_from_dict(mission, notes)
    fence = fence_from_dict(doc.get("geoFence"), notes)
    rally = rally_from_dict(doc.get("rallyPoints"), notes)
    station = doc.get("groundStation")
    return Plan(
        home=home,
        mission=items,
        fence=fence,
        rally=rally,
        cruise_speed_ms=opt_num(mission.get("cruiseSpeed"), "mission.cruiseSpeed"),
        hover_speed_ms=opt_num(mission.get("hoverSpeed"), "mission.hoverSpeed"),
        firmware_type=integer(
            mission.get("firmwareType", mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA), "mission.firmwareType"
        ),
        vehicle_type=integer(mission.get("vehicleType", mavlink.MAV_TYPE_GENERIC), "mission.vehicleType"),
        notes=tuple(notes),
        file_format=FORMAT + (f" written by {station[:40]}" if isinstance(station, str) and station else ""),
    )


def _home_for_file(plan: Plan) -> GeoPoint:
    """plannedHomePosition, which QGC requires: home, else seq 0, else the first rally or fence point,
    else 0, 0, 0 (QGC moves it to the vehicle's home when one connects)."""
    if plan.home is not None:
        return plan.home
    if plan.mission:
        h = plan.mission[0]
        return GeoPoint(h.lat_deg, h.lon_deg, h.alt_m)
    for it in (*plan.rally, *plan.fence):
        return GeoPoint(it.lat_deg, it.lon_deg, 0.0)
    return GeoPoint(0.0, 0.0, 0.0)


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """QGC `.plan` document for a Plan (seq 0 becomes plannedHomePosition)."""
    return {
        "fileType": "Plan",
        "geoFence": fence_to_dict(plan.fence),
        "groundStation": "geoplan",
        "mission": mission_to_dict(
            plan.mission,
            _home_for_file(plan),
            plan.firmware_type,
            plan.vehicle_type,
            plan.cruise_speed_ms,
            plan.hover_speed_ms,
        ),
        "rallyPoints": rally_to_dict(plan.rally),
        "version": 1,
    }


def _long_int(text: str) -> int | float:
    # past Python's 4300-digit conversion limit int() raises: refused by the range rules instead
    return int(text) if len(text) <= 40 else math.inf


def plan_from_json(text: str) -> Plan:
    """Plan from `.plan` text. NaN, Infinity, 1e400 and 40-digit integers parse, to be refused by the
    number rules where they stand (the item named); nesting past the recursion limit is refused."""
    try:
        doc = json.loads(text, parse_int=_long_int)
    except json.JSONDecodeError as exc:
        raise PlanError(f"plan: not valid JSON ({exc})") from None
    except RecursionError:
        raise PlanError("plan: not valid JSON (nested too deeply)") from None
    except ValueError as exc:
        raise PlanError(f"plan: not valid JSON ({exc})") from None
    return plan_from_dict(doc)


def plan_to_json(plan: Plan) -> str:
    return json.dumps(plan_to_dict(plan), indent=4, allow_nan=False) + "\n"
