"""Cyrus-Beck clipping of a segment (or line) against half-spaces: the one clipping helper of the planner.

A segment a + t (b - a) lies in the half-space n . p <= h when
``num - den * t >= 0`` with ``num = h - n . a`` and ``den = n . (b - a)``;
callers pass those (num, den) pairs, grown by a margin where they need one.

>>> clip_segment([(1.0, 2.0), (1.0, -2.0)])  # -0.5 <= t <= 0.5, clipped to [0, 1]
(0.0, 0.5)
>>> clip_segment([(-1.0, 0.0)]) is None  # parallel and outside
True
"""

from __future__ import annotations

from collections.abc import Iterable


def clip_segment(
    terms: Iterable[tuple[float, float]],
    t_lo: float = 0.0,
    t_hi: float = 1.0,
    parallel: float = 1e-300,
    slack: float = 0.0,
) -> tuple[float, float] | None:
    """The interval of t in [t_lo, t_hi] with num - den * t >= 0 for every (num, den), or None when empty.

    A term with ``|den| < parallel`` does not move along its plane's normal:
    it keeps the segment when ``num >= slack`` and empties it otherwise.
    """
    found = clip_segment_faces(terms, t_lo, t_hi, parallel, slack)
    return None if found is None else (found[0], found[2])


def clip_segment_faces(
    terms: Iterable[tuple[float, float]],
    t_lo: float = 0.0,
    t_hi: float = 1.0,
    parallel: float = 1e-300,
    slack: float = 0.0,
) -> tuple[float, int, float, int] | None:
    """`clip_segment` with the terms that bound it: (t0, entry term, t1, exit term), or None.

    A term index is -1 where the bound stayed at t_lo (t_hi); on a tie the
    first term reaching the bound is kept.
    """
    t0, t1, i_in, i_out = t_lo, t_hi, -1, -1
    for i, (num, den) in enumerate(terms):
        if abs(den) < parallel:
            if num < slack:
                return None
            continue
        t = num / den
        if den < 0.0:
            if t > t0:
                t0, i_in = t, i
        elif t < t1:
            t1, i_out = t, i
        if t0 > t1:
            return None
    return t0, i_in, t1, i_out


def slab_span(a, b, lo, hi) -> tuple[float, float] | None:
    """The parameter interval [t0, t1] of a -> b inside the axis-aligned box lo..hi, or None."""
    terms = []
    for k in range(len(a)):
        d = b[k] - a[k]
        terms += [(hi[k] - a[k], d), (a[k] - lo[k], -d)]
    return clip_segment(terms, parallel=1e-15)
