"""Vehicle profiles: ArduPilot's parameter names and defaults, and the limits the model flies by."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.sim.kinematics import Limits

F = mavlink.MAV_PARAM_TYPE_REAL32
I8 = mavlink.MAV_PARAM_TYPE_INT8
I16 = mavlink.MAV_PARAM_TYPE_INT16
I32 = mavlink.MAV_PARAM_TYPE_INT32

G = 9.80665

_FENCE = [
    ("FENCE_ENABLE", 0, I8),
    ("FENCE_TYPE", 7, I8),
    ("FENCE_ACTION", 1, I8),
    ("FENCE_ALT_MAX", 120.0, F),
    ("FENCE_ALT_MIN", -10.0, F),
    ("FENCE_MARGIN", 5.0, F),
    ("FENCE_RADIUS", 300.0, F),
]

_COMMON = [
    ("SYSID_THISMAV", 1, I16),
    ("SYSID_MYGCS", 255, I16),
    ("WP_RADIUS", 2, I16),
]


@dataclass(frozen=True)
class Profile:
    """One simulated airframe: its heartbeat type and its parameter table (name, value, type)."""

    name: str
    mav_type: int
    params: tuple[tuple[str, float, int], ...]
    custom_mode_auto: int  # ArduPilot's AUTO mode number for this vehicle
    custom_mode_rtl: int = 6  # ArduPilot's RTL mode number (Copter 6, Plane 11)

    def limits(self, values: dict[str, float]) -> Limits:
        """Speed, turning, acceptance and navigation constants from the current parameter values."""
        if self.mav_type == mavlink.MAV_TYPE_FIXED_WING:
            if "AIRSPEED_CRUISE" in values:
                speed = float(values["AIRSPEED_CRUISE"])
                roll = math.radians(float(values["ROLL_LIMIT_DEG"]))
            else:
                speed = float(values["TRIM_ARSPD_CM"]) / 100.0
                roll = math.radians(float(values["LIM_ROLL_CD"]) / 100.0)
            radius = speed**2 / (G * math.tan(roll))
            if "RTL_ALTITUDE" in values:
                rtl_alt = float(values["RTL_ALTITUDE"])
            else:
                rtl_alt = float(values.get("ALT_HOLD_RTL", -1)) / 100.0
            loiter = abs(float(values.get("WP_LOITER_RAD", 60)))
            return Limits(
                speed,
                radius,
                float(values.get("TECS_CLMB_MAX", 5.0)),
                float(values.get("TECS_SINK_MAX", 5.0)),
                float(values.get("WP_RADIUS", 90)),
                kind="plane",
                l1_period_s=float(values.get("NAVL1_PERIOD", 17.0)),
                l1_damping=float(values.get("NAVL1_DAMPING", 0.75)),
                loiter_radius_m=loiter,
                roll_limit_rad=roll,
                rtl_alt_m=rtl_alt if rtl_alt >= 0 else None,
                rtl_loiter_radius_m=abs(float(values.get("RTL_RADIUS", 0))) or loiter,
            )
        speed = float(values["WPNAV_SPEED"]) / 100.0
        accel = float(values["WPNAV_ACCEL"]) / 100.0
        radius = speed**2 / accel
        return Limits(
            speed,
            radius,
            float(values.get("WPNAV_SPEED_UP", 250)) / 100.0,
            float(values.get("WPNAV_SPEED_DN", 150)) / 100.0,
            float(values["WPNAV_RADIUS"]) / 100.0,
            kind="copter",
            accel_mps2=accel,
            rtl_alt_m=float(values.get("RTL_ALT", 0)) / 100.0 or None,
        )


PLANE = Profile(
    "plane",
    mavlink.MAV_TYPE_FIXED_WING,
    tuple(
        _COMMON[:2]
        + [
            ("ROLL_LIMIT_DEG", 45.0, F),
            ("PTCH_LIM_MAX_DEG", 20.0, F),
            ("PTCH_LIM_MIN_DEG", -25.0, F),
            ("AIRSPEED_CRUISE", 22.0, F),
            ("AIRSPEED_MIN", 12, I16),
            ("AIRSPEED_MAX", 30, I16),
            ("TECS_CLMB_MAX", 5.0, F),
            ("TECS_SINK_MAX", 5.0, F),
            ("TECS_VERT_ACC", 7.0, F),
            ("WP_RADIUS", 90, I16),
            ("WP_LOITER_RAD", 60, I16),
            ("NAVL1_PERIOD", 17.0, F),
            ("NAVL1_DAMPING", 0.75, F),
            ("RTL_ALTITUDE", 100.0, F),
            ("RTL_RADIUS", 0, I16),
            ("RTL_AUTOLAND", 0, I8),
            ("RALLY_INCL_HOME", 0, I8),
        ]
        + _FENCE
    ),
    custom_mode_auto=10,
    custom_mode_rtl=11,
)

PLANE_LEGACY = Profile(  # ArduPlane before 4.5: centidegrees and cm/s
    "plane-legacy",
    mavlink.MAV_TYPE_FIXED_WING,
    tuple(
        _COMMON[:2]
        + [
            ("LIM_ROLL_CD", 4500, I16),
            ("LIM_PITCH_MAX", 2000, I16),
            ("LIM_PITCH_MIN", -2500, I16),
            ("TRIM_ARSPD_CM", 2200, I32),
            ("ARSPD_FBW_MIN", 12, I16),
            ("ARSPD_FBW_MAX", 30, I16),
            ("TECS_CLMB_MAX", 5.0, F),
            ("TECS_SINK_MAX", 5.0, F),
            ("TECS_VERT_ACC", 7.0, F),
            ("WP_RADIUS", 90, I16),
            ("WP_LOITER_RAD", 60, I16),
            ("NAVL1_PERIOD", 17.0, F),
            ("NAVL1_DAMPING", 0.75, F),
            ("ALT_HOLD_RTL", 10000, I32),
            ("RTL_RADIUS", 0, I16),
        ]
        + _FENCE
    ),
    custom_mode_auto=10,
    custom_mode_rtl=11,
)

COPTER = Profile(
    "copter",
    mavlink.MAV_TYPE_QUADROTOR,
    tuple(
        _COMMON[:2]
        + [
            ("WPNAV_SPEED", 1000.0, F),
            ("WPNAV_ACCEL", 250.0, F),
            ("WPNAV_RADIUS", 200.0, F),
            ("WPNAV_SPEED_UP", 250.0, F),
            ("WPNAV_SPEED_DN", 150.0, F),
            ("ANGLE_MAX", 3000, I16),
            ("RTL_ALT", 1500, I32),
            ("RALLY_INCL_HOME", 1, I8),
        ]
        + _FENCE
    ),
    custom_mode_auto=3,
)

PROFILES = {p.name: p for p in (PLANE, PLANE_LEGACY, COPTER)}
