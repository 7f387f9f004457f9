"""Pure pieces of the sim: fault decisions, the kinematic model, profile limits."""

import math
import random

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.geodesy import GeoPoint, to_enu
from companion.mavlink.items import MissionItem
from companion.sim import kinematics
from companion.sim.faults import Faults, plan_delivery
from companion.sim.profiles import COPTER, PLANE, PLANE_LEGACY

HOME = GeoPoint(-35.363262, 149.165237, 584.0)


def test_drop_rate_is_honoured():
    rng = random.Random(1)
    faults = Faults()
    delivered = sum(bool(plan_delivery(rng, 0.2, faults)) for _ in range(20000))
    assert 0.78 < delivered / 20000 < 0.82


def test_duplicates_reorder_and_silence():
    rng = random.Random(2)
    faults = Faults(duplicate=1.0, reorder=1.0, reorder_delay_s=0.05, delay_s=0.01)
    assert [round(d, 9) for d in plan_delivery(rng, 0.0, faults)] == [0.06, 0.06]
    faults.go_silent(10.0)
    assert plan_delivery(rng, 0.0, faults) == []
    faults.speak()
    assert plan_delivery(rng, 0.0, Faults()) == [0.0]


def test_plane_turn_radius_from_roll_and_airspeed():
    limits = PLANE.limits({n: v for n, v, _ in PLANE.params})
    assert math.isclose(limits.turn_radius_m, 22.0**2 / (9.80665 * math.tan(math.radians(45))), rel_tol=1e-9)
    legacy = PLANE_LEGACY.limits({n: v for n, v, _ in PLANE_LEGACY.params})
    assert math.isclose(legacy.turn_radius_m, limits.turn_radius_m, rel_tol=1e-9)
    copter = COPTER.limits({n: v for n, v, _ in COPTER.params})
    assert copter.speed_mps == 10.0 and copter.turn_radius_m == 40.0


def test_turn_rate_and_climb_are_bounded():
    limits = kinematics.Limits(20.0, 50.0, 2.0, 3.0, 10.0)
    s = kinematics.State()
    behind = (0.0, -1000.0, 500.0)  # straight behind and far above
    for _ in range(10):
        nxt = kinematics.step(s, behind, limits, 0.1)
        assert abs(kinematics._wrap(nxt.heading_rad - s.heading_rad)) <= limits.turn_rate_rad_s * 0.1 + 1e-12
        assert nxt.up_m - s.up_m <= 2.0 * 0.1 + 1e-12
        assert math.isclose(math.hypot(nxt.east_m - s.east_m, nxt.north_m - s.north_m), 2.0, rel_tol=1e-9)
        s = nxt


def _mission():
    items = [
        MissionItem(seq=0, command=16, frame=0, lat_deg=HOME.lat_deg, lon_deg=HOME.lon_deg, alt_m=HOME.alt_m),
        MissionItem(seq=1, command=mavlink.MAV_CMD_NAV_TAKEOFF, alt_m=30),
    ]
    for i, (dn, de) in enumerate([(0.004, 0.0), (0.004, 0.004), (0.0, 0.004)]):
        items.append(
            MissionItem(seq=i + 2, command=16, lat_deg=HOME.lat_deg + dn, lon_deg=HOME.lon_deg + de, alt_m=50)
        )
    return items


def test_flown_track_visits_every_waypoint_within_acceptance():
    limits = COPTER.limits({n: v for n, v, _ in COPTER.params})
    track = kinematics.fly(_mission(), HOME, limits, dt=0.1)
    assert track[-1].target_seq == 4
    enu = to_enu([(p.lat_deg, p.lon_deg, p.alt_m) for p in track], HOME)
    for _target_seq, (_, target) in zip([2, 3, 4], kinematics.mission_targets(_mission(), HOME)[1:]):
        d = min(math.hypot(e - target[0], n - target[1]) for e, n, _ in enu)
        assert d <= limits.accept_radius_m + limits.speed_mps * 0.1
    assert max(p.alt_m for p in track) <= HOME.alt_m + 50 + 0.1  # ENU curvature round trip


def test_plane_track_curvature_respects_radius():
    limits = PLANE.limits({n: v for n, v, _ in PLANE.params})
    track = kinematics.fly(_mission(), HOME, limits, dt=0.2)
    for a, b in zip(track, track[1:]):
        dh = abs((b.heading_deg - a.heading_deg + 180) % 360 - 180)
        assert math.radians(dh) <= limits.turn_rate_rad_s * 0.2 + 1e-9
