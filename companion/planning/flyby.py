"""Fixed wing: a lead point before each corner, so the autopilot starts its turn where the corner's arc starts.

A fixed-wing autopilot does not fly through a waypoint: it counts it reached
when it comes within the acceptance radius A (ArduPlane `WP_RADIUS`, PX4
`NAV_ACC_RAD`), then turns, as hard as it may (radius r = V^2 / (g tan phi)),
for the next waypoint and flies straight at it. At a corner V with turn
theta that turn starts A before V; where A is larger than r tan(theta / 2)
(for A = 90 m, r = 49 m: every turn below 122 degrees) it starts too early,
and the vehicle ends up on a line from the turn's end to the next waypoint,
inside the planned one by up to about A sin(theta) - r (1 - cos(theta)).

A lead point W = V + (A - d) u, with u the incoming direction and
d = r tan(theta / 2), inserted immediately before V, moves that switch to
where it belongs. The vehicle flies at W along the incoming line and comes
within A of it at V - d u, where the arc of radius r tangent to the incoming
and outgoing lines begins. V is then within d <= A and counts reached at
once, so the vehicle turns for the waypoint after V, which lies on the
outgoing line ahead of the arc's end: turning at r from the arc's start, it
first points at that waypoint where the arc ends, at V + d v on the outgoing
line, heading along it. Every led corner is flown as that arc, and the
vehicle is back on the planned line, heading along it, before the next
corner (consecutive arcs fit on a segment: the planner's arcs of radius
R1 >= r do). The uploaded segments stay on the planned lines: into V along
the incoming line (V -> W is its extension, never flown past V - d u), out
of V along the outgoing one.

Where the arc keeps the clearance:

- at a corner the planner made, the arc of radius r <= R1 lies between the
  planner's own arc of radius R1 and its sparse waypoints' polygon
  (planner.corners.sparse_waypoints), both of which keep the clearance;
- at an original waypoint (the corner between two legs, which no leg's
  plan sees) the arc is checked here, as is every extension V -> W.

A corner is not led where d > A (the turn is too sharp to start any later
than A before V), where the arc does not fit on its segments, or where the
extension does not keep the clearance; each such corner, and each arc at an
original waypoint that does not keep the clearance, is logged as a warning
with its position.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from companion.geo.fence_geometry import breaks
from companion.geo.fence_world import FenceWorld

log = logging.getLogger("geoplan.plan")

Point = tuple[float, float, float]

STRAIGHT_RAD = 1e-3  # a corner turning less than this is flown straight through: no lead
ARC_STEP_DEG = 2.0  # the arcs are checked as chords of at most this turn
CHECK_SLACK_M = 0.05  # the arcs' chords lie up to a few cm inside the arc


@dataclass(frozen=True)
class FlyBy:
    """The autopilot's acceptance radius and tightest turn, and the world the leads are checked in."""

    accept_m: float
    turn_m: float
    world: FenceWorld | None = None

    def lead(
        self, prev: Sequence[float], corner: Sequence[float], nxt: Sequence[float], original: bool = False
    ) -> Point | None:
        """The lead point for the corner `corner` between `prev` and `nxt` (ENU metres), or None.

        `original`: the corner is an original waypoint, whose turn no leg's
        plan has checked. The lead point has the corner's altitude.
        """
        p, v, n = (np.asarray(q, float) for q in (prev, corner, nxt))
        a, b = v[:2] - p[:2], n[:2] - v[:2]
        la, lb = float(np.hypot(*a)), float(np.hypot(*b))
        if la < 1e-6 or lb < 1e-6:
            return None
        u, w = a / la, b / lb
        theta = math.atan2(abs(float(u[0] * w[1] - u[1] * w[0])), float(u @ w))
        if theta < STRAIGHT_RAD or self.accept_m <= 0:
            return None
        d = self.turn_m * math.tan(theta / 2)
        where = f"turn of {math.degrees(theta):.0f} deg at ({v[0]:.0f} E, {v[1]:.0f} N)"
        if d > self.accept_m:
            log.warning(
                "fixed wing: %s not led: the turn needs %.0f m, more than the acceptance radius %.0f m; "
                "the vehicle turns %.0f m before it and flies inside the planned corner",
                where,
                d,
                self.accept_m,
                self.accept_m,
            )
            return None
        if d > la or d > lb:
            log.warning(
                "fixed wing: %s not led: its arc (%.0f m each side) does not fit on the legs", where, d
            )
            return None
        lead = v[:2] + (self.accept_m - d) * u
        if self.world is not None:
            if self._breaks(v[:2], lead):
                log.warning(
                    "fixed wing: %s not led: the lead point %.0f m beyond it is within the clearance",
                    where,
                    self.accept_m - d,
                )
                return None
            arc = turn_arc(p, v, n, self.turn_m) if original else np.zeros((0, 2))
            if any(self._breaks(s, e) for s, e in zip(arc[:-1], arc[1:])):
                log.warning(
                    "fixed wing: %s: the vehicle's turn (radius %.0f m) comes within the clearance",
                    where,
                    self.turn_m,
                )
        return (float(lead[0]), float(lead[1]), float(v[2]))

    def _breaks(self, a: np.ndarray, b: np.ndarray) -> bool:
        world = self.world
        if world is None:  # no fence: nothing to come near
            return False
        c = world.clearance_m - CHECK_SLACK_M
        return any(breaks(zone, a, b, c) for zone in world.zones)


def turn_arc(
    prev: np.ndarray | Sequence[float],
    corner: np.ndarray | Sequence[float],
    nxt: np.ndarray | Sequence[float],
    radius_m: float,
) -> np.ndarray:
    """(k, 2) points on the arc of `radius_m` tangent to prev->corner and corner->nxt (ground track)."""
    p, v, n = (np.asarray(q, float)[:2] for q in (prev, corner, nxt))
    u = (v - p) / np.linalg.norm(v - p)
    w = (n - v) / np.linalg.norm(n - v)
    cross = float(u[0] * w[1] - u[1] * w[0])
    theta = math.atan2(abs(cross), float(u @ w))
    side = 1.0 if cross > 0 else -1.0  # +1: left turn
    start = v - radius_m * math.tan(theta / 2) * u
    centre = start + side * radius_m * np.array([-u[1], u[0]])
    a0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
    steps = max(1, math.ceil(math.degrees(theta) / ARC_STEP_DEG))
    angles = a0 + side * theta * np.linspace(0.0, 1.0, steps + 1)
    return centre + radius_m * np.column_stack([np.cos(angles), np.sin(angles)])
