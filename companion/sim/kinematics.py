"""A kinematic model that flies a mission the way ArduCopter and ArduPlane fly corners.

Pure functions on local east/north/up metres, so a whole mission flies in
simulated time as fast as the CPU allows; the vehicle wraps them to fly in
(scaled) real time and stream its position. Calibrated against ArduPilot
4.7 SITL (bench/sim_calibration.py, docs/limits.md "Simulated vehicle
against real ArduPilot"):

- Copter, ArduCopter's S-curve waypoint navigation: each leg is a speed
  profile along its line (accelerate at WPNAV_ACCEL to WPNAV_SPEED, cruise,
  decelerate to a stop at its end), and the next leg's profile starts while
  this one is still decelerating, so the two add up into a rounded corner
  inside the waypoint. The overlap is the longest that keeps the corner
  within `copter_corner_m` of the waypoint (a fit of the flown corners:
  0.85 WPNAV_RADIUS at gentle turns, less at sharp ones), which makes the
  copter slow down for sharp turns as the real one does and never swing
  outside the corner. The whole track is computed at once with numpy.
- Plane, ArduPlane's L1 controller: a waypoint counts as reached within its
  acceptance distance (param2 if > 0, else min(WP_RADIUS, L1 distance)
  scaled by turn angle / 90 degrees) or once past the line through it
  perpendicular to its leg; the plane then tracks the next leg from the
  reached waypoint with L1 guidance (lateral acceleration
  4 zeta^2 V^2 sin(eta) / L1, L1 = NAVL1_PERIOD * NAVL1_DAMPING * V / pi),
  banking with a rate limit and a lag up to the roll limit or the fitted
  cap, whichever is lower (PLANE_* below). LOITER_TIME circles
  WP_LOITER_RAD (L1's loiter law) for its time once on the circle.

Both fly the position items in mission order (TAKEOFF, WAYPOINT,
LOITER_TIME, LAND, ...), follow DO_JUMP and honour DO_CHANGE_SPEED; the
other DO_ commands are not flown. RTL flies straight home as ArduPilot's
RTL does: the copter stops, climbs to RTL_ALT when below it, returns at the
higher altitude and lands at home; the plane turns for home at
RTL_ALTITUDE (climbing or sinking on the way) and circles home at its RTL
radius for RTL_CIRCLES_MODELLED turns, then holds there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.geodesy import GeoPoint, to_geodetic

G = 9.80665
# ArduCopter SITL, fitted (bench/sim_calibration.py): the rounded corner passes this fraction of
# WPNAV_RADIUS inside the waypoint at gentle turns (copter_corner_m).
COPTER_CORNER_FRACTION = 0.85
# ArduPlane SITL, fitted: its ground speed in still air was 1.065 x AIRSPEED_CRUISE (23.4 m/s at
# 22, at 80 m and at 660 m above home); it rolled into a turn at about 60 deg/s, held its 65 degree
# limit only for moments and levelled briefly halfway round, so that its turns averaged about 50
# degrees of bank: the model banks at most PLANE_BANK_CAP_DEG (or the roll limit when lower), rolls
# at most PLANE_ROLL_RATE_DEG_S, with a first-order lag of PLANE_ROLL_TAU_S.
PLANE_GROUND_SPEED_FACTOR = 1.065
PLANE_BANK_CAP_DEG = 50.0
PLANE_ROLL_RATE_DEG_S = 60.0
PLANE_ROLL_TAU_S = 0.6
PLANE_STEP_S = 0.05  # the plane's integration step
RTL_CIRCLES_MODELLED = 2  # the plane's circles at home after RTL (the real one circles until told otherwise)


@dataclass(frozen=True)
class Limits:
    """What the model flies by, from the vehicle's parameters (profiles.Profile.limits)."""

    speed_mps: float
    turn_radius_m: float  # plane: V^2 / (g tan(roll limit)); copter: V^2 / WPNAV_ACCEL
    climb_mps: float
    sink_mps: float
    accept_radius_m: float  # plane: WP_RADIUS; copter: WPNAV_RADIUS
    kind: str = "plane"  # "plane" (L1) or "copter" (S-curves)
    accel_mps2: float = 2.5  # copter: WPNAV_ACCEL
    l1_period_s: float = 17.0  # plane: NAVL1_PERIOD
    l1_damping: float = 0.75  # plane: NAVL1_DAMPING
    loiter_radius_m: float = 60.0  # plane: WP_LOITER_RAD
    roll_limit_rad: float = math.radians(45.0)  # plane: ROLL_LIMIT_DEG
    bank_cap_rad: float = math.radians(PLANE_BANK_CAP_DEG)
    roll_rate_rad_s: float = math.radians(PLANE_ROLL_RATE_DEG_S)
    roll_tau_s: float = PLANE_ROLL_TAU_S
    ground_speed_factor: float = PLANE_GROUND_SPEED_FACTOR  # plane: ground speed / commanded airspeed
    rtl_alt_m: float | None = None  # copter RTL_ALT, plane RTL_ALTITUDE (None: the altitude it is at)
    rtl_loiter_radius_m: float = 60.0  # plane: RTL_RADIUS, else WP_LOITER_RAD

    def rtl_up_m(self, up_m: float) -> float:
        """The altitude RTL returns at from `up_m`: a copter only climbs to RTL_ALT, a plane goes to it."""
        if self.rtl_alt_m is None:
            return up_m
        return max(up_m, self.rtl_alt_m) if self.kind == "copter" else self.rtl_alt_m

    @property
    def turn_rate_rad_s(self) -> float:
        return self.speed_mps / max(self.turn_radius_m, 1e-6)

    def l1_distance_m(self, ground_speed_mps: float) -> float:
        """ArduPlane's L1 distance, NAVL1_PERIOD * NAVL1_DAMPING * ground speed / pi."""
        return max(self.l1_period_s * self.l1_damping * ground_speed_mps / math.pi, 1.0)


@dataclass(frozen=True)
class State:
    """Position in metres east/north/up of home; heading clockwise from north; ground speed; bank."""

    east_m: float = 0.0
    north_m: float = 0.0
    up_m: float = 0.0
    heading_rad: float = 0.0
    t_s: float = 0.0
    speed_mps: float = 0.0
    roll_rad: float = 0.0


@dataclass(frozen=True)
class TrackPoint:
    t_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL
    heading_deg: float
    target_seq: int


@dataclass(frozen=True)
class NavItem:
    """One position item as the model flies it."""

    seq: int
    command: int
    target: tuple[float, float, float]  # east, north, up of home
    accept_m: float = 0.0  # ArduPlane's acceptance radius (param2 as stored, a byte); 0: the default
    hold_s: float = 0.0  # copter: waypoint delay (param1); both: LOITER_TIME's time
    loiter_radius_m: float = 0.0  # LOITER_TIME param3 (signed, negative counter-clockwise); 0: default
    speed_mps: float | None = None  # from a DO_CHANGE_SPEED before it


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def turn_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """The heading change at b flying a -> b -> c (0 straight on, pi straight back)."""
    u, v = np.asarray(b) - np.asarray(a), np.asarray(c) - np.asarray(b)
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu < 1e-9 or nv < 1e-9:
        return 0.0
    return math.acos(max(-1.0, min(1.0, float(u @ v) / (nu * nv))))


# ---------------------------------------------------------------- copter


def copter_corner_m(radius_m: float, theta: float) -> float:
    """How far inside the waypoint ArduCopter's rounded corner passes at a turn of `theta` radians.

    Fitted to ArduCopter 4.7 SITL (WPNAV_RADIUS 2 m, 10 m/s, 2.5 m/s^2): 1.7 m at
    30 degrees down to 1.0 m at 135 degrees.
    """
    return COPTER_CORNER_FRACTION * radius_m * math.sqrt(max(0.0, math.cos(theta / 2)))


@dataclass(frozen=True)
class _Leg:
    seq: int
    start: np.ndarray  # ENU
    unit: np.ndarray
    length: float
    speed: float  # cruise along the leg
    accel: float
    t0: float = 0.0

    @property
    def t_acc(self) -> float:
        return min(self.speed / self.accel, math.sqrt(self.length / self.accel))

    @property
    def v_peak(self) -> float:
        return self.accel * self.t_acc

    @property
    def duration(self) -> float:
        cruise = max(0.0, self.length - self.v_peak * self.t_acc) / max(self.speed, 1e-9)
        return 2 * self.t_acc + cruise

    def profile(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance along the leg and speed at times t (absolute), a trapezoid from rest to rest."""
        tau = np.clip(t - self.t0, 0.0, self.duration)
        a, ta, vp, dur = self.accel, self.t_acc, self.v_peak, self.duration
        s_acc = 0.5 * a * ta * ta
        s = np.where(
            tau <= ta,
            0.5 * a * tau * tau,
            np.where(
                tau <= dur - ta,
                s_acc + vp * (tau - ta),
                self.length - 0.5 * a * (dur - tau) ** 2,
            ),
        )
        v = np.where(tau <= ta, a * tau, np.where(tau <= dur - ta, vp, a * (dur - tau)))
        v = np.where((t - self.t0 <= 0) | (t - self.t0 >= dur), 0.0, v)
        return s, v


def _copter_legs(nav: list[NavItem], limits: Limits, start: State) -> list[tuple[_Leg, float]]:
    """The legs (with start times) and the wait after each; LAND is a leg to above the point, then down."""
    pos = np.array([start.east_m, start.north_m, start.up_m])
    raw: list[tuple[int, np.ndarray, float, bool, float]] = []  # seq, end, hold, may blend, speed
    speed = limits.speed_mps
    for k, item in enumerate(nav):
        if item.speed_mps is not None:
            speed = item.speed_mps
        end = np.array(item.target)
        then = nav[k + 1].command if k + 1 < len(nav) else None
        if item.command in (mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_VTOL_TAKEOFF):
            # a climb where the vehicle is (an RTL's climb too, whose target is home)
            end = np.array([pos[0], pos[1], item.target[2]])
            raw.append((item.seq, end, 0.0, False, speed))
        elif item.command in (mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_VTOL_LAND):
            raw.append((item.seq, np.array([end[0], end[1], pos[2]]), 0.0, False, speed))
            raw.append((item.seq, end, 0.0, False, speed))
        else:  # ArduCopter stops before an RTL: it flies no corner into it
            blend = item.command == mavlink.MAV_CMD_NAV_WAYPOINT and item.hold_s <= 0
            blend = blend and then not in (
                mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
                mavlink.MAV_CMD_NAV_TAKEOFF,
                mavlink.MAV_CMD_NAV_VTOL_TAKEOFF,
            )
            raw.append((item.seq, end, item.hold_s, blend, speed))
        pos = raw[-1][1]
    legs: list[_Leg] = []
    pos = np.array([start.east_m, start.north_m, start.up_m])
    for seq, end, _hold, _blend, speed in raw:
        d = end - pos
        length = float(np.linalg.norm(d))
        unit = d / length if length > 1e-9 else np.zeros(3)
        horiz = float(np.hypot(d[0], d[1]))
        v = speed
        if horiz > 1e-9:
            v = speed * length / horiz
        else:
            v = math.inf
        if d[2] > 1e-9:
            v = min(v, limits.climb_mps * length / d[2])
        elif d[2] < -1e-9:
            v = min(v, limits.sink_mps * length / -d[2])
        legs.append(
            _Leg(seq, pos, unit, length, max(v, 0.1) if math.isfinite(v) else speed, limits.accel_mps2)
        )
        pos = end
    out: list[tuple[_Leg, float]] = []
    t = start.t_s
    for k, leg in enumerate(legs):
        leg = _Leg(leg.seq, leg.start, leg.unit, leg.length, leg.speed, leg.accel, t)
        _, _, hold, blend, _ = raw[k]
        overlap = 0.0
        if blend and k + 1 < len(legs) and leg.length > 1e-6 and legs[k + 1].length > 1e-6:
            nxt = legs[k + 1]
            theta = math.acos(max(-1.0, min(1.0, float(leg.unit @ nxt.unit))))
            half = math.sin(theta / 2)
            # the two profiles overlap by `overlap` seconds; the corner then passes
            # a * overlap^2 * sin(theta/2) / 4 inside the waypoint
            corner = copter_corner_m(limits.accept_radius_m, theta)
            overlap = math.sqrt(4 * corner / (leg.accel * half)) if half > 1e-9 else math.inf
            overlap = min(overlap, leg.t_acc, nxt.t_acc)
        out.append((leg, hold))
        t = leg.t0 + leg.duration - overlap + hold
    return out


def fly_copter(
    nav: list[NavItem], limits: Limits, dt: float = 0.2, start: State = State(), max_time_s: float = 7200.0
) -> list[tuple[State, int]]:
    """ArduCopter's track through `nav`, every `dt` seconds (vectorised)."""
    legs = _copter_legs(nav, limits, start)
    if not legs:
        return [(start, -1)]
    last, hold = legs[-1]
    t_end = min(max_time_s, last.t0 + last.duration + hold)
    t = np.arange(start.t_s, t_end + dt * 0.5, dt)
    pos = np.tile([start.east_m, start.north_m, start.up_m], (len(t), 1)).astype(float)
    vel = np.zeros((len(t), 3))
    seq = np.full(len(t), -1)
    prev_end = -math.inf
    for leg, _ in legs:
        s, v = leg.profile(t)
        pos += s[:, None] * leg.unit
        vel += v[:, None] * leg.unit
        # the mission moves on once the previous leg's profile has ended (ArduCopter: a fast waypoint is
        # reached when its S-curve target arrives), which is when the blended corner is flown
        seq = np.where(t >= max(leg.t0, prev_end), leg.seq, seq)
        prev_end = leg.t0 + leg.duration
    speed = np.hypot(vel[:, 0], vel[:, 1])
    heading = np.arctan2(vel[:, 0], vel[:, 1])
    moving = speed > 0.05
    idx = np.where(moving, np.arange(len(t)), 0)
    np.maximum.accumulate(idx, out=idx)
    heading = np.where(moving[idx], heading[idx], start.heading_rad)
    states = [(start, -1)]
    for k in range(1, len(t)):
        states.append(
            (
                State(
                    float(pos[k, 0]),
                    float(pos[k, 1]),
                    float(pos[k, 2]),
                    float(heading[k]) % (2 * math.pi),
                    float(t[k]),
                    float(speed[k]),
                ),
                int(seq[k]),
            )
        )
    return states


# ---------------------------------------------------------------- plane


def plane_acceptance_m(limits: Limits, item: NavItem, theta: float, speed_mps: float) -> float:
    """ArduPlane's waypoint acceptance: param2, else min(WP_RADIUS, L1) * min(1, turn / 90 degrees)."""
    if item.accept_m > 0:
        return item.accept_m
    return min(limits.accept_radius_m, limits.l1_distance_m(speed_mps)) * min(1.0, theta / (math.pi / 2))


def _l1_waypoint(
    pn: float,
    pe: float,
    vn: float,
    ve: float,
    an: float,
    ae: float,
    bn: float,
    be: float,
    l1: float,
    k_l1: float,
) -> float:
    """AP_L1_Control::update_waypoint: lateral acceleration (positive turns right) to fly a -> b.

    Positions and velocities are north, east (ArduPilot's order), so that the
    cross product x % y is x.n * y.e - x.e * y.n.
    """
    v = math.hypot(vn, ve)
    abn, abe = bn - an, be - ae
    ab_len = math.hypot(abn, abe)
    if ab_len < 1e-6:
        abn, abe = bn - pn, be - pe
    norm = max(math.hypot(abn, abe), 1e-6)
    un, ue = abn / norm, abe / norm
    xn, xe = pn - an, pe - ae  # A_air
    a_dist = math.hypot(xn, xe)
    along = xn * un + xe * ue
    if a_dist > l1 and along / max(a_dist, 1.0) < -0.7071:  # behind A: fly to A
        tn, te = -xn / a_dist, -xe / a_dist
        nu = math.atan2(vn * te - ve * tn, vn * tn + ve * te)
    elif along > ab_len + v * 3.0:  # 3 s past B: fly to B
        yn, ye = pn - bn, pe - be
        d = max(math.hypot(yn, ye), 1e-6)
        tn, te = -yn / d, -ye / d
        nu = math.atan2(vn * te - ve * tn, vn * tn + ve * te)
    else:
        xtrack = xn * ue - xe * un
        nu2 = math.atan2(vn * ue - ve * un, vn * un + ve * ue)
        nu1 = math.asin(max(-0.7071, min(0.7071, xtrack / max(l1, 0.1))))
        nu = nu1 + nu2
    nu = max(-math.pi / 2, min(math.pi / 2, nu))
    return k_l1 * v * v / l1 * math.sin(nu)


def _l1_loiter(
    pn: float,
    pe: float,
    vn: float,
    ve: float,
    cn: float,
    ce: float,
    radius: float,
    direction: int,
    limits: Limits,
    l1: float,
) -> tuple[float, bool]:
    """AP_L1_Control::update_loiter: (lateral acceleration, on the circle); direction 1 is clockwise."""
    v = max(math.hypot(vn, ve), 1e-6)
    omega = 2 * math.pi / limits.l1_period_s
    kx, kv = omega * omega, 2 * limits.l1_damping * omega
    k_l1 = 4 * limits.l1_damping**2
    xn, xe = pn - cn, pe - ce
    dist = math.hypot(xn, xe)
    un, ue = (xn / dist, xe / dist) if dist > 0.1 else (vn / v, ve / v)
    xvel_cap = un * ve - ue * vn
    lvel_cap = -(vn * un + ve * ue)
    nu = max(-math.pi / 2, min(math.pi / 2, math.atan2(xvel_cap, lvel_cap)))
    cap = k_l1 * v * v / l1 * math.sin(nu)
    err = dist - radius
    pd = err * kx - lvel_cap * kv
    vt = xvel_cap * direction
    if lvel_cap < 0 and vt < 0:
        pd = max(pd, 0.0)
    circ = direction * (pd + vt * vt / max(0.5 * radius, radius + err))
    if err > 0 and direction * cap < direction * circ:
        return cap, False
    return circ, True


def fly_plane(
    nav: list[NavItem], limits: Limits, dt: float = 0.2, start: State = State(), max_time_s: float = 7200.0
) -> list[tuple[State, int]]:
    """ArduPlane's track through `nav` (L1 navigation), recorded every `dt` seconds.

    Integrated in steps of PLANE_STEP_S or less; waypoint arrival is checked every step.
    """
    states: list[tuple[State, int]] = [(start, -1)]
    n_sub = max(1, math.ceil(dt / PLANE_STEP_S - 1e-9))
    h = dt / n_sub
    roll_gain = 1.0 - math.exp(-h / max(limits.roll_tau_s, 1e-3))
    roll_max = min(limits.roll_limit_rad, limits.bank_cap_rad)
    droll_max = limits.roll_rate_rad_s * h
    k_l1 = 4 * limits.l1_damping**2
    speed = limits.speed_mps * limits.ground_speed_factor
    pn, pe = start.north_m, start.east_m
    up, psi, roll, t = start.up_m, start.heading_rad, start.roll_rad, start.t_s
    an, ae = pn, pe  # the leg's start (ArduPlane's prev_WP)
    sub = 0

    def advance(lat_acc: float, target_up: float, seq: int) -> None:
        nonlocal pn, pe, up, psi, roll, t, sub
        demand = max(-roll_max, min(roll_max, math.atan(lat_acc / G)))
        roll += max(-droll_max, min(droll_max, (demand - roll) * roll_gain))
        rate = G * math.tan(roll) / max(speed, 1e-3)
        mid = psi + 0.5 * rate * h
        pn += speed * h * math.cos(mid)
        pe += speed * h * math.sin(mid)
        psi = _wrap(psi + rate * h)
        up += max(-limits.sink_mps * h, min(limits.climb_mps * h, target_up - up))
        t += h
        sub += 1
        if sub % n_sub == 0:
            states.append((State(pe, pn, up, psi % (2 * math.pi), t, speed, roll), seq))

    for k, item in enumerate(nav):
        if item.speed_mps is not None:
            speed = item.speed_mps * limits.ground_speed_factor
        l1 = limits.l1_distance_m(speed)
        be, bn, bu = item.target
        if item.command in (mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_VTOL_TAKEOFF):
            # climb straight ahead on the current heading; the next leg starts where the climb ends
            while up < bu - 1.0 and t < max_time_s:
                advance(0.0, bu, item.seq)
            an, ae = pn, pe
            continue
        if item.command == mavlink.MAV_CMD_NAV_LOITER_TIME:
            radius = abs(item.loiter_radius_m) or limits.loiter_radius_m
            direction = -1 if item.loiter_radius_m < 0 else 1
            started: float | None = None
            while t < max_time_s and (started is None or t - started < item.hold_s):
                acc, on_circle = _l1_loiter(
                    pn,
                    pe,
                    speed * math.cos(psi),
                    speed * math.sin(psi),
                    bn,
                    be,
                    radius,
                    direction,
                    limits,
                    l1,
                )
                if on_circle and started is None:
                    started = t
                advance(acc, bu, item.seq)
            an, ae = bn, be
            continue
        theta = math.pi / 2
        if k + 1 < len(nav):
            theta = turn_angle(np.array([ae, an]), np.array([be, bn]), np.array(nav[k + 1].target[:2]))
        accept = plane_acceptance_m(limits, item, theta, speed)
        abn, abe = bn - an, be - ae
        while t < max_time_s:
            if math.hypot(pn - bn, pe - be) <= accept or (pn - bn) * abn + (pe - be) * abe >= 0.0:
                break  # within the acceptance distance, or past the finish line through b
            acc = _l1_waypoint(pn, pe, speed * math.cos(psi), speed * math.sin(psi), an, ae, bn, be, l1, k_l1)
            advance(acc, bu, item.seq)
        an, ae = bn, be
    return states


def fly_nav(
    nav: list[NavItem], limits: Limits, dt: float = 0.2, start: State = State(), max_time_s: float = 7200.0
) -> list[tuple[State, int]]:
    """The copter's or the plane's track through `nav`, by `limits.kind`."""
    fly_fn = fly_copter if limits.kind == "copter" else fly_plane
    return fly_fn(nav, limits, dt, start, max_time_s)


def to_track(states: list[tuple[State, int]], home: GeoPoint) -> list[TrackPoint]:
    if not states:
        return []
    enu = np.array([(s.east_m, s.north_m, s.up_m) for s, _ in states])
    lla = to_geodetic(enu, home)
    return [
        TrackPoint(s.t_s, float(p[0]), float(p[1]), float(p[2]), math.degrees(s.heading_rad) % 360, seq)
        for (s, seq), p in zip(states, lla)
    ]
