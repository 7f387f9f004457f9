"""Geodetic <-> local east-north-up (ENU) around a home point.

The planner works in metres on a local tangent plane; the vehicle speaks
latitude, longitude and altitude. This module is the one place that converts
between them: WGS84 geodetic -> ECEF -> ENU at home and back, exact (no flat
earth approximation), so the error is floating-point only (well under a
millimetre within 20 km). All functions take scalars or numpy arrays and
broadcast.

Altitudes here are ellipsoid/AMSL-agnostic: `alt_m` of a point and of home
must be in the same datum (the vehicle's AMSL altitude, as MAVLink
MAV_FRAME_GLOBAL carries it); `up` is then height above home.

>>> home = GeoPoint(-35.3632621, 149.1652374, 584.0)
>>> e, n, u = geodetic_to_enu(-35.3632621, 149.1652374, 594.0, home)
>>> round(float(u), 6), abs(round(float(e), 6)), abs(round(float(n), 6))
(10.0, 0.0, 0.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from companion.errors import InputError

# WGS84 ellipsoid.
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
WGS84_B_M = WGS84_A_M * (1.0 - WGS84_F)
_EP2 = (WGS84_A_M**2 - WGS84_B_M**2) / WGS84_B_M**2


class GeodesyError(InputError):
    """A point that has no place on the globe (NaN or latitude out of range)."""


@dataclass(frozen=True)
class GeoPoint:
    """A geodetic position: degrees and metres (altitude AMSL unless stated)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        check_lat_lon(self.lat_deg, self.lon_deg, what="GeoPoint")
        if not np.isfinite(self.alt_m):
            raise GeodesyError(f"GeoPoint: altitude {self.alt_m} is not finite")


def check_lat_lon(lat_deg: ArrayLike, lon_deg: ArrayLike, what: str = "point") -> None:
    """Raise GeodesyError unless every lat is in [-90, 90] and lon in [-180, 180]."""
    lat = np.asarray(lat_deg, dtype=float)
    lon = np.asarray(lon_deg, dtype=float)
    if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(lon))):
        raise GeodesyError(f"{what}: latitude/longitude is NaN or infinite")
    if np.any(np.abs(lat) > 90.0):
        raise GeodesyError(f"{what}: latitude out of [-90, 90]")
    if np.any(np.abs(lon) > 180.0):
        raise GeodesyError(f"{what}: longitude out of [-180, 180]")


def geodetic_to_ecef(lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike) -> np.ndarray:
    """Earth-centred earth-fixed coordinates, shape (..., 3), metres."""
    lat = np.radians(np.asarray(lat_deg, dtype=float))
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    h = np.asarray(alt_m, dtype=float)
    sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    n = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * sin_lat**2)
    x = (n + h) * cos_lat * np.cos(lon)
    y = (n + h) * cos_lat * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + h) * sin_lat
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def ecef_to_geodetic(xyz: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of geodetic_to_ecef (Bowring's method plus two Newton refinements)."""
    p_xyz = np.asarray(xyz, dtype=float)
    x, y, z = p_xyz[..., 0], p_xyz[..., 1], p_xyz[..., 2]
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    theta = np.arctan2(z * WGS84_A_M, p * WGS84_B_M)
    lat = np.arctan2(
        z + _EP2 * WGS84_B_M * np.sin(theta) ** 3,
        p - WGS84_E2 * WGS84_A_M * np.cos(theta) ** 3,
    )
    for _ in range(2):  # refine: makes the result exact to float precision
        n = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
        h = p / np.cos(lat) - n
        lat = np.arctan2(z, p * (1.0 - WGS84_E2 * n / (n + h)))
    n = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
    h = p / np.cos(lat) - n
    return np.degrees(lat), np.degrees(lon), h


def _rotation(home: GeoPoint) -> np.ndarray:
    """Rows are the east, north and up unit vectors at home, in ECEF."""
    lat, lon = np.radians(home.lat_deg), np.radians(home.lon_deg)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    return np.array(
        [
            [-so, co, 0.0],
            [-sl * co, -sl * so, cl],
            [cl * co, cl * so, sl],
        ]
    )


def geodetic_to_enu(
    lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike, home: GeoPoint
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """East, north, up in metres of points relative to home."""
    check_lat_lon(lat_deg, lon_deg)
    d = geodetic_to_ecef(lat_deg, lon_deg, alt_m) - geodetic_to_ecef(home.lat_deg, home.lon_deg, home.alt_m)
    enu = d @ _rotation(home).T
    return enu[..., 0], enu[..., 1], enu[..., 2]


def enu_to_geodetic(
    east_m: ArrayLike, north_m: ArrayLike, up_m: ArrayLike, home: GeoPoint
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude, longitude (degrees) and altitude (home's datum) of ENU points."""
    enu = np.stack(
        np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (east_m, north_m, up_m))), axis=-1
    )
    ecef = enu @ _rotation(home) + geodetic_to_ecef(home.lat_deg, home.lon_deg, home.alt_m)
    return ecef_to_geodetic(ecef)


def to_enu(points_lla: ArrayLike, home: GeoPoint) -> np.ndarray:
    """(N, 3) lat/lon/alt rows -> (N, 3) east/north/up rows."""
    p = np.asarray(points_lla, dtype=float)
    return np.stack(geodetic_to_enu(p[..., 0], p[..., 1], p[..., 2], home), axis=-1)


def to_geodetic(points_enu: ArrayLike, home: GeoPoint) -> np.ndarray:
    """(N, 3) east/north/up rows -> (N, 3) lat/lon/alt rows."""
    p = np.asarray(points_enu, dtype=float)
    return np.stack(enu_to_geodetic(p[..., 0], p[..., 1], p[..., 2], home), axis=-1)


def horizontal_to_enu(
    lat_deg: ArrayLike, lon_deg: ArrayLike, home: GeoPoint
) -> tuple[np.ndarray, np.ndarray]:
    """East, north of points taken at home's altitude: the planner's x, y.

    The planner's z is altitude above home, kept separate from x, y, so a
    point's x, y do not depend on its altitude.
    """
    e, n, _ = geodetic_to_enu(lat_deg, lon_deg, np.full(np.shape(lat_deg), home.alt_m), home)
    return e, n


def enu_to_horizontal(east_m: ArrayLike, north_m: ArrayLike, home: GeoPoint) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of horizontal_to_enu: latitude, longitude of planner x, y."""
    e = np.asarray(east_m, dtype=float)
    n = np.asarray(north_m, dtype=float)
    up = -(e**2 + n**2) / (2.0 * WGS84_A_M)  # the tangent plane's drop below home's altitude, first guess
    for _ in range(2):
        lat, lon, h = enu_to_geodetic(e, n, up, home)
        up = up - (h - home.alt_m)  # put the point back on home's altitude
    lat, lon, _ = enu_to_geodetic(e, n, up, home)
    return lat, lon
