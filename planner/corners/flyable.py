"""`make_flyable`: the corner fixes in order, then the waypoints an autopilot flies (`sparse_waypoints`)."""

from __future__ import annotations

import math

import numpy as np

from planner.corners.curve import (
    MAX_STEP_DEG,
    SPARSE_MAX_TURN_DEG,
    Arc,
    Array,
    Curve,
    FlyablePath,
    Replan,
    TurnFailure,
)
from planner.corners.fixes import apply_fixes, vertical_manoeuvre

MIN_SEGMENT_M = 1e-3  # no two consecutive points of a returned path (samples or waypoints) are closer


def clean_path(pts: Array, world=None, min_segment: float = MIN_SEGMENT_M) -> Array:
    """`pts` without points closer than `min_segment` to the previous kept one (start and goal stay).

    A point closer to the goal than `min_segment` gives way to the goal. The
    chords that replace dropped points are checked with `world` (when given):
    if one is not free, only exact repeats (1e-9) are removed. No repeated
    point is left, so every segment has a heading.
    """
    pts = np.asarray(pts, float)
    if len(pts) < 2:
        return pts
    keep = [0]
    for i in range(1, len(pts) - 1):
        if math.dist(pts[i], pts[keep[-1]]) >= min_segment:
            keep.append(i)
    last = len(pts) - 1
    while len(keep) > 1 and math.dist(pts[last], pts[keep[-1]]) < min_segment:
        keep.pop()
    if math.dist(pts[last], pts[keep[-1]]) > 0.0:
        keep.append(last)
    if len(keep) == len(pts):
        return pts
    out = pts[keep]
    if world is not None and len(out) > 1:
        merged = np.flatnonzero(np.diff(keep) > 1)
        if not all(world.segment_free(out[j], out[j + 1]) for j in merged.tolist()):
            return clean_path(pts, None, 1e-9)
    return out


def _arcs(curve: Curve, poly: Array) -> tuple[Arc, ...]:
    g = curve.ground
    dim = poly.shape[1]
    prof = curve.profile
    # (plane, corner, radius, angle, centre, start and end in s (ground) or tau (profile)); the world points of
    # every start and end are looked up together below.
    found = []
    for gi in np.flatnonzero(g.theta[1:-1] > 0).tolist():
        gi += 1
        found.append(
            (
                "horizontal",
                curve.groups[gi][0],
                g.radius,
                math.degrees(g.theta[gi]),
                g.centers[gi],
                g.knots[2 * gi - 1],
                g.knots[2 * gi],
            )
        )
    n_h = len(found)
    if prof is not None and dim == 3:
        for i in np.flatnonzero(prof.theta[1:-1] > 1e-6).tolist():
            i += 1
            found.append(
                (
                    "vertical",
                    i,
                    prof.radius,
                    math.degrees(prof.theta[i]),
                    prof.centers[i],
                    prof.knots[2 * i - 1],
                    prof.knots[2 * i],
                )
            )
    if not found:
        return ()
    ends = np.array([e for f in found for e in f[5:]], float)
    if prof is None:
        where = g.evaluate(ends).tolist()
    else:
        step = math.radians(0.5)
        if curve.table is not None and step == math.radians(MAX_STEP_DEG) / 8:
            table_tau, table_s = curve.table
        else:
            table_tau = prof.arc_samples(step)
            table_s = prof.evaluate(table_tau)[:, 0]
        tau = ends.copy()
        tau[: 2 * n_h] = np.interp(ends[: 2 * n_h], table_s, table_tau)  # ground arcs' ends: s -> tau
        sz = prof.evaluate(tau)
        where = np.column_stack([g.evaluate(sz[:, 0]), sz[:, 1]]).tolist()
    out = [
        Arc(
            plane,
            corner,
            radius,
            angle,
            tuple(where[2 * j]),
            tuple(where[2 * j + 1]),
            (float(center[0]), float(center[1])),
        )
        for j, (plane, corner, radius, angle, center, _, _) in enumerate(found)
    ]
    return tuple(sorted(out, key=lambda a: a.corner))


def sparse_waypoints(
    curve: Curve, world, max_turn_deg: float = SPARSE_MAX_TURN_DEG, profile_corners: Array | None = None
) -> Array:
    """The few waypoints an autopilot needs to fly `curve` (start, corners, goal).

    Each ground-track arc (radius R, angle theta) is split into n =
    ceil(theta / max_turn_deg) equal pieces of angle phi and stands for the
    n vertices of its tangent polygon: where the tangents at the pieces' ends
    meet, R / cos(phi / 2) from the centre at each piece's middle angle. A
    vehicle that turns at radius R from the straight line into each vertex
    flies the arc itself (the tangent length R tan(phi / 2) is half a side),
    the straight lines between vertices run along the path's own lines and
    the arcs' tangents, and three consecutive vertices lie on a circle of
    radius R / cos(phi / 2) >= R. With n = 1 the vertex is the (fixed)
    corner. The altitude of a vertex is the path's at the piece's middle;
    between vertices it goes linearly. When a straight line between
    vertices does not keep the world's clearance, the arcs' own samples are
    kept instead (`_sparse_samples`).

    `profile_corners` (polyline vertices on the ground track's straight
    lines, such as the vertical manoeuvre's, fix 4) are kept too, in their
    place along the track: there the autopilot's climb or descent begins or
    ends.
    """
    pts = curve.points
    m = len(pts)
    if m <= 2:
        return pts.copy()
    g = curve.ground
    h = curve.h_arc
    limit = math.radians(max_turn_deg)
    out = [(0.0, pts[0])]  # (ground-track distance, waypoint)
    for p in () if profile_corners is None else profile_corners:
        d = np.linalg.norm(g.pts - p[:2], axis=1)
        out.append((float(g.mid_s[int(np.argmin(d))]), np.asarray(p, float)))
    k = 0
    while k < m - 1:
        gi = int(h[k])
        if gi < 0:
            k += 1
            continue
        j = k
        while j < m - 1 and int(h[j]) == gi:
            j += 1
        # Chords k..j-1 lie on the arc of ground vertex gi: samples k..j.
        c = g.centers[gi]
        ang = np.unwrap(np.arctan2(pts[k : j + 1, 1] - c[1], pts[k : j + 1, 0] - c[0]))
        total = float(ang[-1] - ang[0])
        n = max(1, math.ceil(abs(total) / limit - 1e-9))
        phi = total / n
        mids = ang[0] + phi * (np.arange(n) + 0.5)
        dist = g.radius / math.cos(abs(phi) / 2)
        order = np.argsort(ang) if total < 0 else slice(None)
        for a in mids:
            xy = c + dist * np.array([math.cos(a), math.sin(a)])
            s_mid = float(g.knots[2 * gi - 1] + g.radius * abs(a - ang[0]))
            if pts.shape[1] == 3:
                zs = pts[k : j + 1, 2]
                z = float(np.interp(a, ang[order], zs[order]))
                out.append((s_mid, np.array([xy[0], xy[1], z])))
            else:
                out.append((s_mid, xy))
        k = j
    out.append((g.length + 1.0, pts[-1]))
    sparse = np.array([p for _, p in sorted(out, key=lambda e: e[0])])
    if all(world.segment_free(a, b, clearance=world.clearance) for a, b in zip(sparse[:-1], sparse[1:])):
        return sparse
    return _sparse_samples(curve, world, max_turn_deg)


def _sparse_samples(curve: Curve, world, max_turn_deg: float) -> Array:
    """A subset of the samples: arc ends, and arc samples (by halving) until the chords keep the clearance."""
    pts = curve.points
    m = len(pts)
    key = list(zip(curve.h_arc.tolist(), curve.v_arc.tolist()))
    must = [0] + [k for k in range(1, m - 1) if key[k - 1] != key[k]] + [m - 1]
    d = np.diff(pts[:, :2], axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)  # at samples 1..m-2
    cum = np.concatenate([[0.0], np.cumsum(turn)])  # ground-track turn from chord 0 to chord k
    limit = math.radians(max_turn_deg)
    keep: set[int] = set(must)

    def split(i: int, j: int) -> None:
        if j - i < 2:
            return
        if cum[j - 1] - cum[i] <= limit + 1e-9 and world.segment_free(
            pts[i], pts[j], clearance=world.clearance
        ):
            return
        mid = (i + j) // 2
        keep.add(mid)
        split(i, mid)
        split(mid, j)

    for i, j in zip(must, must[1:]):
        split(i, j)
    return pts[sorted(keep)]


def make_flyable(
    polyline, world, r1: float, r2: float, replan: Replan | None = None
) -> FlyablePath | TurnFailure:
    """Give every corner of `polyline` an arc of radius r1 (ground track) / r2 (profile), fixing what does not fit.

    `world` is the scene's `CollisionWorld` (its clearance is kept along the
    arcs). `replan(widen)` may return a polyline planned with every detour
    widened by `widen`; it is asked with widen = R, then 2R, when the fixes
    (the vertical manoeuvre included, for 3D paths with r2 > 0) cannot make
    a corner flyable. Returns a `FlyablePath`, or a `TurnFailure` naming the
    corner.
    """
    original = np.asarray(polyline, float)
    r2_eff = r2 if original.shape[1] == 3 else 0.0
    candidates: list[tuple[Array, bool]] = [(original, False)]
    failure: TurnFailure | None = None
    tried = 0
    memo: dict = {}  # curves and chord checks, shared by the fixes (see build_curve, _colliding_chords)
    while candidates:
        poly, replanned = candidates.pop(0)
        if len(poly) < 2:
            break
        curve, fixed, labels, failure_now = apply_fixes(poly.copy(), world, r1, r2_eff, memo=memo)
        if curve is None and r2_eff > 0:
            found, why = vertical_manoeuvre(poly.copy(), world, r1, r2_eff, memo)
            if found is not None:
                curve, fixed, labels = found
            elif failure_now is not None and why:
                failure_now = TurnFailure(
                    failure_now.corner, failure_now.point, f"{failure_now.reason}; vertical manoeuvre: {why}"
                )
        if curve is not None:
            pts = clean_path(curve.points, world)
            length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            # The vertical manoeuvre's climb and descent vertices (on the ground track's straight lines) are
            # kept as autopilot waypoints.
            on_line = [
                i
                for gi, group in enumerate(curve.groups)
                for i in group
                if curve.ground.theta[gi] == 0 and 0 < i < len(fixed) - 1 and labels[i - 1] == "vertical"
            ]
            profile_corners = fixed[on_line]
            return FlyablePath(
                pts,
                fixed,
                original,
                _arcs(curve, fixed),
                tuple(labels),
                length,
                replanned,
                sparse=clean_path(sparse_waypoints(curve, world, profile_corners=profile_corners), world),
            )
        failure = failure if failure is not None else failure_now
        if replan is not None and tried < 2:
            tried += 1
            wider = replan(max(r1, r2_eff) * tried)
            if wider is not None:
                candidates.append((np.asarray(wider, float), True))
    return failure or TurnFailure(0, tuple(map(float, original[0])), "no flyable path")
