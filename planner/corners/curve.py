"""The flown curve of a polyline: fillets of the ground track and of the height profile, and the results.

`build_curve(poly, r1, r2)` gives the `Curve` (arcs of radius R1 on the ground
track, R2 on the profile, sampled every `MAX_STEP_DEG`); `FlyablePath` and
`TurnFailure` are what `planner.corners.make_flyable` returns.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

Array = np.ndarray
MAX_STEP_DEG = 4.0  # per plane; a corner turning in both stays under 10 degrees per waypoint
SPARSE_MAX_TURN_DEG = 60.0  # an arc's autopilot waypoints (FlyablePath.sparse) are at most this far apart
RADIUS_PAD = 1.005  # arcs are flown a little wider than the limit, absorbing chord/arc rounding
PROFILE_PAD = 1.02
VERTICAL_CLIMB_DEG = 30.0  # steepest climb and descent of the vertical manoeuvre (fix 4)
Replan = Callable[[float], Array | None]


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
        return {
            "plane": self.plane,
            "corner": self.corner,
            "radius": self.radius,
            "angle_deg": self.angle_deg,
            "start": list(self.start),
            "end": list(self.end),
            "center": list(self.center),
        }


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
    sparse: Array | None = (
        None  # (k, d): the autopilot's waypoints, a subset of `waypoints`; see sparse_waypoints
    )

    @property
    def turn_starts(self) -> Array:
        pts = [a.start for a in self.arcs]
        return np.array(pts) if pts else np.zeros((0, self.polyline.shape[1]))

    def extra(self) -> dict:
        """Fields for PlanResult.extra / the CLI's JSON."""
        out = {
            "arcs": [a.to_json() for a in self.arcs],
            "turn_starts": [list(map(float, p)) for p in self.turn_starts],
            "corner_fixes": list(self.fixes),
            "replanned": self.replanned,
        }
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
class Fillet:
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
    def build(cls, pts: Array, radius: float) -> Fillet:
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
                bx, by = (
                    P[-1] if i + 1 >= n - 1 else V[i + 1][5:7]
                )  # (>=: a single ground point, a vertical path)
                span = knots[k + 1] - knots[k]
                rows.append(
                    [knots[k], ax, ay, bx - ax, by - ay, span if span > 1e-12 else math.inf, 0.0, 1.0]
                )
            else:  # arc at vertex (k + 1) // 2
                v = V[(k + 1) // 2]
                cx, cy = v[3], v[4]
                rows.append([knots[k], cx, cy, 0.0, 0.0, 1.0, math.atan2(v[6] - cy, v[5] - cx), v[2]])
                arc_pieces = arc_pieces or knots[k + 1] > knots[k]
        table = np.array(V)
        return cls(
            pts,
            radius,
            table[:, 0],
            table[:, 1],
            table[:, 2],
            table[:, 3:5],
            table[:, 5:7],
            table[:, 7:9],
            np.array(knots),
            table[:, 9],
            np.array(Ls),
            np.array(rows),
            arc_pieces and radius > 0,
        )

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
        inside = (piece & 1).astype(bool) & (
            s > knots[np.minimum(np.maximum(piece, 0), len(knots) - 1)] + 1e-12
        )
        return np.where(inside, (piece + 1) >> 1, -1)


# ---------------------------------------------------------------- building the curve


class Curve:
    """A polyline's ground track and profile fillets, and (on first use) its samples.

    The fillets are built at once; `points`, `h_arc`, `v_arc` and `sag` are
    computed when first asked for, so a round of the fixes that only merges
    corners (fix 3) never samples the curve.
    """

    def __init__(self, poly: Array, r1: float, r2: float):
        self.poly = poly
        self.r2 = r2
        xy, self.groups = _dedupe_xy(poly)  # polyline vertices per ground-track vertex (a vertical segment
        self.ground = Fillet.build(xy, r1 * RADIUS_PAD if r1 > 0 else 0.0)  # shares one)

    @cached_property
    def profile(self) -> Fillet | None:
        poly = self.poly
        if poly.shape[1] == 2:
            return None
        s_of_vertex = np.zeros(len(poly))
        for gi, g in enumerate(self.groups):
            s_of_vertex[g] = self.ground.mid_s[gi]
        prof_pts = np.column_stack([s_of_vertex, poly[:, 2]])
        # The profile's horizontal distance is measured along arcs of the ground track, an autopilot's (and a
        # checker's) along chords between waypoints: a wider pad keeps the chord-measured radius above R2.
        return Fillet.build(prof_pts, self.r2 * PROFILE_PAD if self.r2 > 0 else 0.0)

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
        both = profile.evaluate(
            np.concatenate([tau, mid_tau])
        )  # one lookup for the samples and chord middles
        sz, mid_s = both[: len(tau)], both[len(tau) :, 0]
        pts = np.column_stack([ground.evaluate(sz[:, 0]), sz[:, 1]])
        h = ground.in_arc(mid_s)
        v = profile.in_arc(mid_tau)
        sag = np.where(h >= 0, ground.radius * (1 - math.cos(step / 2)), 0.0) + np.where(
            v >= 0, profile.radius * (1 - math.cos(step / 2)), 0.0
        )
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


def build_curve(poly: Array, r1: float, r2: float, memo: dict | None = None) -> Curve:
    """The curve of `poly`; with `memo`, each polyline is built once (the curve is a pure function of it)."""
    if memo is None:
        return Curve(poly.copy(), r1, r2)
    key = ("curve", poly.shape, poly.tobytes(), r1, r2)
    got = memo.get(key)
    if got is None:
        got = memo[key] = Curve(poly.copy(), r1, r2)
    return got
