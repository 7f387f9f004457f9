"""Pure pieces of the sim: fault decisions, the kinematic model, profile limits."""

import math
import random

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.geodesy import GeoPoint, enu_to_horizontal, to_enu
from companion.mavlink.items import MissionItem
from companion.sim import kinematics, nav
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
    track = kinematics.to_track(nav.fly_states(_mission(), HOME, limits, dt=0.1), HOME)
    assert track[-1].target_seq == 4
    enu = to_enu([(p.lat_deg, p.lon_deg, p.alt_m) for p in track], HOME)
    for _target_seq, (_, target) in zip([2, 3, 4], nav.mission_targets(_mission(), HOME)[1:]):
        d = min(math.hypot(e - target[0], n - target[1]) for e, n, _ in enu)
        assert d <= limits.accept_radius_m + limits.speed_mps * 0.1
    assert max(p.alt_m for p in track) <= HOME.alt_m + 50 + 0.1  # ENU curvature round trip


def test_plane_track_curvature_respects_radius():
    limits = PLANE.limits({n: v for n, v, _ in PLANE.params})
    track = kinematics.to_track(nav.fly_states(_mission(), HOME, limits, dt=0.2), HOME)
    for a, b in zip(track, track[1:]):
        dh = abs((b.heading_deg - a.heading_deg + 180) % 360 - 180)
        assert math.radians(dh) <= limits.turn_rate_rad_s * 0.2 + 1e-9
    assert track[-1].target_seq == 4


def test_plane_bank_roll_rate_and_climb_are_bounded():
    limits = PLANE.limits({n: v for n, v, _ in PLANE.params})
    nav = [kinematics.NavItem(2, 16, (0.0, -1000.0, 500.0))]  # straight behind and far above
    states = kinematics.fly_plane(nav, limits, dt=0.1, max_time_s=20.0)
    bank = min(limits.roll_limit_rad, limits.bank_cap_rad)
    for (a, _), (b, _) in zip(states, states[1:]):
        assert abs(b.roll_rad) <= bank + 1e-9
        assert abs(b.roll_rad - a.roll_rad) <= limits.roll_rate_rad_s * 0.1 + 1e-9
        assert b.up_m - a.up_m <= limits.climb_mps * 0.1 + 1e-9
        step = math.hypot(b.east_m - a.east_m, b.north_m - a.north_m)
        assert step <= limits.speed_mps * limits.ground_speed_factor * 0.1 + 1e-9
    assert states[-1][0].north_m < 0  # it turned round


# ---- corners against real ArduPilot SITL (4.7.0-dev; bench/sim_calibration.py, docs/limits.md)

# Measured at the two 90 degree corners of the calibration flight: ArduCopter (WPNAV_SPEED 10 m/s,
# WPNAV_RADIUS 2 m, WPNAV_ACCEL 2.5 m/s^2) passed 1.3 m from the waypoint, cut 0.9 m, overshot under 1 m
# and slowed to 2.9 m/s; ArduPlane (plane.parm: 22 m/s, WP_RADIUS 50, NAVL1_PERIOD 15, ROLL_LIMIT_DEG 65)
# cut 11.6 and 9.8 m and overshot 22.8 and 24.6 m.
PLANE_SITL = {"AIRSPEED_CRUISE": 22.0, "ROLL_LIMIT_DEG": 65.0, "WP_RADIUS": 50, "NAVL1_PERIOD": 15.0}


def within(sim: float, real: float) -> bool:
    """The calibration's tolerance: 30 % or 3 m, whichever is larger."""
    return abs(sim - real) <= max(3.0, 0.3 * abs(real))


def _corner_items(leg_m: float, turn_deg: float, alt_m: float, accept_m: float = 0.0) -> list[MissionItem]:
    """Home, takeoff, then a leg north, a corner of `turn_deg` to the right, and a leg after it."""
    heading = math.radians(turn_deg)
    pts = [(0.0, leg_m), (0.0, 2 * leg_m), (leg_m * math.sin(heading), 2 * leg_m + leg_m * math.cos(heading))]
    items = [
        MissionItem(seq=0, command=16, frame=0, lat_deg=HOME.lat_deg, lon_deg=HOME.lon_deg, alt_m=HOME.alt_m),
        MissionItem(seq=1, command=mavlink.MAV_CMD_NAV_TAKEOFF, alt_m=alt_m),
    ]
    for east, north in pts:
        lat, lon = enu_to_horizontal(east, north, HOME)
        items.append(
            MissionItem(
                seq=len(items),
                command=16,
                params=(0, accept_m, 0, 0),
                lat_deg=float(lat),
                lon_deg=float(lon),
                alt_m=alt_m,
            )
        )
    return items


def _corner(states, leg_m: float, turn_deg: float) -> tuple[float, float, float]:
    """(inward cut, outward overshoot, closest to the waypoint) at the corner at (0, 2 leg_m)."""
    w = np.array([0.0, 2 * leg_m])
    h = math.radians(turn_deg)
    v = np.array([math.sin(h), math.cos(h)])
    inward_u, inward_v = np.array([1.0, 0.0]), np.array([v[1], -v[0]])  # a right turn: inside is right
    p = np.array([(s.east_m, s.north_m) for s, _ in states]) - w
    p = p[np.linalg.norm(p, axis=1) < leg_m * 0.5]
    a_in, a_out = p @ inward_u, p @ inward_v
    wedge = (a_in > 0) & (a_out > 0)
    cut = float(np.minimum(a_in, a_out)[wedge].max()) if wedge.any() else 0.0
    after = p @ v > 0
    over = float(max(0.0, (-a_out[after]).max())) if after.any() else 0.0
    return cut, over, float(np.linalg.norm(p, axis=1).min())


def test_copter_rounds_a_right_angle_inside_without_overshooting():
    limits = COPTER.limits({n: v for n, v, _ in COPTER.params})
    items = _corner_items(160.0, 90.0, 40.0)
    states = nav.fly_states(items, HOME, limits, dt=0.1)
    cut, over, closest = _corner(states, 160.0, 90.0)
    assert over <= 2.0, f"the copter swings {over:.1f} m outside a 90 degree corner (real: under 1 m)"
    assert within(cut, 0.9) and within(closest, 1.3), (cut, closest)
    assert closest <= limits.accept_radius_m
    slowest = min(s.speed_mps for s, _ in states if 250 < s.north_m < 330 and s.up_m > 39)
    assert within(slowest, 2.9), slowest
    assert states[-1][1] == items[-1].seq


def test_copter_slows_more_for_sharper_turns():
    limits = COPTER.limits({n: v for n, v, _ in COPTER.params})
    speeds = []
    for turn in (30.0, 60.0, 90.0, 135.0):
        states = nav.fly_states(_corner_items(160.0, turn, 40.0), HOME, limits, dt=0.1)
        corner = [s for s, _ in states if math.dist((s.east_m, s.north_m), (0.0, 320.0)) < 20]
        speeds.append(min(s.speed_mps for s in corner))
    assert speeds == sorted(speeds, reverse=True)
    for got, real in zip(speeds, (7.8, 4.5, 2.9, 1.3)):
        assert within(got, real), (speeds, real)


def test_plane_cuts_and_overshoots_a_right_angle_as_arduplane_sitl():
    limits = PLANE.limits({n: v for n, v, _ in PLANE.params} | PLANE_SITL)
    states = nav.fly_states(_corner_items(450.0, 90.0, 80.0), HOME, limits, dt=0.1)
    cut, over, closest = _corner(states, 450.0, 90.0)
    assert within(cut, (11.6 + 9.8) / 2), cut
    assert within(over, (22.8 + 24.6) / 2), over
    assert closest > 5.0  # reached WP_RADIUS before the corner, it turns inside: never over the waypoint


def test_plane_honours_param2_and_the_copter_ignores_it():
    plane = PLANE.limits({n: v for n, v, _ in PLANE.params} | PLANE_SITL)
    wide = _corner(nav.fly_states(_corner_items(450.0, 90.0, 80.0), HOME, plane, 0.1), 450.0, 90.0)
    tight = _corner(nav.fly_states(_corner_items(450.0, 90.0, 80.0, 5.0), HOME, plane, 0.1), 450.0, 90.0)
    assert tight[0] < wide[0] and tight[2] < wide[2]  # accepted 5 m out: it cuts less, passes nearer
    copter = COPTER.limits({n: v for n, v, _ in COPTER.params})
    a = nav.fly_states(_corner_items(160.0, 90.0, 40.0), HOME, copter, 0.1)
    b = nav.fly_states(_corner_items(160.0, 90.0, 40.0, 30.0), HOME, copter, 0.1)
    assert [(s.east_m, s.north_m) for s, _ in a] == [(s.east_m, s.north_m) for s, _ in b]


def test_do_jump_is_flown_and_the_plane_loiters_on_its_radius():
    items = _corner_items(450.0, 90.0, 80.0)
    last = items[-1]
    items += [
        MissionItem(seq=len(items), command=mavlink.MAV_CMD_DO_JUMP, params=(3, 1, 0, 0)),
        MissionItem(
            seq=len(items) + 1,
            command=mavlink.MAV_CMD_NAV_LOITER_TIME,
            params=(60, 0, 0, 0),
            lat_deg=last.lat_deg,
            lon_deg=last.lon_deg,
            alt_m=80,
        ),
    ]
    assert [n.seq for n in nav.nav_items(items, HOME)] == [1, 2, 3, 4, 3, 4, 6]
    limits = PLANE.limits({n: v for n, v, _ in PLANE.params})
    states = nav.fly_states(items, HOME, limits, dt=0.2)
    centre = nav.mission_targets(items, HOME)[-1][1][:2]
    circling = [s for s, seq in states if seq == 6][-100:]
    radii = [math.dist((s.east_m, s.north_m), centre) for s in circling]
    assert abs(float(np.median(radii)) - limits.loiter_radius_m) < 10
    assert states[-1][1] == 6
