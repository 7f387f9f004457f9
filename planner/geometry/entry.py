"""Where a segment first comes within a margin of a convex obstacle: closed forms and the sampled refinement.

The shapes' exact ``segment_entry`` methods and the collision world share
these; they need only the obstacle's ``signed_distance`` / ``distance`` and
numpy (no fcl).

>>> ball_entry(np.array([0.0, 0.0]), np.array([10.0, 0.0]), (5.0, 0.0), 1.0)
0.4
"""

from __future__ import annotations

import math

import numpy as np

Array = np.ndarray


def ball_entry(a: Array, b: Array, center, radius: float) -> float | None:
    """Smallest t in [0, 1] with |a + t (b - a) - center| <= radius, or None."""
    fx = [float(a[k]) - float(center[k]) for k in range(len(center))]
    dx = [float(b[k]) - float(a[k]) for k in range(len(center))]
    cc = sum(v * v for v in fx) - radius * radius
    if cc <= 0.0:
        return 0.0
    aa = sum(v * v for v in dx)
    bb = sum(f * d for f, d in zip(fx, dx))
    if aa <= 0.0 or bb >= 0.0:
        return None
    disc = bb * bb - aa * cc
    if disc < 0.0:
        return None
    t = (-bb - math.sqrt(disc)) / aa
    return t if t <= 1.0 else None


def refine_entry(obstacle, a: Array, b: Array, margin: float, t0: float, t1: float) -> float | None:
    """The entry into the obstacle grown by `margin`, given [t0, t1] from a shape that contains it.

    When the bracketing shape's entry point is already within `margin` of the
    obstacle (a face entry, the common case) it is the exact answer; in a
    corner's rounded part the entry is found by sampling inside the bracket
    (`entry_parameter`, which errs early, never late).
    """
    p = a + t0 * (b - a)
    if margin <= 0.0 or obstacle.distance(p) <= margin * (1.0 + 1e-9) + 1e-12:
        return t0
    return entry_parameter(obstacle, a, b, margin, t0, t1)


def interval_from_breaks(inside, breaks) -> tuple[float, float] | None:
    """[first, last] of the breakpoints in [0, 1] where the convex set test `inside(t)` holds."""
    ts = sorted(t for t in breaks if 0.0 <= t <= 1.0)
    hits = [t for t in ts if inside(t)]
    if not hits:
        return None
    return hits[0], hits[-1]


def quadratic_roots(qa: float, qb: float, qc: float) -> list[float]:
    """Real roots of qa t^2 + qb t + qc (qb is the full linear coefficient)."""
    if abs(qa) < 1e-18:
        return [] if abs(qb) < 1e-18 else [-qc / qb]
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return []
    r = math.sqrt(disc)
    return [(-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa)]


def entry_parameter(
    obstacle,
    a: Array,
    b: Array,
    clearance: float,
    t_lo: float = 0.0,
    t_hi: float = 1.0,
    samples: int = 17,
    rounds: int = 5,
) -> float | None:
    """Smallest t in [0, 1] where a + t (b - a) comes within `clearance` of the obstacle.

    The signed distance to a convex set is convex along a line, so the set of
    t within clearance is one interval: sample t_lo..t_hi (the span of the
    obstacle's grown bounding box), find the first sample inside
    (or the minimum when the segment only grazes between samples), and refine
    the bracket. None when the segment stays outside.
    """
    d = b - a

    def depth(ts: Array) -> Array:
        return obstacle.signed_distance(a[None, :] + ts[:, None] * d[None, :]) - clearance

    ts = np.linspace(t_lo, t_hi, samples)
    vals = depth(ts)
    if vals[0] < 0:
        return float(t_lo)
    inside = np.flatnonzero(vals < 0)
    if inside.size == 0:
        # Grazing: find the minimum of the convex function by shrinking brackets.
        lo, hi = t_lo, t_hi
        for _ in range(rounds):
            ts = np.linspace(lo, hi, samples)
            vals = depth(ts)
            k = int(np.argmin(vals))
            if vals[k] < 0:
                break
            step = (hi - lo) / (samples - 1)
            lo, hi = max(t_lo, ts[k] - step), min(t_hi, ts[k] + step)
        else:
            return None
        inside = np.flatnonzero(vals < 0)
    k = int(inside[0])
    lo, hi = float(ts[k - 1]), float(ts[k])
    for _ in range(rounds):
        ts = np.linspace(lo, hi, samples)
        vals = depth(ts)
        k = int(np.flatnonzero(vals < 0)[0])
        lo, hi = float(ts[k - 1]), float(ts[k])
    return lo
