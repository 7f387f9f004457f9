"""Memoised geometry that outlives one plan, and one switch that forgets it.

Per-obstacle geometry (grown hulls, footprints, the wall graph of a world)
depends only on the obstacle's values and the margin, so it is kept between
plans: the companion plans every leg of a mission in the same fence world,
and the obstacles it rebuilds per leg are equal by value. `clear()` empties
every such cache; the benchmark calls it before each timed run, so a
method's time includes all the preparation it needs, as a grid method's
includes its rasterising.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

_CACHES: list = []


def memo(maxsize: int = 4096) -> Callable:
    """`functools.lru_cache(maxsize)` that `clear()` knows about."""

    def wrap(fn: Callable) -> Callable:
        cached = lru_cache(maxsize=maxsize)(fn)
        _CACHES.append(cached)
        return cached

    return wrap


def clear() -> None:
    """Forget every memoised result (see the module docstring)."""
    for cached in _CACHES:
        cached.cache_clear()
