"""A downloaded mission -> the same mission with planned waypoints on every leg.

Input is the mission as an ArduPilot vehicle stores it: items numbered
0..n-1, seq 0 = home. The position items (`MissionItem.is_position`) are
the legs' ends; home is where the first leg starts. For every leg a
caller-supplied `plan_leg(start_enu, goal_enu)` returns the intermediate
points (x east, y north, z up relative to home, metres; [] when the
straight line is clear), or a `LegFailure`, or raises.

Rules (why each matters is in the comments where it is applied):

- Planned waypoints are MAV_CMD_NAV_WAYPOINT items in the frame of the
  leg's end item, inserted immediately before that end item, i.e. after
  any DO_/CONDITION_ items that follow the leg's start: those still run at
  the same moment (when the leg starts). Relative frames carry z as is;
  MAV_FRAME_GLOBAL(_INT) (AMSL) carry z + home altitude.
- Every original item is kept, with its params, in its order.
- DO_JUMP param1 (a seq) is renumbered to the new seq of the same item.
  The flight a jump causes (from the last position before the DO_JUMP to
  the first position at or after its target) is checked with plan_leg
  too; a jump whose straight flight is blocked cannot be fixed by inserting
  items (they would also be flown when the jump is not taken) and fails
  the plan.
- A position item at lat = lon = 0 means "here" in ArduPilot (e.g. a
  TAKEOFF at the current position): its position is the previous leg end's
  x, y at the item's own altitude.
- The leg into a TAKEOFF (NAV_TAKEOFF, NAV_VTOL_TAKEOFF) is not planned:
  the vehicle climbs where it stands, and the next leg starts there, not at
  a position the takeoff item may hold (ArduPilot ignores it; PX4 flies on
  to it after the climb, a leg not planned here).
- A zero-length leg is not planned.
- Terrain-relative and local frames are refused (their altitude relative
  to home is unknown here), as is a mission with no position items.
- The flight home after a NAV_RETURN_TO_LAUNCH is a leg too: from the last
  position before it to home at the return altitude (`return_z` of the
  leg's start altitude, return_home.py). Its planned waypoints go before
  the RTL item, in the frame of that last position item, so the autopilot's
  own straight return starts from the last of them, where the way home is
  clear.
- Not planned: CONDITION_DISTANCE now counts to the next *inserted* waypoint.

A leg that cannot be planned fails the whole plan with `MissionPlanError`
naming the leg (from seq X to seq Y, original numbering) and the reason.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError
from companion.geo.geodesy import GeoPoint, enu_to_horizontal, horizontal_to_enu
from companion.mavlink.command_ids import CMD_DO_JUMP, CMD_RTL, CMD_WAYPOINT, TAKEOFF_COMMANDS
from companion.mavlink.items import MissionItem

RELATIVE_FRAMES = frozenset(
    {mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
)
AMSL_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT})

Point = tuple[float, float, float]


class MissionPlanError(InputError):
    """The mission cannot be planned; the message names the leg or item and the reason."""


@dataclass(frozen=True)
class LegFailure:
    """What plan_leg returns when a leg has no path (instead of raising)."""

    reason: str


PlanLeg = Callable[[np.ndarray, np.ndarray], "Sequence[Sequence[float]] | LegFailure"]


@dataclass(frozen=True)
class Leg:
    """One planned leg, original seq numbers, ENU metres relative to home."""

    from_seq: int
    to_seq: int
    polyline_m: tuple[Point, ...]  # start, intermediate points, goal
    planned: bool  # False: not sent to plan_leg (takeoff, zero length)

    @property
    def inserted(self) -> int:
        """Waypoints inserted into this leg (planned, and a fixed wing's arcs at its ends)."""
        return len(self.polyline_m) - 2

    @property
    def length_m(self) -> float:
        p = np.asarray(self.polyline_m)
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


@dataclass(frozen=True)
class PlannedMission:
    """The new mission (seq 0 = home) and what was done to it."""

    items: list[MissionItem]
    legs: tuple[Leg, ...]
    seq_map: dict[int, int] = field(default_factory=dict)  # original seq -> new seq
    jump_legs: tuple[Leg, ...] = ()

    @property
    def inserted_count(self) -> int:
        return sum(leg.inserted for leg in self.legs)

    @property
    def leg_count(self) -> int:
        return len(self.legs)


def item_z_m(item: MissionItem, home: GeoPoint) -> float:
    """Altitude above home of a position item, from its frame."""
    if item.frame in RELATIVE_FRAMES:
        return float(item.alt_m)
    if item.frame in AMSL_FRAMES:
        return float(item.alt_m) - home.alt_m
    raise MissionPlanError(
        f"item seq {item.seq}: frame {item.frame} is not supported for planning "
        "(use relative or AMSL altitude)"
    )


def _alt_in_frame(z_m: float, frame: int, home: GeoPoint) -> float:
    return z_m + home.alt_m if frame in AMSL_FRAMES else z_m


def leg_ends(items: Sequence[MissionItem], home: GeoPoint) -> dict[int, Point]:
    """ENU position of every position item, by list index (0,0 items resolved to 'here')."""
    pos_idx = [i for i, it in enumerate(items) if i > 0 and it.is_position]
    if not pos_idx:
        raise MissionPlanError("mission has no position items: nothing to plan")
    for i in pos_idx:
        it = items[i]
        if not (
            math.isfinite(it.lat_deg)
            and math.isfinite(it.lon_deg)
            and abs(it.lat_deg) <= 90
            and abs(it.lon_deg) <= 180
        ):
            raise MissionPlanError(
                f"item seq {it.seq}: latitude/longitude ({it.lat_deg}, {it.lon_deg}) invalid"
            )
    real = [i for i in pos_idx if not (items[i].lat_deg == 0.0 and items[i].lon_deg == 0.0)]
    xy: dict[int, tuple[float, float]] = {}
    if real:
        e, n = horizontal_to_enu([items[i].lat_deg for i in real], [items[i].lon_deg for i in real], home)
        xy = {i: (float(x), float(y)) for i, x, y in zip(real, np.atleast_1d(e), np.atleast_1d(n))}
    out: dict[int, Point] = {}
    prev_xy = (0.0, 0.0)  # home
    for i in pos_idx:
        here = xy.get(i, prev_xy)  # lat = lon = 0: at the previous leg end
        if items[i].command in TAKEOFF_COMMANDS:
            here = prev_xy  # climbs where it stands, whatever position the item holds
        out[i] = (here[0], here[1], item_z_m(items[i], home))
        prev_xy = here
    return out


def _call(plan_leg: PlanLeg, start: Point, goal: Point, what: str) -> list[Point]:
    try:
        got = plan_leg(np.array(start), np.array(goal))
    except Exception as exc:  # the planner's own error: report it as this leg's failure
        raise MissionPlanError(f"{what}: {exc}") from exc
    if isinstance(got, LegFailure):
        raise MissionPlanError(f"{what}: {got.reason}")
    pts = [tuple(float(c) for c in p) for p in got]
    if pts and len(pts[0]) == len(start) and np.allclose(pts[0], start, atol=1e-6):
        pts = pts[1:]  # tolerate a planner that returns the whole path
    if pts and len(pts[-1]) == len(goal) and np.allclose(pts[-1], goal, atol=1e-6):
        pts = pts[:-1]
    return [_to_3d(p, start, goal, pts, k, what) for k, p in enumerate(pts)]


def _to_3d(p: tuple[float, ...], start: Point, goal: Point, pts: list, k: int, what: str) -> Point:
    if len(p) == 3:
        if not all(math.isfinite(c) for c in p):
            raise MissionPlanError(f"{what}: planner returned a non-finite point {p}")
        return (p[0], p[1], p[2])
    if len(p) != 2:
        raise MissionPlanError(f"{what}: planner returned a point with {len(p)} coordinates")
    # A 2D path: the altitude goes linearly with the distance flown.
    xy = [start[:2]] + [q[:2] for q in pts] + [goal[:2]]
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(np.asarray(xy), axis=0), axis=1))])
    f = d[k + 1] / d[-1] if d[-1] > 0 else 0.0
    return (p[0], p[1], start[2] + f * (goal[2] - start[2]))


def plan_mission(
    items: Sequence[MissionItem],
    home: GeoPoint,
    plan_leg: PlanLeg,
    return_z: Callable[[float], float] | None = None,
) -> PlannedMission:
    """Insert planned waypoints on every leg of `items` (seq 0 = home) and on the way home after each
    RTL, flown at `return_z(z)` of the altitude z it starts from (default: z); see the module docstring."""
    items = list(items)
    if not items:
        raise MissionPlanError("mission is empty (it needs seq 0 = home and position items)")
    for i, it in enumerate(items):
        if it.seq != i:
            raise MissionPlanError(f"item at index {i}: seq is {it.seq}, items must be numbered 0..n-1")
    ends = leg_ends(items, home)

    # Plan every leg, keyed by the index of its end item.
    legs: list[Leg] = []
    inserts: dict[int, list[Point]] = {}
    insert_frame: dict[int, int] = {}  # the frame of the inserted waypoints where not the item's own
    prev_idx, prev_pt = 0, (0.0, 0.0, 0.0)
    for i in sorted(ends):
        goal = ends[i]
        what = f"leg from seq {prev_idx} to seq {i}"
        if items[i].command in TAKEOFF_COMMANDS or math.dist(prev_pt, goal) < 1e-6:
            mid, planned = [], False
        else:
            mid, planned = _call(plan_leg, prev_pt, goal, what), True
        inserts[i] = mid
        legs.append(Leg(prev_idx, i, (prev_pt, *mid, goal), planned))
        prev_idx, prev_pt = i, goal
    for i in (k for k, it in enumerate(items) if k > 0 and it.command == CMD_RTL):
        leg = _return_leg(ends, i, return_z or (lambda z: z), plan_leg)
        if leg is not None:
            inserts[i] = list(leg.polyline_m[1:-1])
            insert_frame[i] = items[leg.from_seq].frame
            legs.append(leg)

    # Build the new list and the seq map.
    out: list[MissionItem] = []
    seq_map: dict[int, int] = {}
    for i, it in enumerate(items):
        frame = insert_frame.get(i, it.frame)
        for p in inserts.get(i, ()):
            lat, lon = enu_to_horizontal(p[0], p[1], home)
            out.append(
                MissionItem(
                    seq=len(out),
                    command=CMD_WAYPOINT,
                    frame=frame,
                    lat_deg=float(lat),
                    lon_deg=float(lon),
                    alt_m=_alt_in_frame(p[2], frame, home),
                    mission_type=it.mission_type,
                )
            )
        seq_map[i] = len(out)
        out.append(replace(it, seq=len(out)))

    # Renumber DO_JUMP targets; check the flights the jumps cause.
    jump_legs: list[Leg] = []
    for i, it in enumerate(items):
        if it.command != CMD_DO_JUMP:
            continue
        target = it.params[0]
        if not (math.isfinite(target) and target == int(target) and int(target) in seq_map):
            raise MissionPlanError(f"item seq {i}: DO_JUMP target {target:g} is not an item of the mission")
        t = int(target)
        new = out[seq_map[i]]
        out[seq_map[i]] = replace(new, params=(float(seq_map[t]), *new.params[1:]))
        jump_legs.append(_jump_leg(items, ends, i, t, plan_leg))
    return PlannedMission(out, tuple(legs), seq_map, tuple(jump_legs))


def _return_leg(
    ends: dict[int, Point], rtl_idx: int, return_z: Callable[[float], float], plan_leg: PlanLeg
) -> Leg | None:
    """The flight home after the RTL at `rtl_idx`, from the last position before it (None: no flight)."""
    before = [k for k in ends if k < rtl_idx]
    if not before:
        return None
    start_idx = max(before)
    start = ends[start_idx]
    goal = (0.0, 0.0, float(return_z(start[2])))
    if math.hypot(start[0], start[1]) < 1e-6:
        return Leg(start_idx, rtl_idx, (start, goal), False)
    what = f"return home (RTL seq {rtl_idx}) from seq {start_idx}"
    mid = _call(plan_leg, start, goal, what)
    return Leg(start_idx, rtl_idx, (start, *mid, goal), True)


def _jump_leg(
    items: list[MissionItem], ends: dict[int, Point], jump_idx: int, target: int, plan_leg: PlanLeg
) -> Leg:
    before = [k for k in ends if k < jump_idx]
    after = [k for k in ends if k >= target]
    start_idx = max(before) if before else 0
    start = ends[start_idx] if before else (0.0, 0.0, 0.0)
    if not after:
        return Leg(start_idx, target, (start, start), False)
    goal_idx = min(after)
    goal = ends[goal_idx]
    what = f"jump (DO_JUMP seq {jump_idx}) from seq {start_idx} to seq {goal_idx}"
    if items[goal_idx].command in TAKEOFF_COMMANDS or math.dist(start, goal) < 1e-6:
        return Leg(start_idx, goal_idx, (start, goal), False)
    mid = _call(plan_leg, start, goal, what)
    if mid:
        raise MissionPlanError(
            f"{what}: the straight flight is blocked by the fence and a jump's flight "
            "cannot be re-routed; move the jump target or add waypoints before the DO_JUMP"
        )
    return Leg(start_idx, goal_idx, (start, goal), True)
