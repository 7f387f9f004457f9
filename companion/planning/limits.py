"""Vehicle turning limits from autopilot parameters: R1 (horizontal), R2 (vertical), speed.

The planner makes every corner flyable for R1/R2 (paper Sec. 2.2); this
module derives them from the parameters the vehicle already has, and says
which ones it used (`VehicleLimits.sources`) so the numbers can be logged
and shown to the operator. The table with units is in docs/limits.md.

Fixed-wing (coordinated level turn at bank phi, speed V):
    R1 = V^2 / (g tan(phi)), at least the loiter radius
    R2 = V^2 / a_v           (pull-up / push-over at vertical acceleration a_v)
    ArduPlane: V = AIRSPEED_CRUISE [m/s] (older TRIM_ARSPD_CM [cm/s]),
               phi = ROLL_LIMIT_DEG [deg] (older LIM_ROLL_CD [cdeg]),
               lower bound |WP_LOITER_RAD| [m], a_v = TECS_VERT_ACC [m/s^2],
               max pitch PTCH_LIM_MAX_DEG [deg] (older LIM_PITCH_MAX [cdeg]).
    PX4:       V = FW_AIRSPD_TRIM [m/s], phi = FW_R_LIM [deg],
               lower bound NAV_LOITER_RAD [m], a_v = FW_T_VERT_ACC [m/s^2],
               max pitch FW_P_LIM_MAX [deg].

Multicopter (turn at speed V with horizontal acceleration a):
    R1 = V^2 / a_h,  R2 = V^2 / a_z
    ArduCopter: V = WP_SPD [m/s] (4.7) or WPNAV_SPEED [cm/s],
                a_h = WP_ACC [m/s^2] (4.7) or WPNAV_ACCEL [cm/s^2],
                a_z = WP_ACC_Z [m/s^2] or WPNAV_ACCEL_Z [cm/s^2].
    PX4:        V = MPC_XY_CRUISE [m/s], a_h = MPC_ACC_HOR [m/s^2],
                a_z = min(MPC_ACC_UP_MAX, MPC_ACC_DOWN_MAX) [m/s^2].
    R2 uses the horizontal cruise speed: it is the radius of the pull-up
    from level flight at cruise into a climb, the manoeuvre of Sec. 2.2.
    When no vertical acceleration parameter exists, a_z = a_h (recorded in
    `sources`).

A `LimitsConfig` can fix R1, R2 or the speed, or name other parameters
(with a scale to metres / m/s). A value that cannot be derived raises
`LimitsError` naming the missing parameter; nothing is silently zero.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum

from companion.errors import InputError

G_MS2 = 9.80665


class LimitsError(InputError):
    """A limit that cannot be derived; the message names the parameter and the rule."""


class VehicleKind(Enum):
    """Autopilot and airframe, as the MAVLink layer detects them from HEARTBEAT."""

    ARDUPLANE = "arduplane"
    ARDUCOPTER = "arducopter"
    PX4_FIXED_WING = "px4_fixed_wing"
    PX4_MULTICOPTER = "px4_multicopter"

    @property
    def is_fixed_wing(self) -> bool:
        return self in (VehicleKind.ARDUPLANE, VehicleKind.PX4_FIXED_WING)


@dataclass(frozen=True)
class LimitsConfig:
    """Overrides: fixed values win over named parameters, which win over the defaults.

    `*_param` names a parameter whose value times `*_scale` is the quantity
    in metres (R1, R2) or m/s (speed); e.g. r1_param="WP_LOITER_RAD".
    `clearance_m` is the smallest clearance (FENCE_MARGIN wins when larger).
    """

    r1_m: float | None = None
    r2_m: float | None = None
    speed_ms: float | None = None
    r1_param: str | None = None
    r1_scale: float = 1.0
    r2_param: str | None = None
    r2_scale: float = 1.0
    speed_param: str | None = None
    speed_scale: float = 1.0
    clearance_m: float = 0.0


@dataclass(frozen=True)
class VehicleLimits:
    """Derived limits and, for each, the parameters and formula it came from."""

    kind: VehicleKind
    r1_m: float
    r2_m: float
    speed_ms: float
    clearance_m: float
    max_pitch_deg: float | None
    sources: tuple[str, ...]
    bank_turn_m: float | None = (
        None  # fixed wing: V^2 / (g tan phi), the tightest turn (R1 before the loiter bound)
    )

    @property
    def tightest_turn_m(self) -> float:
        """The radius the vehicle turns at when it turns as hard as it may (R1 when not known)."""
        return self.bank_turn_m if self.bank_turn_m is not None else self.r1_m

    def describe(self) -> str:
        """One line for logs and STATUSTEXT."""
        return (
            f"R1 {self.r1_m:.1f} m, R2 {self.r2_m:.1f} m, speed {self.speed_ms:.1f} m/s, "
            f"clearance {self.clearance_m:.1f} m ({self.kind.value})"
        )


class _Params:
    """Parameter look-up that records what it read."""

    def __init__(self, params: Mapping[str, float]) -> None:
        self.params = params
        self.used: list[str] = []

    def first(self, *names_scales: tuple[str, float, str]) -> tuple[float, str] | None:
        """The first present parameter of (name, scale to SI, unit) choices: (SI value, name)."""
        for name, scale, unit in names_scales:
            if name in self.params:
                raw = float(self.params[name])
                if not math.isfinite(raw):
                    raise LimitsError(f"parameter {name} is {raw}, not a number")
                self.used.append(f"{name}={raw:g} {unit}")
                return raw * scale, name
        return None

    def need(self, what: str, *names_scales: tuple[str, float, str]) -> tuple[float, str]:
        got = self.first(*names_scales)
        if got is None:
            names = " or ".join(n for n, _, _ in names_scales)
            raise LimitsError(f"{what}: parameter {names} is missing")
        return got


def _positive(value: float, name: str, what: str) -> float:
    if not value > 0:
        raise LimitsError(f"{what}: parameter {name} = {value:g} must be positive")
    return value


def derive_limits(
    kind: VehicleKind, params: Mapping[str, float], config: LimitsConfig | None = None
) -> VehicleLimits:
    """R1, R2, speed and clearance for `kind` from its parameters (see the module docstring)."""
    cfg = config or LimitsConfig()
    p = _Params(params)
    notes: list[str] = []

    # Speed.
    if cfg.speed_ms is not None:
        speed = _positive(cfg.speed_ms, "speed_ms (config)", "speed")
        notes.append(f"speed {speed:g} m/s fixed by config")
    elif cfg.speed_param is not None:
        v, name = p.need("speed", (cfg.speed_param, cfg.speed_scale, "(config)"))
        speed = _positive(v, name, "speed")
    else:
        speed = _positive(*_speed(kind, p), "speed")

    r1 = r2 = None
    if cfg.r1_m is not None:
        r1 = _nonnegative(cfg.r1_m, "r1_m (config)")
        notes.append(f"R1 {r1:g} m fixed by config")
    elif cfg.r1_param is not None:
        v, name = p.need("R1", (cfg.r1_param, cfg.r1_scale, "(config)"))
        r1 = _nonnegative(v, name)
    if cfg.r2_m is not None:
        r2 = _nonnegative(cfg.r2_m, "r2_m (config)")
        notes.append(f"R2 {r2:g} m fixed by config")
    elif cfg.r2_param is not None:
        v, name = p.need("R2", (cfg.r2_param, cfg.r2_scale, "(config)"))
        r2 = _nonnegative(v, name)

    max_pitch = None
    bank_turn = None
    if kind.is_fixed_wing:
        if r1 is None:
            r1, bank_turn = _plane_r1(kind, p, speed, notes)
        if r2 is None:
            name = "TECS_VERT_ACC" if kind is VehicleKind.ARDUPLANE else "FW_T_VERT_ACC"
            a_v, _ = p.need("R2", (name, 1.0, "m/s^2"))
            r2 = speed**2 / _positive(a_v, name, "R2")
            notes.append(f"R2 = V^2 / {name} = {r2:.1f} m")
        pitch = (
            p.first(("PTCH_LIM_MAX_DEG", 1.0, "deg"), ("LIM_PITCH_MAX", 0.01, "cdeg"))
            if kind is VehicleKind.ARDUPLANE
            else p.first(("FW_P_LIM_MAX", 1.0, "deg"))
        )
        max_pitch = pitch[0] if pitch else None
    elif r1 is None or r2 is None:
        a_h, a_h_name = _copter_accel(kind, p)
        if r1 is None:
            r1 = speed**2 / a_h
            notes.append(f"R1 = V^2 / {a_h_name} = {r1:.1f} m")
        if r2 is None:
            got = _copter_accel_z(kind, p)
            if got is None:
                a_z, a_z_name = a_h, a_h_name
                notes.append("no vertical acceleration parameter: a_z = a_h")
            else:
                a_z, a_z_name = got
            r2 = speed**2 / _positive(a_z, a_z_name, "R2")
            notes.append(f"R2 = V^2 / {a_z_name} = {r2:.1f} m")

    clearance = float(cfg.clearance_m)
    margin = p.first(("FENCE_MARGIN", 1.0, "m"))
    if margin is not None and margin[0] > clearance:
        clearance = margin[0]
    return VehicleLimits(
        kind, float(r1), float(r2), float(speed), clearance, max_pitch, tuple(p.used + notes), bank_turn
    )


def _nonnegative(value: float, name: str) -> float:
    if not (math.isfinite(value) and value >= 0):
        raise LimitsError(f"turning radius: {name} = {value:g} must be a non-negative number")
    return float(value)


def _speed(kind: VehicleKind, p: _Params) -> tuple[float, str]:
    if kind is VehicleKind.ARDUPLANE:
        return p.need("speed", ("AIRSPEED_CRUISE", 1.0, "m/s"), ("TRIM_ARSPD_CM", 0.01, "cm/s"))
    if kind is VehicleKind.PX4_FIXED_WING:
        return p.need("speed", ("FW_AIRSPD_TRIM", 1.0, "m/s"))
    if kind is VehicleKind.ARDUCOPTER:
        return p.need("speed", ("WP_SPD", 1.0, "m/s"), ("WPNAV_SPEED", 0.01, "cm/s"))
    return p.need("speed", ("MPC_XY_CRUISE", 1.0, "m/s"))


def _plane_r1(kind: VehicleKind, p: _Params, speed: float, notes: list[str]) -> tuple[float, float]:
    """(R1, the bank-limited radius it was raised from)."""
    if kind is VehicleKind.ARDUPLANE:
        phi, name = p.need("R1", ("ROLL_LIMIT_DEG", 1.0, "deg"), ("LIM_ROLL_CD", 0.01, "cdeg"))
        loiter = p.first(("WP_LOITER_RAD", 1.0, "m"))
    else:
        phi, name = p.need("R1", ("FW_R_LIM", 1.0, "deg"))
        loiter = p.first(("NAV_LOITER_RAD", 1.0, "m"))
    if not 0 < phi < 90:
        raise LimitsError(f"R1: parameter {name} = {phi:g} deg must be between 0 and 90")
    bank = r1 = speed**2 / (G_MS2 * math.tan(math.radians(phi)))
    notes.append(f"R1 = V^2 / (g tan {phi:g} deg) = {r1:.1f} m")
    if loiter is not None and abs(loiter[0]) > r1:
        r1 = abs(loiter[0])
        notes.append(f"R1 raised to |{loiter[1]}| = {r1:.1f} m")
    return r1, bank


def _copter_accel(kind: VehicleKind, p: _Params) -> tuple[float, str]:
    if kind is VehicleKind.ARDUCOPTER:
        a, name = p.need("R1", ("WP_ACC", 1.0, "m/s^2"), ("WPNAV_ACCEL", 0.01, "cm/s^2"))
    else:
        a, name = p.need("R1", ("MPC_ACC_HOR", 1.0, "m/s^2"))
    return _positive(a, name, "R1"), name


def _copter_accel_z(kind: VehicleKind, p: _Params) -> tuple[float, str] | None:
    if kind is VehicleKind.ARDUCOPTER:
        return p.first(("WP_ACC_Z", 1.0, "m/s^2"), ("WPNAV_ACCEL_Z", 0.01, "cm/s^2"))
    up = p.first(("MPC_ACC_UP_MAX", 1.0, "m/s^2"))
    down = p.first(("MPC_ACC_DOWN_MAX", 1.0, "m/s^2"))
    got = [g for g in (up, down) if g is not None]
    return min(got) if got else None
