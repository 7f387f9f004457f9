"""What the service tells the operator: one short STATUSTEXT per outcome, and a fuller log line.

STATUSTEXT carries 50 characters per message (longer text is chunked, but
ground stations show the first chunk most prominently), so the ground
station line is the outcome in a few words and the log line says what to
do about it. Every line starts with "geoplan:" so an operator can filter
the ground station's messages for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypeVar

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.fence_geometry import breaks
from companion.geo.fence_world import FenceWorld
from companion.planning.mission import PlannedMission
from companion.planning.return_home import ReturnCheck

PREFIX = "geoplan: "
INFO = mavlink.MAV_SEVERITY_INFO
NOTICE = mavlink.MAV_SEVERITY_NOTICE
WARNING = mavlink.MAV_SEVERITY_WARNING
CRITICAL = mavlink.MAV_SEVERITY_CRITICAL
KEEP_PASSES = 8  # pass results the service keeps (status, tests): each holds its planned world

T = TypeVar("T")


class Recent(list[T]):
    """A list that keeps only its last `keep` items, so a service running for months holds bounded
    memory; `appended` counts every item ever added (a watcher finds the new ones by it)."""

    def __init__(self, keep: int = KEEP_PASSES) -> None:
        super().__init__()
        self.keep = keep
        self.appended = 0

    def append(self, item: T) -> None:
        super().append(item)
        self.appended += 1
        del self[: -self.keep]


@dataclass(frozen=True)
class Report:
    """One outcome: `text` for the ground station, `log` for the log, `severity` for both."""

    text: str
    log: str
    severity: int = INFO


@dataclass(frozen=True)
class PlanSummary:
    """What planning changed, in numbers an operator can check."""

    position_items: int  # in the new mission, home excluded
    inserted: int  # waypoints added
    zones_avoided: int  # zones the original straight legs broke (entered, or came within the clearance)
    original_length_m: float
    planned_length_m: float
    legs: int

    @property
    def length_change_pct(self) -> float:
        if self.original_length_m <= 0:
            return 0.0
        return 100.0 * (self.planned_length_m / self.original_length_m - 1.0)


def summarize(planned: PlannedMission, world: FenceWorld) -> PlanSummary:
    straight = [(leg.polyline_m[0], leg.polyline_m[-1]) for leg in planned.legs]
    original = sum(math.dist(a, b) for a, b in straight)
    new = sum(leg.length_m for leg in planned.legs)
    broken = sum(1 for zone in world.zones if any(breaks(zone, a, b, world.clearance_m) for a, b in straight))
    positions = sum(1 for it in planned.items[1:] if it.is_position)
    return PlanSummary(positions, planned.inserted_count, broken, original, new, len(planned.legs))


# ---------------------------------------------------------------- the messages


def planned(summary: PlanSummary, uploaded: bool = True) -> Report:
    pct = summary.length_change_pct
    pct_text = f"{pct:+.1f}%" if abs(pct) < 10 else f"{pct:+.0f}%"
    text = f"{PREFIX}{summary.inserted} wp added, {summary.zones_avoided} zones avoided, {pct_text} length"
    what = "uploaded and verified" if uploaded else "planned (dry run, not uploaded)"
    log = (
        f"mission {what}: {summary.legs} legs, {summary.inserted} waypoints added "
        f"({summary.position_items} position items now), {summary.zones_avoided} zones avoided, "
        f"length {summary.original_length_m:.0f} m -> {summary.planned_length_m:.0f} m ({pct:+.1f}%)"
    )
    return Report(text, log, INFO)


def unchanged(summary: PlanSummary) -> Report:
    return Report(
        f"{PREFIX}mission clear of fence, unchanged",
        f"mission unchanged: all {summary.legs} legs clear the fence with its margin; nothing uploaded",
        INFO,
    )


def refused(reason: str, what: str = "mission") -> Report:
    """Planning refused the input: nothing uploaded, the vehicle's mission untouched."""
    if reason.startswith("limits:"):
        hint = "Set the parameter on the vehicle or fix the value in the config's [limits] section."
    elif reason.startswith("planner error"):
        hint = "This is a geoplan bug: keep the backup and the log and report it."
    else:
        hint = "Fix it in the ground station and upload again; geoplan replans on the new upload."
    return Report(
        f"{PREFIX}not planned: {reason}",
        f"{what} not planned, nothing uploaded, the vehicle's mission is untouched: {reason}. {hint}",
        WARNING,
    )


def restored(detail: str, backup: object) -> Report:
    return Report(
        f"{PREFIX}upload failed, original mission restored",
        f"planned mission could not be verified on the vehicle ({detail}); the original mission is "
        f"back and verified (backup {backup})",
        WARNING,
    )


def upload_failed(detail: str, backup: object) -> Report:
    return Report(
        f"{PREFIX}UPLOAD FAILED: mission unknown, check it",
        f"the vehicle's mission is unknown: {detail}. Check the mission in the ground station before "
        f"flying; the original is in {backup}",
        CRITICAL,
    )


def link_error(detail: str) -> Report:
    return Report(f"{PREFIX}link error, will retry", f"MAVLink error: {detail}; retrying", WARNING)


def returns(check: ReturnCheck | None) -> Report | None:
    """A WARNING when the autopilot's own return would not keep the clearance (None when it would)."""
    if check is None or check.clear:
        return None
    setting = check.settings.route_setting
    if check.crossed_zones:
        share = f"{100 * check.crossing_share:.0f}%"
        text = f"{PREFIX}RTL from {share} crosses a zone: {setting.short}" if setting else ""
        if not text or len(text) > 50:
            text = f"{PREFIX}RTL from {share} of route crosses a zone"
    elif check.rally_problems:
        text = f"{PREFIX}rally point in a zone's margin"
    else:
        text = f"{PREFIX}RTL circle at home near a zone"
    log = (
        "the way home: " + "; ".join(check.problems()) + f". The mission's own RTL is planned "
        f"({check.settings.describe()}); a return the operator or a failsafe commands elsewhere is flown "
        "straight by the autopilot to home or the nearest rally point: add rally points that the route "
        "reaches in a straight line clear of the zones, and none inside a zone's margin (docs/return.md)."
    )
    if check.crossed_zones:
        log += (
            " While the service runs it reroutes such an RTL ([inflight] return_route); for a return "
            "flown without the companion: "
            + (setting.advice if setting else "this autopilot has no setting that keeps it on the route")
            + "."
        )
    return Report(text, log, WARNING)
