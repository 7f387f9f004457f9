"""The corner fixes 2 to 4 of `planner.corners` (moving a corner out, merging two, the vertical manoeuvre).

Each works on the polyline and its `curve.Curve`, checking chords against the
collision world; `flyable.make_flyable` runs them in order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from planner.corners.curve import (
    MAX_STEP_DEG,
    PROFILE_PAD,
    VERTICAL_CLIMB_DEG,
    Array,
    Curve,
    TurnFailure,
    build_curve,
)


def _chord_free(curve: Curve, world, k: int, seen: dict) -> bool:
    """The world's answer for chord k of `curve` (capsule radius: the clearance plus its sagitta), kept in `seen`
    by the chord's exact end points and radius."""
    sag = float(curve.sag[k])
    c = world.clearance + sag + (1e-9 if sag > 0 else 0.0)
    pts = curve.points
    key = (*pts[k].tolist(), *pts[k + 1].tolist(), c)
    free = seen.get(key)
    if free is None:
        free = seen[key] = world.segment_free(pts[k], pts[k + 1], clearance=c)
    return free


def _colliding_chords(curve: Curve, world, memo: dict | None = None) -> list[int]:
    """Chords of `curve` whose capsule (the clearance plus the chord's sagitta) the world finds not free.

    The chords on arcs are checked first, then those on no arc. Once one
    chord is found bad, a chord is checked only while one of its arcs
    (ground track, profile) has no bad chord yet: the list (in chord order)
    holds every arc with a bad chord, which is what the fixes use, and is
    empty only when every chord is free; it leaves out further chords on
    those arcs and chords on no arc, so its first entry need not be the
    first bad chord (`_first_bad` finds that). With `memo` the answer per
    curve, and per chord, is kept for the rest of the `make_flyable` call.
    """
    if memo is not None:
        got = memo.get(("bad", id(curve)))
        if got is not None and got[0] is curve:
            return got[1]
        seen = memo.setdefault("chords", {})
    else:
        seen = {}
    h, v = curve.h_arc.tolist(), curve.v_arc.tolist()
    on_arc = [k for k in range(len(h)) if h[k] >= 0 or v[k] >= 0]
    on_line = [k for k in range(len(h)) if h[k] < 0 and v[k] < 0]
    bad: list[int] = []
    known: set[tuple[str, int]] = set()  # arcs with a bad chord
    for k in on_arc:
        hk, vk = h[k], v[k]
        if bad and (hk < 0 or ("h", hk) in known) and (vk < 0 or ("v", vk) in known):
            continue
        if not _chord_free(curve, world, k, seen):
            bad.append(k)
            if hk >= 0:
                known.add(("h", hk))
            if vk >= 0:
                known.add(("v", vk))
    if not bad:
        for k in on_line:
            if not _chord_free(curve, world, k, seen):
                bad.append(k)
                break
    bad.sort()
    if memo is not None:
        memo[("bad", id(curve))] = (curve, bad)
    return bad


def _first_bad(curve: Curve, world, memo: dict | None = None) -> int:
    """The first chord of `curve`, in chord order, that is not free (-1 when none is)."""
    seen = memo.setdefault("chords", {}) if memo is not None else {}
    for k in range(len(curve.sag)):
        if not _chord_free(curve, world, k, seen):
            return k
    return -1


# ---------------------------------------------------------------- fixes


def _push_ground(poly: Array, curve: Curve, gi: int, times: int) -> Array:
    g = curve.ground
    p = g.pts
    a = p[gi] - p[gi - 1]
    b = p[gi + 1] - p[gi]
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    out_dir = a - b
    if np.linalg.norm(out_dir) < 1e-12:
        return poly
    out_dir /= np.linalg.norm(out_dir)
    d = g.radius * (1 / math.cos(g.theta[gi] / 2) - 1) * (2.0**times) + 1e-6
    new = poly.copy()
    for i in curve.groups[gi]:
        new[i, :2] += d * out_dir
    return new


def _push_profile(poly: Array, curve: Curve, i: int, times: int) -> Array:
    pr = curve.profile
    assert pr is not None, "a profile fix needs a 3D polyline"
    p = pr.pts
    a = p[i] - p[i - 1]
    b = p[i + 1] - p[i]
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    up = a[1] - b[1]
    if abs(up) < 1e-12:
        return poly
    d = pr.radius * (1 / math.cos(pr.theta[i] / 2) - 1) * (2.0**times) + 1e-6
    new = poly.copy()
    new[i, 2] += math.copysign(d, up)
    return new


def _line_intersection(p1: Array, d1: Array, p2: Array, d2: Array) -> Array | None:
    m = np.column_stack([d1, -d2])
    if abs(np.linalg.det(m)) < 1e-12:
        return None
    t = np.linalg.solve(m, p2 - p1)
    return p1 + t[0] * d1


def _merge(poly: Array, curve: Curve, seg: int) -> tuple[Array, list[int]] | None:
    """The turn begins early: ground vertices seg and seg+1 become the meeting point of their outer lines.

    Returns the new polyline and the indices of `poly` it dropped.
    """
    g = curve.ground
    n = len(g.pts)
    i, j = seg, seg + 1
    if i < 1 or j > n - 2 or g.sign[i] != g.sign[j] or g.theta[i] + g.theta[j] >= math.radians(170):
        return None
    x = _line_intersection(g.pts[i], g.pts[i] - g.pts[i - 1], g.pts[j], g.pts[j + 1] - g.pts[j])
    if x is None:
        return None
    keep_i, drop = curve.groups[i][0], curve.groups[i][1:] + curve.groups[j]
    new = poly.copy()
    new[keep_i, :2] = x
    if poly.shape[1] == 3:
        new[keep_i, 2] = 0.5 * (poly[keep_i, 2] + poly[curve.groups[j][-1], 2])
    return np.delete(new, drop, axis=0), drop


def _ground_corner_to_poly(curve: Curve, gi: int) -> int:
    return curve.groups[gi][0]


def apply_fixes(
    poly: Array,
    world,
    r1: float,
    r2: float,
    max_rounds: int = 24,
    marks: dict[int, str] | None = None,
    memo: dict | None = None,
) -> tuple[Curve | None, Array, list, TurnFailure | None]:
    """Fixes 1-3 on `poly`. `marks` labels vertices (by index) whatever the fixes do to them."""
    pushes: dict[tuple[str, int], int] = {}
    fixes: dict[int, str] = {}
    marks = dict(marks or {})
    for _ in range(max_rounds):
        curve = build_curve(poly, r1, r2, memo)
        over = curve.ground.overflow()
        bad_seg = int(np.argmax(over)) if len(over) else -1
        if bad_seg >= 0 and over[bad_seg] > 1e-9:
            merged = _merge(poly, curve, bad_seg)
            if merged is None:
                gi = bad_seg if bad_seg >= 1 else bad_seg + 1
                k = _ground_corner_to_poly(curve, min(gi, len(curve.groups) - 2))
                return (
                    None,
                    poly,
                    [],
                    TurnFailure(
                        k,
                        tuple(map(float, poly[k])),
                        f"the turn at corner {k} does not fit: its arc of radius {r1:g} "
                        f"needs {over[bad_seg]:.3g} more room along the path",
                    ),
                )
            poly, drop = merged
            marks = {i - sum(d < i for d in drop): m for i, m in marks.items() if i not in drop}
            fixes = {}
            continue
        if curve.profile is not None:
            vover = curve.profile.overflow()
            vb = int(np.argmax(vover)) if len(vover) else -1
            if vb >= 0 and vover[vb] > 1e-9:
                k = vb if vb >= 1 else vb + 1
                k = min(k, len(poly) - 2)
                return (
                    None,
                    poly,
                    [],
                    TurnFailure(
                        k,
                        tuple(map(float, poly[k])),
                        f"the climb or descent at corner {k} does not fit an arc of radius {r2:g}",
                    ),
                )
        bad = _colliding_chords(curve, world, memo)
        if not bad:
            labels = []
            for i in range(1, len(poly) - 1):
                labels.append(marks.get(i) or fixes.get(i, "arc"))
            return curve, poly, labels, None
        changed = False
        done: set = set()
        for k in bad:
            for plane, idx in (("h", int(curve.h_arc[k])), ("v", int(curve.v_arc[k]))):
                if idx < 0 or (plane, idx) in done:
                    continue
                done.add((plane, idx))
                times = pushes.get((plane, idx), 0)
                if times > 6:
                    continue
                pushes[(plane, idx)] = times + 1
                if plane == "h":
                    poly = _push_ground(poly, curve, idx, times)
                    fixes[_ground_corner_to_poly(curve, idx)] = "pushed"
                else:
                    poly = _push_profile(poly, curve, idx, times)
                    fixes[idx] = "pushed"
                changed = True
        if not changed:
            first = _first_bad(curve, world, memo)
            k = (
                int(
                    np.clip(
                        np.argmin(
                            [
                                abs(float(np.linalg.norm(poly[j] - curve.points[first])))
                                for j in range(len(poly))
                            ]
                        ),
                        1,
                        len(poly) - 2,
                    )
                )
                if len(poly) > 2
                else 0
            )
            return (
                None,
                poly,
                [],
                TurnFailure(
                    k, tuple(map(float, poly[k])), f"the turn at corner {k} cannot keep the clearance"
                ),
            )
        if not all(world.in_bounds(p) for p in poly):
            k = next(i for i, p in enumerate(poly) if not world.in_bounds(p))
            return (
                None,
                poly,
                [],
                TurnFailure(k, tuple(map(float, poly[k])), f"the turn at corner {k} would leave the bounds"),
            )
    return None, poly, [], TurnFailure(0, tuple(map(float, poly[0])), "corner fixes did not settle")


# ---------------------------------------------------------------- fix 4: the vertical manoeuvre


def _settled(poly: Array, r1: float, r2: float, memo: dict | None = None) -> tuple[Array, Curve] | None:
    """Fix 3 alone: merge overrunning turns until every ground arc fits its segments (None when one cannot)."""
    for _ in range(len(poly) + 1):
        curve = build_curve(poly, r1, r2, memo)
        over = curve.ground.overflow()
        if not len(over) or float(over.max()) <= 1e-9:
            return poly, curve
        merged = _merge(poly, curve, int(np.argmax(over)))
        if merged is None:
            return None
        poly = merged[0]
    return None


def _flat_free(world, xy: Array, z: float, clearance: float, hint: list[int] | None = None) -> bool:
    """The ground track xy flown level at z keeps `clearance`. `hint` holds the chord that last blocked
    (checked first: the bisection's blocked levels are mostly blocked by the same chord)."""
    pts = np.column_stack([xy, np.full(len(xy), z)])
    order: Sequence[int] = range(len(pts) - 1)
    if hint:
        first = hint[0]
        order = [first, *range(first), *range(first + 1, len(pts) - 1)]
    for k in order:
        if not world.segment_free(pts[k], pts[k + 1], clearance=clearance):
            if hint is not None:
                hint[:] = [k]
            return False
    return True


def _top_altitude(world) -> float:
    """The highest altitude the manoeuvre may use: the scene's ceiling, else just above every obstacle."""
    bounds = getattr(world, "bounds", None)
    if bounds is not None:
        return float(bounds.max[2])
    tops = [float(o.aabb()[1][2]) for o in world.obstacles]
    return (max(tops) if tops else 0.0) + world.clearance + 1.0


def _lift(
    poly: Array, curve: Curve, lo: int, hi: int, world, r2: float
) -> tuple[Array | None, list[int], str]:
    """Ground corners lo..hi flown at one altitude Z over what their arcs cut, climbing to it and descending.

    Z is the lowest altitude (bisection) at which the ground track from
    `lead` before the first arc to `lead` after the last, flown level, keeps
    the clearance plus three sagittas (the capsules the final check puts
    round the same arc, whatever its samples, then lie inside the ones
    tested here). On the straight line before the first arc two vertices are
    inserted: c, where the climb leaves the original profile, and a, where it
    reaches Z (a climb of at most VERTICAL_CLIMB_DEG, shallower when the
    height is small, so that both its profile arcs of radius R2 fit); b and
    d mirror them after the last arc. Without room for c the climb starts
    at the vertex before, if that is no steeper. Inserted vertices lie on the
    ground track's straight lines, so the ground track keeps its arcs of
    radius R1 and turns nowhere else. Returns the new polyline, the indices
    of the manoeuvre's vertices in it, and a reason when there is none.
    """
    g = curve.ground
    r2p = r2 * PROFILE_PAD
    gmax = math.radians(VERTICAL_CLIMB_DEG)
    # The level stretch reaches `lead` beyond the arcs: room for the profile arc at a (and b), and far enough
    # that the sparse waypoints a, v1, v2 (tangent polygon) keep a circumradius of at least R1.
    lead = max(1.05 * r2p * math.tan(gmax / 2), 0.5 * g.radius)
    s_in0, s_a_arc = (
        float(g.knots[2 * lo - 2]),
        float(g.knots[2 * lo - 1]),
    )  # straight before: B_{lo-1} .. A_lo
    s_b_arc, s_out1 = float(g.knots[2 * hi]), float(g.knots[2 * hi + 1])  # straight after: B_hi .. A_{hi+1}
    lead_a = min(lead, s_a_arc - s_in0)
    lead_b = min(lead, s_out1 - s_b_arc)
    step = math.radians(MAX_STEP_DEG)
    s_all = g.arc_samples(step)
    s0, s1 = s_a_arc - lead_a, s_b_arc + lead_b
    s = np.unique(np.concatenate([[s0, s1], s_all[(s_all > s0) & (s_all < s1)]]))
    xy = g.evaluate(s)
    sag = g.radius * (1 - math.cos(step / 2))
    tube = world.clearance + 3 * sag + 1e-6
    members = [i for gi in range(lo, hi + 1) for i in curve.groups[gi]]
    z_base = float(max(poly[i, 2] for i in members))
    top = _top_altitude(world)
    k = curve.groups[lo][0]
    hint: list[int] = []
    if top < z_base or not _flat_free(world, xy, top, tube, hint):
        where = (
            f"the ceiling (z = {top:g})" if getattr(world, "bounds", None) is not None else "the obstacles"
        )
        return None, [], f"no level turn at corner {k} below {where} keeps the clearance"
    if _flat_free(world, xy, z_base, tube, hint):
        z_fly = z_base
    else:
        z_lo, z_fly = z_base, top  # blocked, free
        for _ in range(60):
            if z_fly - z_lo <= 1e-7 * (1.0 + abs(z_fly)):
                break
            mid = 0.5 * (z_lo + z_fly)
            if _flat_free(world, xy, mid, tube, hint):
                z_fly = mid
            else:
                z_lo = mid

    def ground_point(si: float) -> Array:
        return g.evaluate(np.array([si]))[0]

    def side(
        gi_from: int, i_from: int, i_to: int, s_level: float, s_stop: float, sense: float
    ) -> list[Array] | None:
        """Vertices on the straight from poly[i_from] towards poly[i_to], nearest i_from first: the climb's
        foot (when there is room for it) and the level end; None when the climb would be too steep."""
        q, p = poly[i_from], poly[i_to]
        span = float(np.linalg.norm(p[:2] - q[:2]))

        def z_orig(si: float) -> float:
            t = float(np.linalg.norm(ground_point(si) - q[:2])) / span if span > 0 else 0.0
            return float(q[2] + min(max(t, 0.0), 1.0) * (p[2] - q[2]))

        level = np.array([*ground_point(s_level), max(z_fly, z_orig(s_level))])
        dh = z_fly - z_orig(s_level)
        if dh <= 1e-9:
            return [level]
        foot_s = s_level
        for _ in range(4):  # the foot's own altitude depends on where it is; the original slope is mild
            dh = max(z_fly - z_orig(foot_s), 1e-9)
            gamma = min(gmax, math.acos(max(-1.0, 1.0 - dh / (2.2 * r2p))))
            foot_s = s_level - sense * dh / math.tan(gamma)
        room = sense * (foot_s - s_stop) - r2p * math.tan(gamma / 2)
        if room >= 0:
            return [np.array([*ground_point(foot_s), z_orig(foot_s)]), level]
        # No room for the foot: the climb starts at the neighbouring vertex itself, if not too steep.
        run = abs(s_level - float(g.mid_s[gi_from]))
        if run <= 0 or math.atan2(z_fly - float(q[2]), run) > gmax + 1e-9:
            return None
        return [level]

    i_in_q, i_in_p = curve.groups[lo - 1][-1], curve.groups[lo][0]
    i_out_p, i_out_q = curve.groups[hi][-1], curve.groups[hi + 1][0]
    before = side(lo - 1, i_in_q, i_in_p, s0, s_in0, 1.0)  # [c, a] in flight order
    after = side(hi + 1, i_out_q, i_out_p, s1, s_out1, -1.0)  # [d, b]: reversed below
    if before is None or after is None:
        return (
            None,
            [],
            (
                f"the climb to z = {z_fly:.4g} over corner {k} does not fit within "
                f"{VERTICAL_CLIMB_DEG:g} degrees of climb or descent"
            ),
        )
    after = after[::-1]
    mid_part = poly[i_in_p : i_out_p + 1].copy()
    mid_part[:, 2] = np.maximum(mid_part[:, 2], z_fly)
    new = np.vstack([poly[:i_in_p], np.array(before), mid_part, np.array(after), poly[i_out_p + 1 :]])
    first = i_in_p
    marked = list(range(first, first + len(before) + len(mid_part) + len(after)))
    return new, marked, ""


def vertical_manoeuvre(
    poly: Array, world, r1: float, r2: float, memo: dict | None = None
) -> tuple[tuple | None, str]:
    """Fix 4 (3D, r2 > 0): fly the ground-track turns whose arcs cut the clearance over it, at one level.

    Runs of consecutive ground corners whose plain arcs (after fix 3) cut the
    clearance are lifted by `_lift`; each run alone is tried first (fix 2
    may still mend the others), then all of them. Every candidate goes
    through `apply_fixes` again, so the climbs, the descents and the level turns
    are certified like any other curve. Returns (curve, polyline, labels)
    or None, and why the manoeuvre failed ("" when it does not apply: a
    ground turn that does not fit its segments, or no arc cutting the
    clearance).
    """
    settled = _settled(poly, r1, r2, memo)
    if settled is None:
        return None, ""
    base, curve = settled
    bad_arcs = sorted(
        {int(curve.h_arc[k]) for k in _colliding_chords(curve, world, memo) if curve.h_arc[k] >= 0}
    )
    if not bad_arcs:
        return None, ""
    runs: list[list[int]] = []
    for gi in bad_arcs:
        if runs and gi == runs[-1][-1] + 1:
            runs[-1].append(gi)
        else:
            runs.append([gi])
    options = [[r] for r in runs] + ([runs] if len(runs) > 1 else [])
    reason = ""
    for option in options:
        new, marks = base, list[int]()
        for run in reversed(option):  # from the end, so earlier indices stay valid
            lifted, marked, why = _lift(
                new, build_curve(new, r1, r2, memo) if marks else curve, run[0], run[-1], world, r2
            )
            if lifted is None:
                reason = why
                break
            shift = len(lifted) - len(new)
            marks = marked + [m + shift for m in marks]
            new = lifted
        else:
            if not all(world.in_bounds(p) for p in new):
                reason = "the manoeuvre would leave the bounds"
                continue
            fixed_curve, fixed, labels, failure = apply_fixes(
                new, world, r1, r2, marks={m: "vertical" for m in marks}, memo=memo
            )
            if fixed_curve is not None and all(world.in_bounds(p) for p in fixed_curve.points):
                return (fixed_curve, fixed, labels), ""
            names = ", ".join(str(curve.groups[gi][0]) for run in option for gi in run)
            detail = (
                "it would leave the bounds"
                if fixed_curve is not None
                else failure.reason
                if failure
                else "its fixes do not settle"
            )
            reason = (
                f"flying corner {names} level at z = {float(new[marks, 2].max()):.4g} fails: {detail} "
                f"(corner numbers there count the manoeuvre's added vertices)"
            )
    return None, reason
