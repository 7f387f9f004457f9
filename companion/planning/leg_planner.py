"""The seam between the companion and the planner: vehicle -> limits, fence -> world, one leg -> points.

The companion knows nothing of fcl and the planner nothing of MAVLink; this
module is the only place that calls `planner.planning`. `plan_leg` is kept to
one small function so it follows the planner's API as that evolves.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.fence_world import FenceWorld
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.planning.limits import LimitsConfig, LimitsError, VehicleKind, VehicleLimits, derive_limits
from companion.planning.mission import LegFailure, PlanLeg

log = logging.getLogger("geoplan.plan")

WIDEN_RETRIES = (1.0, 1.1, 1.25)  # of the extra clearance, tried in turn before the fence's own clearance

Point = tuple[float, float, float]

_FIXED_WING_TYPES = frozenset(
    getattr(mavlink, name)
    for name in (
        "MAV_TYPE_FIXED_WING",
        "MAV_TYPE_VTOL_DUOROTOR",
        "MAV_TYPE_VTOL_QUADROTOR",
        "MAV_TYPE_VTOL_TILTROTOR",
        "MAV_TYPE_VTOL_GYRODYNE",
        "MAV_TYPE_VTOL_RESERVED2",
        "MAV_TYPE_VTOL_RESERVED3",
        "MAV_TYPE_VTOL_RESERVED4",
        "MAV_TYPE_VTOL_RESERVED5",
    )
    if hasattr(mavlink, name)
)  # VTOLs fly their missions as planes
_MULTIROTOR_TYPES = frozenset(
    {
        mavlink.MAV_TYPE_QUADROTOR,
        mavlink.MAV_TYPE_COAXIAL,
        mavlink.MAV_TYPE_HELICOPTER,
        mavlink.MAV_TYPE_HEXAROTOR,
        mavlink.MAV_TYPE_OCTOROTOR,
        mavlink.MAV_TYPE_TRICOPTER,
        mavlink.MAV_TYPE_DODECAROTOR,
        mavlink.MAV_TYPE_DECAROTOR,
        mavlink.MAV_TYPE_GENERIC_MULTIROTOR,
    }
)


def vehicle_kind(autopilot: Autopilot, config: LimitsConfig | None = None) -> VehicleKind:
    """Which parameter set the limits come from, by the heartbeat's autopilot and airframe.

    Other airframes (rovers, boats, airships) are refused unless the config
    fixes R1, R2 and the speed, in which case no parameter is read.
    """
    px4 = autopilot.flavour is Flavour.PX4
    if autopilot.vehicle_type in _FIXED_WING_TYPES:
        return VehicleKind.PX4_FIXED_WING if px4 else VehicleKind.ARDUPLANE
    if autopilot.vehicle_type in _MULTIROTOR_TYPES:
        return VehicleKind.PX4_MULTICOPTER if px4 else VehicleKind.ARDUCOPTER
    cfg = config or LimitsConfig()
    if cfg.r1_m is not None and cfg.r2_m is not None and cfg.speed_ms is not None:
        return VehicleKind.ARDUCOPTER  # every limit is fixed: the kind is not consulted
    raise LimitsError(
        f"vehicle type {autopilot.vehicle_name} has no turning-limit parameters geoplan knows: "
        "set limits.r1_m, limits.r2_m and limits.speed_ms in the config"
    )


def vehicle_limits(
    autopilot: Autopilot, params: Mapping[str, float], config: LimitsConfig | None = None
) -> VehicleLimits:
    """R1, R2 and speed for this vehicle from its parameters and the config's overrides."""
    return derive_limits(vehicle_kind(autopilot, config), params, config)


@dataclass(frozen=True)
class LegPlanner:
    """Plans one leg at a time in `world` with the vehicle's turning radii; the `PlanLeg` mission.py calls.

    `extra_clearance_m` widens the clearance for the path (the buffer for
    corner cutting, companion/planning/corner_cut.py); a leg whose ends lie within the widened
    clearance, or that cannot be planned with it, is planned with the
    fence's own clearance instead.
    """

    world: FenceWorld
    r1_m: float
    r2_m: float
    method: str = "subgoal"
    extra_clearance_m: float = 0.0

    def __call__(
        self, start_enu: np.ndarray | Sequence[float], goal_enu: np.ndarray | Sequence[float]
    ) -> list[Point] | LegFailure:
        start, goal = _point(start_enu), _point(goal_enu)
        if self.extra_clearance_m > 0:
            failure = LegFailure("a leg end lies within the widened clearance")
            for (
                scale
            ) in WIDEN_RETRIES:  # a slightly wider clearance where the search fails on a degenerate case
                extra = self.extra_clearance_m * scale
                wide = replace(self.world, clearance_m=self.world.clearance_m + extra)
                if wide.violation(start) is not None or wide.violation(goal) is not None:
                    break
                got = plan_leg(wide, start, goal, self.r1_m, self.r2_m, self.method)
                if not isinstance(got, LegFailure):
                    return got
                failure = got
                log.info("leg with the widened clearance (+%.1f m): %s", extra, failure.reason)
            log.info("leg: planning with the fence's clearance (%s)", failure.reason)
        return plan_leg(self.world, start, goal, self.r1_m, self.r2_m, self.method)


def _point(p: np.ndarray | Sequence[float]) -> Point:
    """An ENU point as plain floats."""
    return float(p[0]), float(p[1]), float(p[2])


def plan_leg(
    world: FenceWorld,
    start: Sequence[float],
    goal: Sequence[float],
    r1_m: float,
    r2_m: float,
    method: str = "subgoal",
) -> list[Point] | LegFailure:
    """The intermediate waypoints (ENU metres) of one leg, [] when the straight line is clear.

    A leg end inside a zone (or within the clearance of one) is a
    `LegFailure` with the zone named, as is a leg the planner cannot solve;
    the planner's scene check (`SceneError`) propagates as an exception.
    """
    from planner.planning import plan  # imported here: the companion's other commands do not need fcl
    from planner.scene import Scene

    for name, point in (("start", start), ("goal", goal)):
        why = world.violation(point)
        if why is not None:
            return LegFailure(
                f"leg {name} ({point[0]:.0f} E, {point[1]:.0f} N, {point[2]:.0f} up m) is {why}"
            )
    scene = Scene.from_dict(world.scene(start, goal, r1_m, r2_m))
    result = plan(scene, method=method)
    if not result.ok:
        return LegFailure(f"{result.status.value}: {result.reason}" if result.reason else result.status.value)
    waypoints = result.extra.get("waypoints") if isinstance(result.extra, dict) else None
    path = waypoints if waypoints else result.path  # the autopilot's waypoints when the planner gives them
    return [_point(p) for p in path[1:-1]]


def make_leg_planner(world: FenceWorld, limits: VehicleLimits, method: str = "subgoal") -> PlanLeg:
    return LegPlanner(world, limits.r1_m, limits.r2_m, method)
