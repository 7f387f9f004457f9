"""Planning a mission file without a vehicle (`companion plan`): the service's pass, fed from files.

The service plans a `Snapshot` read from the vehicle (parameters, home,
fence, mission, rally). Offline, the same Snapshot is built from a plan file
and a parameter file (or a profile), and goes through the same
`plan_vehicle`: the same fence world, limits, corner buffer, fixed-wing turn
acceptance, return check and report. Nothing here plans by itself, so a
file planned offline and the same mission planned on the vehicle agree.

Where the vehicle comes from:

- `--params FILE`: the parameters a ground station saved
  (companion/files/param_file.py). Their names say the firmware and airframe
  (PX4 names: PX4; ROLL_LIMIT_DEG / AIRSPEED_CRUISE: ArduPlane; WPNAV_SPEED /
  WP_SPD: ArduCopter); where they do not, the file's `firmwareType` and
  `vehicleType` do. Its fence parameters apply as on the vehicle
  (FENCE_MARGIN, an altitude fence, a circle round home).
- `--profile copter|plane`: the simulated ArduCopter's or ArduPlane's
  parameters (companion/sim/profiles.py), without their fence settings: the
  fence is the file's alone and the margin is `--margin`'s.
- neither: the profile the file's `vehicleType` names (a fixed wing or VTOL:
  plane; anything else, or none: copter). The profiles are ArduPilot's: a
  PX4 plan is planned with ArduPilot's limits and corner rules unless a PX4
  parameter file is given.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError
from companion.files.plans import Plan, with_home
from companion.geo.fence_world import FenceWorld
from companion.geo.geodesy import GeodesyError, GeoPoint
from companion.mavlink.command_ids import CMD_CIRCLE_EXCL, CMD_CIRCLE_INCL, CMD_POLY_EXCL, CMD_POLY_INCL
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MissionItem
from companion.planning.leg_planner import vehicle_kind
from companion.planning.limits import LimitsError
from companion.planning.mission import Leg
from companion.service import report
from companion.service.config import ServiceConfig
from companion.service.service import Planned, PlanRefused, plan_vehicle
from companion.service.snapshot import Snapshot
from companion.sim.profiles import PROFILES
from companion.transfer.vehicle_form import takeoff_without_course

PROFILE_NAMES = ("copter", "plane")
ZONE_COMMANDS = frozenset({CMD_POLY_INCL, CMD_POLY_EXCL, CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL})
# The simulated vehicle's own fence set-up (a 300 m circle round home, a 120 m ceiling, 5 m margin):
# not the file's fence, so a profile leaves it out.
PROFILE_FENCE_PARAMS = frozenset(
    {
        "FENCE_ENABLE",
        "FENCE_TYPE",
        "FENCE_ACTION",
        "FENCE_ALT_MAX",
        "FENCE_ALT_MIN",
        "FENCE_RADIUS",
        "FENCE_MARGIN",
    }
)
PX4_MARKERS = ("MPC_XY_CRUISE", "MPC_ACC_HOR", "FW_AIRSPD_TRIM", "FW_R_LIM", "NAV_ACC_RAD", "SYS_AUTOSTART")
ARDUPLANE_MARKERS = ("ROLL_LIMIT_DEG", "LIM_ROLL_CD", "AIRSPEED_CRUISE", "TRIM_ARSPD_CM")
ARDUCOPTER_MARKERS = ("WPNAV_SPEED", "WP_SPD", "WPNAV_ACCEL", "WP_ACC")
SYSTEM = 1  # the vehicle's ids in the Snapshot (offline: no link, nothing addressed)


class OfflineRefused(InputError):
    """The file cannot be planned; the message is the reason, one line."""


@dataclass(frozen=True)
class Vehicle:
    """The autopilot and parameters planning assumes, and where they came from (for the report)."""

    autopilot: Autopilot
    params: dict[str, float]
    source: str


@dataclass(frozen=True)
class Approach:
    """The planned route's closest approach to the fence (horizontal metres, < 0 on the wrong side)."""

    closest_m: float
    zone: str  # the zone it is closest to ("" without zones)


@dataclass(frozen=True)
class OfflineResult:
    """A planned file: what to write, what was planned, the report and the figures."""

    plan: Plan  # the input with its home and the planned mission (fence and rally as read)
    home: GeoPoint  # the home planned from (the file's or --home)
    source: list[MissionItem]  # the mission planned (home first)
    planned: Planned
    vehicle: Vehicle
    report: report.Report
    approach: Approach
    notes: tuple[str, ...]  # warnings for the operator (the way home, a takeoff without course)


# ---------------------------------------------------------------- the vehicle


def profile_params(name: str) -> dict[str, float]:
    """The simulated vehicle's parameters of profile `name`, less its own fence set-up."""
    if name not in PROFILE_NAMES:
        raise OfflineRefused(f"--profile {name!r}: choose {' or '.join(PROFILE_NAMES)}")
    return {n: float(v) for n, v, _ in PROFILES[name].params if n not in PROFILE_FENCE_PARAMS}


def _mav_type_name(vehicle_type: int) -> str:
    entry = mavlink.enums["MAV_TYPE"].get(vehicle_type)
    return entry.name.removeprefix("MAV_TYPE_").lower() if entry else str(vehicle_type)


def _is_fixed_wing(autopilot: int, vehicle_type: int) -> bool | None:
    """Whether the type is a fixed wing (VTOLs fly missions as planes), None for no aircraft type."""
    try:
        return vehicle_kind(Autopilot(SYSTEM, 1, autopilot, vehicle_type)).is_fixed_wing
    except LimitsError:
        return None


def profile_for(plan: Plan) -> str:
    """The profile the file's vehicle type names: plane for a fixed wing or VTOL, else copter."""
    return "plane" if _is_fixed_wing(plan.firmware_type, plan.vehicle_type) else "copter"


def from_profile(name: str, plan: Plan, chosen: bool) -> Vehicle:
    """The vehicle of profile `name` (`chosen`: by --profile, else by the file's vehicle type)."""
    profile = PROFILES[name]
    firmware = "ArduPlane" if name == "plane" else "ArduCopter"
    why = (
        "--profile"
        if chosen
        else f"the file's vehicleType {plan.vehicle_type} ({_mav_type_name(plan.vehicle_type)})"
    )
    source = f"profile {name} ({firmware} defaults of the simulated vehicle, chosen by {why})"
    if not chosen and plan.firmware_type == mavlink.MAV_AUTOPILOT_PX4:
        source += "; the file names PX4: give --params for PX4's own limits"
    autopilot = Autopilot(SYSTEM, 1, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, profile.mav_type)
    return Vehicle(autopilot, profile_params(name), source)


def from_params(params: Mapping[str, float], plan: Plan, source: str) -> Vehicle:
    """The vehicle a parameter file describes: its names say the firmware and airframe, else the plan's."""
    has = lambda names: any(n in params for n in names)
    file_fw = _is_fixed_wing(plan.firmware_type, plan.vehicle_type)
    if has(PX4_MARKERS) or (
        not has(ARDUPLANE_MARKERS + ARDUCOPTER_MARKERS) and plan.firmware_type == mavlink.MAV_AUTOPILOT_PX4
    ):
        firmware = mavlink.MAV_AUTOPILOT_PX4
        if "MAV_TYPE" in params and math.isfinite(params["MAV_TYPE"]):
            vehicle_type = int(params["MAV_TYPE"])
        elif file_fw is not None:
            vehicle_type = plan.vehicle_type
        elif "FW_AIRSPD_TRIM" in params and "MPC_XY_CRUISE" not in params:
            vehicle_type = mavlink.MAV_TYPE_FIXED_WING
        else:
            vehicle_type = mavlink.MAV_TYPE_QUADROTOR
    else:
        firmware = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        if has(ARDUPLANE_MARKERS):
            vehicle_type = mavlink.MAV_TYPE_FIXED_WING
        elif has(ARDUCOPTER_MARKERS):
            vehicle_type = mavlink.MAV_TYPE_QUADROTOR
        elif file_fw is not None:
            vehicle_type = plan.vehicle_type
        else:
            vehicle_type = mavlink.MAV_TYPE_QUADROTOR
    autopilot = Autopilot(SYSTEM, 1, firmware, vehicle_type)
    flavour = "PX4" if autopilot.flavour is Flavour.PX4 else "ArduPilot"
    return Vehicle(
        autopilot, dict(params), f"{source} ({len(params)} parameters, {flavour} {autopilot.vehicle_name})"
    )


# ---------------------------------------------------------------- the file


def parse_home(text: str) -> GeoPoint:
    """`LAT,LON,ALT` (degrees, degrees, metres AMSL) as given to --home."""
    parts = [p.strip() for p in text.split(",")]
    try:
        if len(parts) != 3:
            raise ValueError
        lat, lon, alt = (float(p) for p in parts)
        return GeoPoint(lat, lon, alt)
    except (ValueError, GeodesyError) as exc:
        why = f": {exc}" if isinstance(exc, GeodesyError) else ""
        raise OfflineRefused(
            f"--home {text[:60]!r}: expected LAT,LON,ALT (degrees, degrees, metres above sea level){why}"
        ) from None


def _home(plan: Plan, home: GeoPoint | None) -> GeoPoint:
    if home is not None:
        return home
    if plan.home is None or (plan.home.lat_deg == 0.0 and plan.home.lon_deg == 0.0):
        raise OfflineRefused(
            "the file gives no home position (plannedHomePosition / home row): give --home LAT,LON,ALT"
        )
    return plan.home


def _check_contents(plan: Plan) -> None:
    if not any(it.command in ZONE_COMMANDS for it in plan.fence):
        raise OfflineRefused("the file holds no fence zone (polygon or circle): nothing to plan round")
    if not plan.mission_without_home:
        raise OfflineRefused("the file holds no mission items: nothing to plan")


# ---------------------------------------------------------------- planning


def plan_offline(
    plan: Plan, vehicle: Vehicle, config: ServiceConfig | None = None, home: GeoPoint | None = None
) -> OfflineResult:
    """Plan the file's mission round its fence as the service would; raises OfflineRefused."""
    config = config or ServiceConfig()
    _check_contents(plan)
    at = _home(plan, home)
    source = with_home(at, plan.mission_without_home)
    snap = Snapshot(vehicle.autopilot, vehicle.params, at, list(plan.fence), source, rally=list(plan.rally))
    try:
        planned = plan_vehicle(snap, config, source)
    except PlanRefused as exc:
        raise OfflineRefused(f"not planned: {exc}") from None
    notes = []
    if (warn := report.returns(planned.returns)) is not None:
        notes.append(warn.log)
    if hint := takeoff_without_course(source, vehicle.autopilot, at):
        notes.append(hint)
    rep = (
        report.unchanged(planned.summary)
        if planned.summary.inserted == 0
        else report.planned(planned.summary, uploaded=False)
    )
    out = replace(plan, home=at, mission=planned.mission.items)
    return OfflineResult(out, at, source, planned, vehicle, rep, approach(planned), tuple(notes))


def flown_legs(planned: Planned) -> list[Leg]:
    """The legs the planner routed (and the jumps it checked): the route the margin is kept on. A takeoff
    (climbed where the vehicle stands) and a zero-length leg are not routed."""
    return [leg for leg in (*planned.mission.legs, *planned.mission.jump_legs) if leg.planned]


def approach(planned: Planned) -> Approach:
    """The closest approach of the routed legs to every zone of the planned world (shapely, exact segments)."""
    return closest_approach(planned.world, flown_legs(planned))


def closest_approach(world: FenceWorld, legs: list[Leg]) -> Approach:
    from shapely.geometry import LineString, Point, Polygon

    best = Approach(math.inf, "")
    lines = [LineString([p[:2] for p in leg.polyline_m]) for leg in legs if len(leg.polyline_m) >= 2]
    if not lines:
        return best
    for zone in world.zones:
        if zone.kind == "circle":
            center, radius = zone.circle
            shape = Point(center).buffer(radius, quad_segs=256)
        else:
            shape = Polygon(zone.vertices_m)
        for line in lines:
            if zone.inclusion:
                d = shape.exterior.distance(line) if shape.contains(line) else -line.difference(shape).length
            else:
                d = line.distance(shape) if not line.intersects(shape) else -line.intersection(shape).length
            if d < best.closest_m:
                best = Approach(float(d), zone.describe())
    return best


def describe(result: OfflineResult) -> list[str]:
    """What `companion plan` prints on success: the report plan-once prints, then the figures."""
    p = result.planned
    a = result.approach
    lines = [result.report.text, result.report.log]
    lines.append(
        f"limits: R1 {p.limits.r1_m:.1f} m, R2 {p.limits.r2_m:.1f} m, speed {p.limits.speed_ms:.1f} m/s "
        f"({p.limits.kind.value}); clearance {p.world.clearance_m:.1f} m; {len(p.world.zones)} fence zones; "
        f"from {result.vehicle.source}"
    )
    if math.isfinite(a.closest_m):
        lines.append(
            f"closest approach: {a.closest_m:.1f} m from {a.zone} (margin {p.world.clearance_m:g} m)"
        )
    lines += [f"warning: {n}" for n in result.notes]
    return lines
