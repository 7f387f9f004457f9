"""Geodesy: ENU round trips, hand-derived distances, and refusal of impossible points."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.geo.geodesy import (
    WGS84_A_M,
    WGS84_E2,
    GeodesyError,
    GeoPoint,
    enu_to_geodetic,
    enu_to_horizontal,
    geodetic_to_enu,
    horizontal_to_enu,
    to_enu,
    to_geodetic,
)

SITL = GeoPoint(-35.3632621, 149.1652374, 584.0)


def test_point_straight_up_is_pure_up():
    e, n, u = geodetic_to_enu(SITL.lat_deg, SITL.lon_deg, SITL.alt_m + 10.0, SITL)
    assert abs(e) < 1e-6 and abs(n) < 1e-6
    assert u == pytest.approx(10.0, abs=1e-6)


def test_one_degree_east_on_the_equator_is_the_chord():
    # On the equator the ECEF circle has radius a: east = a sin(1 deg), up = a (cos(1 deg) - 1).
    home = GeoPoint(0.0, 0.0, 0.0)
    e, n, u = geodetic_to_enu(0.0, 1.0, 0.0, home)
    assert e == pytest.approx(WGS84_A_M * math.sin(math.radians(1.0)), abs=1e-4)
    assert n == pytest.approx(0.0, abs=1e-6)
    assert u == pytest.approx(WGS84_A_M * (math.cos(math.radians(1.0)) - 1.0), abs=1e-4)
    assert e == pytest.approx(111_314.5, abs=1.0)


def test_small_step_north_matches_the_meridian_radius():
    # 0.001 deg north at -35 deg, 584 m up: arc (M + h) dlat with the meridian radius
    # M = a (1 - e2) / (1 - e2 sin^2 lat)^1.5.
    lat = SITL.lat_deg
    m = WGS84_A_M * (1 - WGS84_E2) / (1 - WGS84_E2 * math.sin(math.radians(lat)) ** 2) ** 1.5
    e, n, _ = geodetic_to_enu(lat + 0.001, SITL.lon_deg, SITL.alt_m, SITL)
    assert n == pytest.approx((m + SITL.alt_m) * math.radians(0.001), abs=1e-3)
    assert abs(e) < 1e-6
    assert n == pytest.approx(110.96, abs=0.01)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-20_000, 20_000),
    st.floats(-20_000, 20_000),
    st.floats(-500, 3000),
    st.floats(-80, 80),
    st.floats(-179, 179),
)
def test_enu_round_trip_is_sub_millimetre(x, y, z, lat0, lon0):
    home = GeoPoint(lat0, lon0, 100.0)
    lla = to_geodetic(np.array([[x, y, z]]), home)
    back = to_enu(lla, home)
    assert np.abs(back - [[x, y, z]]).max() < 1e-4


@settings(max_examples=100, deadline=None)
@given(st.floats(-20_000, 20_000), st.floats(-20_000, 20_000))
def test_horizontal_round_trip(x, y):
    lat, lon = enu_to_horizontal(x, y, SITL)
    e, n = horizontal_to_enu(lat, lon, SITL)
    assert abs(e - x) < 1e-4 and abs(n - y) < 1e-4


def test_vectorised_shapes():
    lat = np.full((4, 5), SITL.lat_deg) + np.linspace(0, 0.01, 5)
    lon = np.full((4, 5), SITL.lon_deg)
    e, n, u = geodetic_to_enu(lat, lon, 600.0, SITL)
    assert e.shape == n.shape == u.shape == (4, 5)
    la, lo, h = enu_to_geodetic(e, n, u, SITL)
    assert np.allclose(la, lat, atol=1e-10) and np.allclose(h, 600.0, atol=1e-6)


@pytest.mark.parametrize("lat,lon", [(math.nan, 0.0), (91.0, 0.0), (0.0, 181.0), (0.0, math.inf)])
def test_impossible_points_are_refused(lat, lon):
    with pytest.raises(GeodesyError):
        GeoPoint(lat, lon, 0.0)
    with pytest.raises(GeodesyError):
        geodetic_to_enu(lat, lon, 0.0, SITL)
