"""In flight: may a planned mission be uploaded now? The `[inflight]` policy and what the operator is told.

Decided just before every upload from a fresh `FlightState` (docs/deploy.md, "In flight"):

- a vehicle that is armed inside a fence zone or within its margin: no upload
  under any policy, a CRITICAL STATUSTEXT naming the zone; the autopilot's own
  fence action (FENCE_ACTION) stays in charge;
- "replan" (the default): a new fence that puts a zone on the route ahead of
  a vehicle flying the service's plan (ArduCopter, ArduPlane, PX4; in the
  mission mode or the autopilot's loiter hold) is avoided: the vehicle is held
  and replanned from where it is (`companion.service.replan`); any other
  change in flight is deferred as under "defer";
- "defer": while the vehicle is airborne (armed, and not known to be on the
  ground) nothing is uploaded, a WARNING says so, and the service replans by
  itself once the vehicle is disarmed or landed; a zone on the route ahead is
  flown into unless the operator acts;
- "refuse": while the vehicle is armed nothing is uploaded, a WARNING says
  so, and nothing is replanned later: the operator uploads again on the ground.

Whenever a change leaves the route ahead as it was and a zone lies on it, a
CRITICAL STATUSTEXT names the zone with its distance and time along the
route, repeated as the vehicle closes in (`companion.service.zone_ahead`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from companion.geo.fence_items import FenceError
from companion.geo.fence_world import FenceWorld, fence_to_world
from companion.geo.geodesy import GeoPoint, horizontal_to_enu
from companion.mavlink.items import MissionItem
from companion.service import report
from companion.service.config import ServiceConfig
from companion.service.flight_state import FlightState

POLICIES = ("defer", "refuse", "replan")


class Verdict(Enum):
    UPLOAD = "upload"  # on the ground, or disarmed: go ahead
    DEFER = "defer"  # not now; replan when disarmed or landed
    REFUSE = "refuse"  # not now, and not later by itself


@dataclass(frozen=True)
class Decision:
    verdict: Verdict
    report: report.Report | None = None  # None with UPLOAD
    in_zone: bool = False  # the vehicle is inside a zone or its margin


def inside_zone(state: FlightState, world: FenceWorld, home: GeoPoint) -> str | None:
    """The zone (and margin) the vehicle is in, as FenceWorld.violation words it, or None."""
    if state.position is None:
        return None
    e, n = horizontal_to_enu(state.position.lat_deg, state.position.lon_deg, home)
    why = world.violation((float(e), float(n)))
    return why


def holds(state: FlightState, policy: str) -> bool:
    """Whether the policy keeps holding an upload back in this state (zones aside)."""
    return state.armed if policy == "refuse" else state.airborne


def world_of(
    fence: list[MissionItem], home: GeoPoint, params: dict[str, float], config: ServiceConfig
) -> FenceWorld | None:
    """The fence as zones (None: the fence itself is refused)."""
    try:
        p = config.planning
        return fence_to_world(fence, home, params, p.margin_m, circle_sagitta_m=p.circle_sagitta_m)
    except FenceError:
        return None


def decide(
    state: FlightState,
    policy: str,
    world: FenceWorld | None,
    home: GeoPoint,
    why: str = "",
    zones_only: bool = False,
) -> Decision:
    """Whether to upload now, and the report when not. `why`: what changed ("new fence");
    `zones_only`: only an armed vehicle inside a zone holds the pass (planning refused it anyway)."""
    what = why or "mission or fence changed"
    if state.armed and world is not None:
        zone = inside_zone(state, world, home)
        if zone is not None:
            verdict = Verdict.REFUSE if policy == "refuse" else Verdict.DEFER
            return Decision(verdict, in_zone(zone, state), in_zone=True)
    if zones_only:
        return Decision(Verdict.UPLOAD)
    if policy == "refuse" and state.armed:
        return Decision(Verdict.REFUSE, refused_armed(what, state))
    if policy in ("defer", "replan") and state.airborne:  # "replan": `companion.service.replan` acts
        return Decision(Verdict.DEFER, deferred(what, state))
    return Decision(Verdict.UPLOAD)


# ---------------------------------------------------------------- the messages


def deferred(what: str, state: FlightState) -> report.Report:
    return report.Report(
        f"{report.PREFIX}{_short(what)} in flight: replan deferred until landed/disarmed",
        f"{what} while the vehicle flies ({state.describe()}): nothing uploaded, the mission on the "
        "vehicle is untouched; geoplan replans once the vehicle is disarmed or landed (inflight.policy "
        '"defer")',
        report.WARNING,
    )


def refused_armed(what: str, state: FlightState) -> report.Report:
    return report.Report(
        f"{report.PREFIX}{_short(what)} while armed: not uploaded",
        f"{what} while the vehicle is armed ({state.describe()}): nothing uploaded, the mission on "
        'the vehicle is untouched (inflight.policy "refuse"); upload again once disarmed to replan',
        report.WARNING,
    )


def in_zone(zone: str, state: FlightState) -> report.Report:
    return report.Report(
        f"{report.PREFIX}VEHICLE {zone}; no plan uploaded",
        f"the vehicle is {zone} ({state.describe()}): no plan uploaded, the mission on the vehicle "
        "is untouched; the autopilot's fence action stays in charge",
        report.CRITICAL,
    )


def resumed(state: FlightState) -> str:
    return f"vehicle {state.describe()}: running the deferred replan"


def _short(what: str) -> str:
    if "fence" in what and "mission" in what:
        return "plan changed"
    return "fence changed" if "fence" in what else "mission changed"
