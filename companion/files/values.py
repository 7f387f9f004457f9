"""Values read from a file, checked where they stand: numbers, integers, positions, versions.

Every reader calls these with `where` (the item or line being read), so a
bad value is refused in one `PlanError` naming the item and the rule, and a
hostile value (a 5000-digit integer, 1e400, NaN) never escapes as another
exception.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

from companion.files.model import PlanError
from companion.geo.geodesy import GeodesyError, GeoPoint


def short(value: Any) -> str:
    """repr of a value from a file, cut short (a hostile file's value may be huge)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return "an integer of more than 30 digits"
    try:
        text = repr(value)
    except (RecursionError, ValueError):
        return f"a {type(value).__name__}"
    return text if len(text) <= 60 else text[:57] + "..."


def num(value: Any, where: str, allow_null: bool = False) -> float:
    """A finite number (null -> NaN, QGC's "unchanged", where `allow_null`)."""
    if value is None and allow_null:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlanError(f"{where}: {short(value)} is not a number")
    if isinstance(value, int) and abs(value) > 10**30:
        raise PlanError(f"{where}: {short(value)} is out of range")
    if not math.isfinite(value):
        raise PlanError(f"{where}: {short(value)} is not finite")
    return float(value)


def opt_num(value: Any, where: str) -> float | None:
    return None if value is None else num(value, where)


def integer(value: Any, where: str) -> int:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or (isinstance(value, float) and not (math.isfinite(value) and value.is_integer()))
    ):
        raise PlanError(f"{where}: {short(value)} is not an integer")
    if abs(value) > 2**32:
        raise PlanError(f"{where}: {short(value)} is out of range")
    return int(value)


def version(value: Any, allowed: tuple[int, ...], where: str) -> None:
    """A version field, checked when present (QGC writes them; hand-made files may leave them out)."""
    if value is None:
        return
    if type(value) is not int or value not in allowed:
        want = " or ".join(map(str, allowed))
        raise PlanError(f"{where}: version {short(value)} is not supported (need {want})")


def json_num(x: float) -> float | None:
    """NaN is written as null, as QGC does for 'unchanged' params."""
    return None if math.isnan(x) else x


def geo(lat: Any, lon: Any, alt: Any, where: str) -> GeoPoint:
    try:
        return GeoPoint(
            num(lat, f"{where} latitude"), num(lon, f"{where} longitude"), num(alt, f"{where} altitude")
        )
    except GeodesyError as exc:
        raise PlanError(f"{where}: {exc}") from None


def latlon_pair(value: Any, where: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) < 2:
        raise PlanError(f"{where}: expected [lat, lon], got {short(value)}")
    p = geo(value[0], value[1], 0.0, where)
    return p.lat_deg, p.lon_deg


def text_float(text: str, where: str, name: str) -> float:
    """A number field of a text line (`float()` takes "nan" and "inf": the rules refuse them later)."""
    try:
        return float(text)
    except ValueError:
        raise PlanError(f"{where}: {name} {short(text)} is not a number") from None


def text_int(text: str) -> int:
    """An integer field of a text line ("16" or "16.0"; not "16.5", "nan" or "1e30"): ValueError otherwise."""
    x = float(text)
    if not (math.isfinite(x) and x.is_integer() and abs(x) <= 2**32):
        raise ValueError(text)
    return int(x)


def fmt(x: float) -> str:
    """Shortest text that reads back to the same float; NaN as "NaN", which Mission Planner parses too."""
    x = float(x)
    if math.isnan(x):
        return "NaN"
    return repr(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


def content_lines(text: str) -> Iterator[tuple[int, str]]:
    """(line number, stripped line) of every line that is neither blank nor a `#` comment."""
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if line and not line.startswith("#"):
            yield n, line
