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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable, Optional

import numpy as np

Array = np.ndarray
MAX_STEP_DEG = 4.0  # per plane; a corner turning in both stays under 10 degrees per waypoint
SPARSE_MAX_TURN_DEG = 60.0  # an arc's autopilot waypoints (FlyablePath.sparse) are at most this far apart
RADIUS_PAD = 1.005  # arcs are flown a little wider than the limit, absorbing chord/arc rounding
PROFILE_PAD = 1.02
VERTICAL_CLIMB_DEG = 30.0  # steepest climb and descent of the vertical manoeuvre (fix 4)
Replan = Callable[[float], Optional[Array]]


@dataclass(frozen=True)
class Arc:
    """One turn: in the ground track ("horizontal") or in the height profile ("vertical")."""

    plane: str
    corner: int  # index into FlyablePath.polyline
    radius: float
    angle_deg: float
    start: tuple[float, ...]  # world point where the turn begins
    end: tuple[float, ...]
    center: tuple[float, float]  # (x, y) for horizontal arcs, (s, z) for vertical ones

    def to_json(self) -> dict:
        return {"plane": self.plane, "corner": self.corner, "radius": self.radius, "angle_deg": self.angle_deg,
                "start": list(self.start), "end": list(self.end), "center": list(self.center)}


@dataclass(frozen=True)
class FlyablePath:
    """Lines and arcs, sampled into the waypoints an autopilot flies."""

    waypoints: Array  # (m, d): start, turn samples, goal
    polyline: Array  # (n, d): the corners the arcs round, after fixes
    original: Array  # (n0, d): the polyline given
    arcs: tuple[Arc, ...]
    fixes: tuple[str, ...]  # per interior corner of `polyline`: "arc", "pushed", "vertical"
    length: float
    replanned: bool = False
    sparse: Optional[Array] = None  # (k, d): the autopilot's waypoints, a subset of `waypoints`; see sparse_waypoints


    @property
    def turn_starts(self) -> Array:
        pts = [a.start for a in self.arcs]
        return np.array(pts) if pts else np.zeros((0, self.polyline.shape[1]))

    def extra(self) -> dict:
        """Fields for PlanResult.extra / the CLI's JSON."""
        out = {"arcs": [a.to_json() for a in self.arcs],
               "turn_starts": [list(map(float, p)) for p in self.turn_starts],
               "corner_fixes": list(self.fixes), "replanned": self.replanned}
        if self.sparse is not None:
            out["waypoints"] = [list(map(float, p)) for p in self.sparse]
        return out


@dataclass(frozen=True)
class TurnFailure:
    """No fix made this corner flyable."""

    corner: int
    point: tuple[float, ...]
    reason: str


# ---------------------------------------------------------------- a filleted planar polyline


@dataclass(frozen=True, eq=False)
class _Fillet:
    """A 2D polyline with an arc of radius R at every interior vertex, parametrised by arc length.

    Pieces, in order: line 0, then (arc i, line i) for i = 1..n-2; piece k
    runs from knots[k] to knots[k + 1]. `evaluate` looks every s up in one
    per-piece table (no loop over pieces); the per-vertex arrays are
    columns of one table too. The sizes are small (tens of vertices, a few
    hundred samples), so the construction is plain float arithmetic and the
    cost is mostly the number of numpy calls.
    """

    pts: Array
    radius: float
    tangent: Array  # (n,) tangent length per vertex (0 at the ends)
    theta: Array  # (n,) turn angle per vertex
    sign: Array  # (n,) +1 left turn, -1 right turn
    centers: Array  # (n, 2)
    starts: Array  # (n, 2) arc start (A) per vertex
    ends: Array  # (n, 2)
    knots: Array  # arc length at: start, then A_i, B_i per interior vertex, end
    mid_s: Array  # (n,) arc length at each vertex's arc midpoint (its own position at the ends)
    seg_len: Array  # (n-1,) segment lengths
    # Per piece: knot, first point (a line's start, an arc's centre), a line's end minus start (0 for an arc),
    # a line's length (inf when under 1e-12, so that w = 0; 1 for an arc), an arc's start angle about its
    # centre and its turn sign (0 and 1 for a line).
    pieces: Array  # (pieces, 8)
    arc_pieces: bool  # some arc piece has positive length (evaluate needs the arc formula)
    _samples: dict = field(default_factory=dict, compare=False, repr=False)  # arc_samples by step

    @classmethod
    def build(cls, pts: Array, radius: float) -> "_Fillet":
        pts = np.asarray(pts, float)
        n = len(pts)
        P = pts.tolist()
        Ls, u = [], []
        for (x0, y0), (x1, y1) in zip(P, P[1:]):
            dx, dy = x1 - x0, y1 - y0
            d = math.sqrt(dx * dx + dy * dy)
            Ls.append(d)
            d = max(d, 1e-300)
            u.append((dx / d, dy / d))
        # Per vertex: tangent, theta, sign, centre x y, start x y, end x y, mid_s.
        V = [[0.0, 0.0, 1.0, x, y, x, y, x, y, 0.0] for x, y in P]
        for i in range(1, n - 1):
            ax, ay = u[i - 1]
            bx, by = u[i]
            cross = ax * by - ay * bx
            # atan2, not acos: exact near 0, so a vertex inserted on a straight line turns by 0, not 1e-8.
            th = math.atan2(abs(cross), ax * bx + ay * by)
            if th < 1e-9 or radius <= 0:
                continue
            sg = 1.0 if cross >= 0 else -1.0
            t = radius * math.tan(th / 2)
            px, py = P[i]
            sx, sy = px - t * ax, py - t * ay
            rs = radius * sg
            V[i] = [t, th, sg, sx + rs * -ay, sy + rs * ax, sx, sy, px + t * bx, py + t * by, 0.0]
        knots = [0.0]
        s = 0.0
        for i in range(n - 1):
            s += Ls[i] - V[i][0] - V[i + 1][0]
            if i + 1 < n - 1:
                knots.append(s)
                th = V[i + 1][1]
                V[i + 1][9] = s + radius * th / 2
                s += radius * th
                knots.append(s)
        knots.append(s)
        V[-1][9] = s
        rows = []
        arc_pieces = False
        for k in range(len(knots) - 1):
            if k % 2 == 0:  # line from B of vertex k/2 (or the start) to A of vertex k/2 + 1
                i = k // 2
                ax, ay = P[0] if i == 0 else V[i][7:9]
                bx, by = P[-1] if i + 1 >= n - 1 else V[i + 1][5:7]  # (>=: a single ground point, a vertical path)
                span = knots[k + 1] - knots[k]
                rows.append([knots[k], ax, ay, bx - ax, by - ay, span if span > 1e-12 else math.inf, 0.0, 1.0])
            else:  # arc at vertex (k + 1) // 2
                v = V[(k + 1) // 2]
                cx, cy = v[3], v[4]
                rows.append([knots[k], cx, cy, 0.0, 0.0, 1.0, math.atan2(v[6] - cy, v[5] - cx), v[2]])
                arc_pieces = arc_pieces or knots[k + 1] > knots[k]
        V = np.array(V)
        return cls(pts, radius, V[:, 0], V[:, 1], V[:, 2], V[:, 3:5], V[:, 5:7], V[:, 7:9], np.array(knots),
                   V[:, 9], np.array(Ls), np.array(rows), arc_pieces and radius > 0)

    @property
    def length(self) -> float:
        return float(self.knots[-1])

    def overflow(self) -> Array:
        """Per segment, how much the two arcs at its ends overrun it (> 0: they do not fit)."""
        return self.tangent[:-1] + self.tangent[1:] - self.seg_len

    def evaluate(self, s: Array) -> Array:
        knots = self.knots
        s = np.minimum(np.maximum(np.asarray(s, float), 0.0), knots[-1])
        piece = np.minimum(np.maximum(np.searchsorted(knots, s, side="right") - 1, 0), len(knots) - 2)
        row = self.pieces[piece]
        ds = s - row[:, 0]
        line = row[:, 1:3] + (ds / row[:, 5])[:, None] * row[:, 3:5]
        if not self.arc_pieces:  # every s on a line (an arc piece of length 0 is never looked up)
            return line
        phi = row[:, 6] + row[:, 7] * ds / self.radius
        circle = np.empty_like(line)
        np.cos(phi, out=circle[:, 0])
        np.sin(phi, out=circle[:, 1])
        arc = row[:, 1:3] + self.radius * circle
        return np.where((piece & 1).astype(bool)[:, None], arc, line)

    def arc_samples(self, step: float) -> Array:
        """Arc-length positions of every knot and of arc subdivisions at most `step` radians apart.

        Sorted and without repeats (np.unique), listed in order along the
        curve; kept per step.
        """
        got = self._samples.get(step)
        if got is not None:
            return got
        knots = self.knots.tolist()
        theta = self.theta.tolist()
        radius = self.radius
        out = [knots[0]]
        for k in range(1, len(knots)):
            th = theta[k // 2] if k % 2 == 0 else 0.0  # knots[k - 1] .. knots[k] is the arc of vertex k / 2
            if th > 0:
                m = max(1, math.ceil(th / step))
                if m > 16:
                    out.extend((knots[k - 1] + radius * th * np.arange(1, m) / m).tolist())
                else:
                    rt, s0 = radius * th, knots[k - 1]
                    out.extend([s0 + rt * j / m for j in range(1, m)])
            out.append(knots[k])
        if all(a < b for a, b in zip(out, out[1:])):
            got = np.array(out)
        else:  # repeated knots (a zero-length line), or arcs that overrun their segments
            got = np.unique(np.array(out))
        got.flags.writeable = False
        self._samples[step] = got
        return got

    def in_arc(self, s: Array) -> Array:
        """Index of the vertex whose arc contains s (strictly inside), else -1."""
        knots = self.knots
        piece = np.searchsorted(knots, s, side="right") - 1
        inside = (piece & 1).astype(bool) & (s > knots[np.minimum(np.maximum(piece, 0), len(knots) - 1)] + 1e-12)
        return np.where(inside, (piece + 1) >> 1, -1)


# ---------------------------------------------------------------- building the curve


class _Curve:
    """A polyline's ground track and profile fillets, and (on first use) its samples.

    The fillets are built at once; `points`, `h_arc`, `v_arc` and `sag` are
    computed when first asked for, so a round of the fixes that only merges
    corners (fix 3) never samples the curve.
    """

    def __init__(self, poly: Array, r1: float, r2: float):
        self.poly = poly
        self.r2 = r2
        xy, self.groups = _dedupe_xy(poly)  # polyline vertices per ground-track vertex (a vertical segment
        self.ground = _Fillet.build(xy, r1 * RADIUS_PAD if r1 > 0 else 0.0)  # shares one)

    @cached_property
    def profile(self) -> _Fillet | None:
        poly = self.poly
        if poly.shape[1] == 2:
            return None
        s_of_vertex = np.zeros(len(poly))
        for gi, g in enumerate(self.groups):
            s_of_vertex[g] = self.ground.mid_s[gi]
        prof_pts = np.column_stack([s_of_vertex, poly[:, 2]])
        # The profile's horizontal distance is measured along arcs of the ground track, an autopilot's (and a
        # checker's) along chords between waypoints: a wider pad keeps the chord-measured radius above R2.
        return _Fillet.build(prof_pts, self.r2 * PROFILE_PAD if self.r2 > 0 else 0.0)

    @cached_property
    def _sampled(self) -> tuple:
        ground, profile = self.ground, self.profile
        step = math.radians(MAX_STEP_DEG)
        if profile is None:
            s = ground.arc_samples(step)
            pts = ground.evaluate(s)
            mids = 0.5 * (s[:-1] + s[1:])
            h = ground.in_arc(mids)
            sag = np.where(h >= 0, ground.radius * (1 - math.cos(step / 2)), 0.0)
            return pts, h, np.full(len(h), -1), sag, None
        # Sample in profile arc length tau; ground-track knots and arc steps mapped to tau.
        table_tau = profile.arc_samples(step / 8)
        table_s = profile.evaluate(table_tau)[:, 0]
        g_s = ground.arc_samples(step)
        g_tau = np.interp(g_s, table_s, table_tau)
        tau = np.unique(np.concatenate([profile.arc_samples(step), g_tau]))
        mid_tau = 0.5 * (tau[:-1] + tau[1:])
        both = profile.evaluate(np.concatenate([tau, mid_tau]))  # one lookup for the samples and chord middles
        sz, mid_s = both[:len(tau)], both[len(tau):, 0]
        pts = np.column_stack([ground.evaluate(sz[:, 0]), sz[:, 1]])
        h = ground.in_arc(mid_s)
        v = profile.in_arc(mid_tau)
        sag = (np.where(h >= 0, ground.radius * (1 - math.cos(step / 2)), 0.0)
               + np.where(v >= 0, profile.radius * (1 - math.cos(step / 2)), 0.0))
        return pts, h, v, sag, (table_tau, table_s)

    @property
    def points(self) -> Array:  # (m, d) samples
        return self._sampled[0]

    @property
    def h_arc(self) -> Array:  # (m-1,) vertex index of the horizontal arc each chord lies on, -1 none
        return self._sampled[1]

    @property
    def v_arc(self) -> Array:  # (m-1,) same for the profile
        return self._sampled[2]

    @property
    def sag(self) -> Array:  # (m-1,) chord sagitta bound
        return self._sampled[3]

    @property
    def table(self) -> tuple[Array, Array] | None:  # (tau, s): the profile every MAX_STEP_DEG / 8, s per tau
        return self._sampled[4]


def _dedupe_xy(poly: Array) -> tuple[Array, list[list[int]]]:
    groups: list[list[int]] = [[0]]
    rows = poly[:, :2].tolist()
    for i in range(1, len(rows)):
        x, y = rows[i]
        gx, gy = rows[groups[-1][0]]
        dx, dy = x - gx, y - gy
        if math.sqrt(dx * dx + dy * dy) < 1e-9:
            groups[-1].append(i)
        else:
            groups.append([i])
    return poly[[g[0] for g in groups], :2], groups


def _build(poly: Array, r1: float, r2: float, memo: dict | None = None) -> _Curve:
    """The curve of `poly`; with `memo`, each polyline is built once (the curve is a pure function of it)."""
    if memo is None:
        return _Curve(poly.copy(), r1, r2)
    key = ("curve", poly.shape, poly.tobytes(), r1, r2)
    got = memo.get(key)
    if got is None:
        got = memo[key] = _Curve(poly.copy(), r1, r2)
    return got


def _chord_free(curve: _Curve, world, k: int, seen: dict) -> bool:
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


def _colliding_chords(curve: _Curve, world, memo: dict | None = None) -> list[int]:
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


def _first_bad(curve: _Curve, world, memo: dict | None = None) -> int:
    """The first chord of `curve`, in chord order, that is not free (-1 when none is)."""
    seen = memo.setdefault("chords", {}) if memo is not None else {}
    for k in range(len(curve.sag)):
        if not _chord_free(curve, world, k, seen):
            return k
    return -1


# ---------------------------------------------------------------- fixes


def _push_ground(poly: Array, curve: _Curve, gi: int, times: int) -> Array:
    g = curve.ground
    p = g.pts
    a = p[gi] - p[gi - 1]
    b = p[gi + 1] - p[gi]
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    out_dir = a - b
    if np.linalg.norm(out_dir) < 1e-12:
        return poly
    out_dir /= np.linalg.norm(out_dir)
    d = g.radius * (1 / math.cos(g.theta[gi] / 2) - 1) * (2.0 ** times) + 1e-6
    new = poly.copy()
    for i in curve.groups[gi]:
        new[i, :2] += d * out_dir
    return new


def _push_profile(poly: Array, curve: _Curve, i: int, times: int) -> Array:
    pr = curve.profile
    p = pr.pts
    a = p[i] - p[i - 1]
    b = p[i + 1] - p[i]
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    up = a[1] - b[1]
    if abs(up) < 1e-12:
        return poly
    d = pr.radius * (1 / math.cos(pr.theta[i] / 2) - 1) * (2.0 ** times) + 1e-6
    new = poly.copy()
    new[i, 2] += math.copysign(d, up)
    return new


def _line_intersection(p1: Array, d1: Array, p2: Array, d2: Array) -> Array | None:
    m = np.column_stack([d1, -d2])
    if abs(np.linalg.det(m)) < 1e-12:
        return None
    t = np.linalg.solve(m, p2 - p1)
    return p1 + t[0] * d1


def _merge(poly: Array, curve: _Curve, seg: int) -> tuple[Array, list[int]] | None:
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


def _ground_corner_to_poly(curve: _Curve, gi: int) -> int:
    return curve.groups[gi][0]


def _fix(poly: Array, world, r1: float, r2: float, max_rounds: int = 24,
         marks: dict[int, str] | None = None,
         memo: dict | None = None) -> tuple[_Curve | None, Array, list, TurnFailure | None]:
    """Fixes 1-3 on `poly`. `marks` labels vertices (by index) whatever the fixes do to them."""
    pushes: dict[tuple[str, int], int] = {}
    fixes: dict[int, str] = {}
    marks = dict(marks or {})
    for _ in range(max_rounds):
        curve = _build(poly, r1, r2, memo)
        over = curve.ground.overflow()
        bad_seg = int(np.argmax(over)) if len(over) else -1
        if bad_seg >= 0 and over[bad_seg] > 1e-9:
            merged = _merge(poly, curve, bad_seg)
            if merged is None:
                gi = bad_seg if bad_seg >= 1 else bad_seg + 1
                k = _ground_corner_to_poly(curve, min(gi, len(curve.groups) - 2))
                return None, poly, [], TurnFailure(k, tuple(map(float, poly[k])),
                                                   f"the turn at corner {k} does not fit: its arc of radius {r1:g} "
                                                   f"needs {over[bad_seg]:.3g} more room along the path")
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
                return None, poly, [], TurnFailure(k, tuple(map(float, poly[k])),
                                                   f"the climb or descent at corner {k} does not fit an arc of "
                                                   f"radius {r2:g}")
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
            k = int(np.clip(np.argmin([abs(float(np.linalg.norm(poly[j] - curve.points[first]))) for j in range(len(poly))]),
                            1, len(poly) - 2)) if len(poly) > 2 else 0
            return None, poly, [], TurnFailure(k, tuple(map(float, poly[k])),
                                               f"the turn at corner {k} cannot keep the clearance")
        if not all(world.in_bounds(p) for p in poly):
            k = next(i for i, p in enumerate(poly) if not world.in_bounds(p))
            return None, poly, [], TurnFailure(k, tuple(map(float, poly[k])),
                                               f"the turn at corner {k} would leave the bounds")
    return None, poly, [], TurnFailure(0, tuple(map(float, poly[0])), "corner fixes did not settle")


# ---------------------------------------------------------------- fix 4: the vertical manoeuvre


def _settled(poly: Array, r1: float, r2: float, memo: dict | None = None) -> tuple[Array, _Curve] | None:
    """Fix 3 alone: merge overrunning turns until every ground arc fits its segments (None when one cannot)."""
    for _ in range(len(poly) + 1):
        curve = _build(poly, r1, r2, memo)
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
    order = range(len(pts) - 1)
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


def _lift(poly: Array, curve: _Curve, lo: int, hi: int, world, r2: float) -> tuple[Array | None, list[int], str]:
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
    s_in0, s_a_arc = float(g.knots[2 * lo - 2]), float(g.knots[2 * lo - 1])  # straight before: B_{lo-1} .. A_lo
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
        where = f"the ceiling (z = {top:g})" if getattr(world, "bounds", None) is not None else "the obstacles"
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

    def side(gi_from: int, i_from: int, i_to: int, s_level: float, s_stop: float,
             sense: float) -> list[Array] | None:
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
        return None, [], (f"the climb to z = {z_fly:.4g} over corner {k} does not fit within "
                          f"{VERTICAL_CLIMB_DEG:g} degrees of climb or descent")
    after = after[::-1]
    mid_part = poly[i_in_p:i_out_p + 1].copy()
    mid_part[:, 2] = np.maximum(mid_part[:, 2], z_fly)
    new = np.vstack([poly[:i_in_p], np.array(before), mid_part, np.array(after), poly[i_out_p + 1:]])
    first = i_in_p
    marked = list(range(first, first + len(before) + len(mid_part) + len(after)))
    return new, marked, ""


def _vertical(poly: Array, world, r1: float, r2: float, memo: dict | None = None) -> tuple[tuple | None, str]:
    """Fix 4 (3D, r2 > 0): fly the ground-track turns whose arcs cut the clearance over it, at one level.

    Runs of consecutive ground corners whose plain arcs (after fix 3) cut the
    clearance are lifted by `_lift`; each run alone is tried first (fix 2
    may still mend the others), then all of them. Every candidate goes
    through `_fix` again, so the climbs, the descents and the level turns
    are certified like any other curve. Returns (curve, polyline, labels)
    or None, and why the manoeuvre failed ("" when it does not apply: a
    ground turn that does not fit its segments, or no arc cutting the
    clearance).
    """
    settled = _settled(poly, r1, r2, memo)
    if settled is None:
        return None, ""
    base, curve = settled
    bad_arcs = sorted({int(curve.h_arc[k]) for k in _colliding_chords(curve, world, memo) if curve.h_arc[k] >= 0})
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
        new, marks = base, []
        for run in reversed(option):  # from the end, so earlier indices stay valid
            lifted, marked, why = _lift(new, _build(new, r1, r2, memo) if marks else curve, run[0], run[-1], world, r2)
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
            fixed_curve, fixed, labels, failure = _fix(new, world, r1, r2, marks={m: "vertical" for m in marks}, memo=memo)
            if fixed_curve is not None and all(world.in_bounds(p) for p in fixed_curve.points):
                return (fixed_curve, fixed, labels), ""
            names = ", ".join(str(curve.groups[gi][0]) for run in option for gi in run)
            detail = ("it would leave the bounds" if fixed_curve is not None
                      else failure.reason if failure else "its fixes do not settle")
            reason = (f"flying corner {names} level at z = {float(new[marks, 2].max()):.4g} fails: {detail} "
                      f"(corner numbers there count the manoeuvre's added vertices)")
    return None, reason


def _arcs(curve: _Curve, poly: Array) -> tuple[Arc, ...]:
    g = curve.ground
    dim = poly.shape[1]
    prof = curve.profile
    # (plane, corner, radius, angle, centre, start and end in s (ground) or tau (profile)); the world points of
    # every start and end are looked up together below.
    found = []
    for gi in np.flatnonzero(g.theta[1:-1] > 0).tolist():
        gi += 1
        found.append(("horizontal", curve.groups[gi][0], g.radius, math.degrees(g.theta[gi]), g.centers[gi],
                      g.knots[2 * gi - 1], g.knots[2 * gi]))
    n_h = len(found)
    if prof is not None and dim == 3:
        for i in np.flatnonzero(prof.theta[1:-1] > 1e-6).tolist():
            i += 1
            found.append(("vertical", i, prof.radius, math.degrees(prof.theta[i]), prof.centers[i],
                          prof.knots[2 * i - 1], prof.knots[2 * i]))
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
        tau[:2 * n_h] = np.interp(ends[:2 * n_h], table_s, table_tau)  # ground arcs' ends: s -> tau
        sz = prof.evaluate(tau)
        where = np.column_stack([g.evaluate(sz[:, 0]), sz[:, 1]]).tolist()
    out = [Arc(plane, corner, radius, angle, tuple(where[2 * j]), tuple(where[2 * j + 1]),
               tuple(map(float, center)))
           for j, (plane, corner, radius, angle, center, _, _) in enumerate(found)]
    return tuple(sorted(out, key=lambda a: a.corner))


def sparse_waypoints(curve: _Curve, world, max_turn_deg: float = SPARSE_MAX_TURN_DEG,
                     profile_corners: Array | None = None) -> Array:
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
    for p in (() if profile_corners is None else profile_corners):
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
        ang = np.unwrap(np.arctan2(pts[k:j + 1, 1] - c[1], pts[k:j + 1, 0] - c[0]))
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
                zs = pts[k:j + 1, 2]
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


def _sparse_samples(curve: _Curve, world, max_turn_deg: float) -> Array:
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
        if cum[j - 1] - cum[i] <= limit + 1e-9 and world.segment_free(pts[i], pts[j], clearance=world.clearance):
            return
        mid = (i + j) // 2
        keep.add(mid)
        split(i, mid)
        split(mid, j)

    for i, j in zip(must, must[1:]):
        split(i, j)
    return pts[sorted(keep)]


def make_flyable(polyline, world, r1: float, r2: float, replan: Replan | None = None) -> FlyablePath | TurnFailure:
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
    memo: dict = {}  # curves and chord checks, shared by the fixes (see _build, _colliding_chords)
    while candidates:
        poly, replanned = candidates.pop(0)
        if len(poly) < 2:
            break
        curve, fixed, labels, failure_now = _fix(poly.copy(), world, r1, r2_eff, memo=memo)
        if curve is None and r2_eff > 0:
            found, why = _vertical(poly.copy(), world, r1, r2_eff, memo)
            if found is not None:
                curve, fixed, labels = found
            elif failure_now is not None and why:
                failure_now = TurnFailure(failure_now.corner, failure_now.point,
                                          f"{failure_now.reason}; vertical manoeuvre: {why}")
        if curve is not None:
            pts = curve.points
            length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            # The vertical manoeuvre's climb and descent vertices (on the ground track's straight lines) are
            # kept as autopilot waypoints.
            on_line = [i for gi, group in enumerate(curve.groups) for i in group
                       if curve.ground.theta[gi] == 0 and 0 < i < len(fixed) - 1 and labels[i - 1] == "vertical"]
            profile_corners = fixed[on_line]
            return FlyablePath(pts, fixed, original, _arcs(curve, fixed), tuple(labels), length, replanned,
                               sparse=sparse_waypoints(curve, world, profile_corners=profile_corners))
        failure = failure if failure is not None else failure_now
        if replan is not None and tried < 2:
            tried += 1
            wider = replan(max(r1, r2_eff) * tried)
            if wider is not None:
                candidates.append((np.asarray(wider, float), True))
    return failure or TurnFailure(0, tuple(map(float, original[0])), "no flyable path")
