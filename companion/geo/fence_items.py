"""Fence items -> zones: the fence parameters (`FenceLimits`), the zone runs and their item rules.

`group_zones` splits MAVLink fence items into zones and checks each item
(command, position, vertex count, radius); a broken rule raises `FenceError`
naming the item's seq and the rule. `companion.geo.fence_world` turns the
zones into the planner's world.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from companion.errors import InputError
from companion.mavlink.command_ids import (
    CMD_CIRCLE_EXCL,
    CMD_CIRCLE_INCL,
    CMD_POLY_EXCL,
    CMD_POLY_INCL,
    FENCE_COMMANDS,
)
from companion.mavlink.items import MissionItem

# ArduPilot FENCE_TYPE bits (AC_Fence.h).
FENCE_TYPE_ALT_MAX = 1
FENCE_TYPE_CIRCLE = 2
FENCE_TYPE_POLYGON = 4
FENCE_TYPE_ALT_MIN = 8

DEFAULT_CEILING_M = 1000.0
MAX_RADIUS_M = 1e6  # a fence circle's largest radius: far past any flight, small enough for the geometry
DEFAULT_FLOOR_M = -100.0


class FenceError(InputError):
    """A fence the planner refuses; the message names the item's seq and the rule."""


# ====================================================================== limits from parameters


@dataclass(frozen=True)
class FenceLimits:
    """Altitude fence, margin and home circle, relative to home (metres)."""

    alt_max_m: float | None = None
    alt_min_m: float | None = None
    margin_m: float = 0.0
    home_radius_m: float | None = None
    sources: tuple[str, ...] = ()

    @classmethod
    def from_params(cls, params: Mapping[str, float]) -> FenceLimits:
        """From ArduPilot (FENCE_TYPE, FENCE_ALT_MAX/MIN, FENCE_RADIUS, FENCE_MARGIN)
        or PX4 (GF_MAX_VER_DIST, GF_MAX_HOR_DIST; 0 = off) parameters.

        ArduPilot's FENCE_TYPE is a bitmask: 1 max altitude, 2 circle around
        home of FENCE_RADIUS, 4 polygons, 8 min altitude. Fence items are
        always honoured (a stay-out zone drawn by the operator is avoided even
        when FENCE_TYPE does not enforce it).
        """
        src: list[str] = []
        alt_max = alt_min = radius = None
        margin = 0.0
        if "FENCE_TYPE" in params:
            ftype = int(params["FENCE_TYPE"])
            src.append(f"FENCE_TYPE={ftype}")
            if ftype & FENCE_TYPE_ALT_MAX and "FENCE_ALT_MAX" in params:
                alt_max = float(params["FENCE_ALT_MAX"])
                src.append(f"FENCE_ALT_MAX={alt_max:g} m")
            if ftype & FENCE_TYPE_ALT_MIN and "FENCE_ALT_MIN" in params:
                alt_min = float(params["FENCE_ALT_MIN"])
                src.append(f"FENCE_ALT_MIN={alt_min:g} m")
            if ftype & FENCE_TYPE_CIRCLE and "FENCE_RADIUS" in params:
                radius = float(params["FENCE_RADIUS"])
                src.append(f"FENCE_RADIUS={radius:g} m")
        if "FENCE_MARGIN" in params:
            margin = float(params["FENCE_MARGIN"])
            src.append(f"FENCE_MARGIN={margin:g} m")
        if params.get("GF_MAX_VER_DIST", 0) > 0:
            alt_max = float(params["GF_MAX_VER_DIST"])
            src.append(f"GF_MAX_VER_DIST={alt_max:g} m")
        if params.get("GF_MAX_HOR_DIST", 0) > 0:
            radius = float(params["GF_MAX_HOR_DIST"])
            src.append(f"GF_MAX_HOR_DIST={radius:g} m")
        return cls(alt_max, alt_min, margin, radius, tuple(src))


# ====================================================================== zones and world


HOME_CIRCLE_SEQ = -1  # the seq a FenceZone made from the home-circle parameters carries


@dataclass(frozen=True)
class FenceZone:
    """One fence zone in local ENU metres, with the convex pieces that represent it."""

    kind: str  # "polygon" or "circle"
    inclusion: bool
    seqs: tuple[int, ...]
    vertices_m: tuple[tuple[float, float], ...] = ()
    center_m: tuple[float, float] | None = None
    radius_m: float | None = None
    pieces_m: tuple[tuple[tuple[float, float], ...], ...] = ()

    @property
    def first_seq(self) -> int:
        return self.seqs[0]

    @property
    def is_home_circle(self) -> bool:
        """The autopilot's own circle round home (ArduPilot FENCE_RADIUS, PX4 GF_MAX_HOR_DIST), not an item."""
        return self.seqs == (HOME_CIRCLE_SEQ,)

    def describe(self) -> str:
        """The zone as an operator finds it: its fence item, or the parameter circle round home."""
        kind = "inclusion" if self.inclusion else "exclusion"
        if self.is_home_circle:
            return (
                f"the inclusion circle of {self.radius_m:g} m round home (ArduPilot FENCE_RADIUS with FENCE_TYPE "
                "bit 2, PX4 GF_MAX_HOR_DIST: raise the radius, or clear FENCE_TYPE bit 2, to fly further)"
            )
        return f"{kind} {self.kind} (seq {self.first_seq})"

    @property
    def circle(self) -> tuple[tuple[float, float], float]:
        """(centre, radius) in metres of a circle zone; TypeError for a polygon zone."""
        if self.center_m is None or self.radius_m is None:
            raise TypeError(f"fence zone at seq {self.first_seq} is a {self.kind}, not a circle")
        return self.center_m, self.radius_m


# ====================================================================== parsing the items


def _check_position(item: MissionItem) -> None:
    lat, lon = item.lat_deg, item.lon_deg
    if not (math.isfinite(lat) and math.isfinite(lon)):
        raise FenceError(f"fence item seq {item.seq}: latitude/longitude is NaN or infinite")
    if abs(lat) > 90.0 or abs(lon) > 180.0:
        raise FenceError(f"fence item seq {item.seq}: latitude/longitude ({lat}, {lon}) out of range")


def group_zones(items: Sequence[MissionItem]) -> list[tuple[int, list[MissionItem]]]:
    """Split fence items into (command, items) zones by the vertex counts in param1.

    Checks the run rules, positions and radii; geometry rules come later.
    """
    zones: list[tuple[int, list[MissionItem]]] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command not in FENCE_COMMANDS:
            raise FenceError(f"fence item seq {it.seq}: unknown fence command {it.command}")
        _check_position(it)
        if it.command in (CMD_POLY_INCL, CMD_POLY_EXCL):
            count = it.params[0]
            if not (math.isfinite(count) and count == int(count) and count >= 1):
                raise FenceError(f"fence item seq {it.seq}: vertex count {count} is not a positive integer")
            n = int(count)
            run = list(items[i : i + n])
            for k, v in enumerate(run):
                if v.command != it.command or v.params[0] != count:
                    raise FenceError(
                        f"fence item seq {v.seq}: vertex count does not match its run "
                        f"(zone from seq {it.seq} declares {n} vertices, item {k + 1} of them "
                        f"has command {v.command} and count {v.params[0]:g})"
                    )
                _check_position(v)
            if len(run) < n:
                raise FenceError(
                    f"fence item seq {it.seq}: vertex count does not match its run "
                    f"(declares {n} vertices, only {len(run)} follow)"
                )
            if n < 3:
                raise FenceError(f"fence item seq {it.seq}: polygon has fewer than 3 vertices ({n})")
            zones.append((it.command, run))
            i += n
            continue
        if it.command in (CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL):
            r = it.params[0]
            if not (math.isfinite(r) and r > 0):
                raise FenceError(f"fence item seq {it.seq}: circle radius {r} must be positive")
            if r > MAX_RADIUS_M:
                raise FenceError(
                    f"fence item seq {it.seq}: circle radius {r:g} m is over {MAX_RADIUS_M:g} m (1000 km)"
                )
        zones.append((it.command, [it]))
        i += 1
    return zones
