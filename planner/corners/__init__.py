"""Corner fixes for the vehicle's turning radii (paper Sec. 2.2): a polyline -> a flyable path.

The path is treated as a ground track plus a height profile, so a corner
that turns in both planes splits its turn: the ground track (x, y) gets an
arc of radius R1 at every corner, the profile (s, z), with s the horizontal
distance flown along the filleted ground track, an arc of radius R2 at every
corner (2D scenes have the ground track only). Horizontal curvature is then
at most 1/R1 and vertical curvature at most 1/R2 everywhere.

Fixes, in order, until every arc fits and the whole curve keeps the clearance:

1. the arc tangent to both neighbouring segments (tangent length R tan(theta/2));
2. where it cuts into the clearance of the obstacle it turns round, the
   corner moves outward along its bisector, first by R (sec(theta/2) - 1), so
   the arc passes where the corner was, then by doubling steps;
3. where two neighbouring arcs overlap on a short segment (the paper's
   W < R1: the turn cannot wait for the corner) and both turn the same way,
   the turn begins early: the two corners merge into the intersection of the
   incoming and outgoing lines, one turn starting before the first corner;
4. the vertical manoeuvre (3D paths with R2 > 0; the paper's W < R1 and
   D < R1, where no horizontal turn fits the passage): a ground-track turn
   whose arc still cuts the clearance keeps its arc of radius R1 but is
   flown level at the lowest altitude where that arc is clear (over the
   obstacle it cut, at most at the ceiling), climbing to it on the line
   before the turn and descending from it on the line after, with profile
   arcs of radius R2 and at most `VERTICAL_CLIMB_DEG` of climb; the
   passage is entered from above. Its corners are labelled "vertical";
5. otherwise the `replan` callable is asked for a polyline with a wider
   detour, and the fixes run again on it;
6. when that fails too, `TurnFailure` names the corner.

The curve is checked by the collision world as chains of short capsules whose
radius is the clearance plus each chord's sagitta, so the clearance holds on
the flown arcs, not only on the chords. Waypoints sample the arcs so that
consecutive segments turn by at most `MAX_STEP_DEG` per plane (well under 10
degrees in all): three consecutive waypoints on an arc lie on it, so their
circumradius is its radius. See docs/corners.md.

- `curve`: the fillets and the flown curve (`Curve`), `FlyablePath`, `TurnFailure`;
- `fixes`: fixes 2 to 4 on one polyline;
- `flyable`: `make_flyable`, which runs them (and the replan of fix 5), and
  the autopilot's sparse waypoints.
"""

from planner.corners.curve import Arc, FlyablePath, TurnFailure
from planner.corners.flyable import make_flyable, sparse_waypoints

__all__ = ["Arc", "FlyablePath", "TurnFailure", "make_flyable", "sparse_waypoints"]
