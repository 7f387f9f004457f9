"""Limits from real-looking parameter sets, with R1/R2 computed by hand in the comments."""

import math

import pytest

from companion.planning.limits import G_MS2, LimitsConfig, LimitsError, VehicleKind, derive_limits

ARDUPLANE = {  # ArduPlane 4.5+ names, SITL-like values
    "AIRSPEED_CRUISE": 22.0,
    "ROLL_LIMIT_DEG": 45.0,
    "WP_LOITER_RAD": 60.0,
    "TECS_VERT_ACC": 7.0,
    "PTCH_LIM_MAX_DEG": 20.0,
    "FENCE_MARGIN": 3.0,
    "WP_RADIUS": 90.0,
}
ARDUPLANE_OLD = {
    "TRIM_ARSPD_CM": 2000,
    "LIM_ROLL_CD": 4500,
    "WP_LOITER_RAD": -30.0,
    "TECS_VERT_ACC": 7.0,
    "LIM_PITCH_MAX": 2000,
}
ARDUCOPTER = {
    "WPNAV_SPEED": 1000,
    "WPNAV_ACCEL": 250,
    "WPNAV_ACCEL_Z": 100,
    "WPNAV_SPEED_UP": 250,
    "FENCE_MARGIN": 2,
}
PX4_FW = {
    "FW_AIRSPD_TRIM": 15.0,
    "FW_R_LIM": 50.0,
    "FW_T_VERT_ACC": 7.0,
    "FW_P_LIM_MAX": 30.0,
    "NAV_LOITER_RAD": 80.0,
}
PX4_MC = {"MPC_XY_CRUISE": 5.0, "MPC_ACC_HOR": 3.0, "MPC_ACC_UP_MAX": 4.0, "MPC_ACC_DOWN_MAX": 3.0}


def test_arduplane_bank_limited_turn_raised_to_loiter_radius():
    lim = derive_limits(VehicleKind.ARDUPLANE, {**ARDUPLANE, "WP_LOITER_RAD": 40.0})
    # 22^2 / (9.80665 * tan 45) = 484 / 9.80665 = 49.354 m > 40 m loiter radius.
    assert lim.r1_m == pytest.approx(49.354, abs=1e-3)
    # R2 = 22^2 / 7 = 69.143 m
    assert lim.r2_m == pytest.approx(69.143, abs=1e-3)
    assert lim.speed_ms == 22.0 and lim.max_pitch_deg == 20.0 and lim.clearance_m == 3.0
    lim = derive_limits(VehicleKind.ARDUPLANE, ARDUPLANE)
    assert lim.r1_m == 60.0  # the loiter radius is the larger
    assert any("WP_LOITER_RAD" in s for s in lim.sources) and any(
        "ROLL_LIMIT_DEG=45" in s for s in lim.sources
    )


def test_arduplane_old_names_in_centi_units():
    lim = derive_limits(VehicleKind.ARDUPLANE, ARDUPLANE_OLD)
    # 20 m/s, 45 deg: 400 / 9.80665 = 40.789 m; |WP_LOITER_RAD| = 30 m is smaller.
    assert lim.r1_m == pytest.approx(40.789, abs=1e-3)
    assert lim.speed_ms == pytest.approx(20.0)
    assert lim.r2_m == pytest.approx(400 / 7.0)
    assert lim.max_pitch_deg == pytest.approx(20.0)
    assert "TRIM_ARSPD_CM=2000 cm/s" in lim.sources


def test_new_plane_names_win_over_old_ones():
    lim = derive_limits(
        VehicleKind.ARDUPLANE, {**ARDUPLANE_OLD, "AIRSPEED_CRUISE": 25.0, "ROLL_LIMIT_DEG": 60.0}
    )
    assert lim.r1_m == pytest.approx(625 / (G_MS2 * math.tan(math.radians(60))))


def test_arducopter_wpnav_cm_units():
    lim = derive_limits(VehicleKind.ARDUCOPTER, ARDUCOPTER)
    # 10 m/s, 2.5 m/s^2: R1 = 100 / 2.5 = 40 m; a_z = 1 m/s^2: R2 = 100 m.
    assert (lim.r1_m, lim.r2_m, lim.speed_ms, lim.clearance_m) == pytest.approx((40.0, 100.0, 10.0, 2.0))
    assert lim.max_pitch_deg is None


def test_arducopter_47_names_in_metres():
    lim = derive_limits(VehicleKind.ARDUCOPTER, {**ARDUCOPTER, "WP_SPD": 8.0, "WP_ACC": 2.0})
    assert lim.r1_m == pytest.approx(32.0) and lim.speed_ms == 8.0  # 64 / 2
    assert lim.r2_m == pytest.approx(64.0)  # WPNAV_ACCEL_Z still 1 m/s^2


def test_copter_without_vertical_accel_uses_horizontal_and_says_so():
    lim = derive_limits(VehicleKind.ARDUCOPTER, {"WP_SPD": 6.0, "WP_ACC": 3.0})
    assert lim.r2_m == pytest.approx(12.0)
    assert any("a_z = a_h" in s for s in lim.sources)


def test_px4_fixed_wing():
    lim = derive_limits(VehicleKind.PX4_FIXED_WING, {**PX4_FW, "NAV_LOITER_RAD": 10.0})
    # 225 / (9.80665 * tan 50) = 225 / 11.6872 = 19.252 m
    assert lim.r1_m == pytest.approx(19.252, abs=1e-3)
    assert lim.r2_m == pytest.approx(225 / 7)
    assert lim.max_pitch_deg == 30.0
    assert derive_limits(VehicleKind.PX4_FIXED_WING, PX4_FW).r1_m == 80.0


def test_px4_multicopter():
    lim = derive_limits(VehicleKind.PX4_MULTICOPTER, PX4_MC)
    assert lim.r1_m == pytest.approx(25 / 3)
    assert lim.r2_m == pytest.approx(25 / 3)  # min(4, 3) m/s^2
    assert "MPC_ACC_HOR=3 m/s^2" in lim.sources


@pytest.mark.parametrize(
    "kind,params,missing",
    [
        (
            VehicleKind.ARDUPLANE,
            {"ROLL_LIMIT_DEG": 45, "TECS_VERT_ACC": 7},
            "AIRSPEED_CRUISE or TRIM_ARSPD_CM",
        ),
        (VehicleKind.ARDUPLANE, {"AIRSPEED_CRUISE": 20, "TECS_VERT_ACC": 7}, "ROLL_LIMIT_DEG or LIM_ROLL_CD"),
        (VehicleKind.ARDUPLANE, {"AIRSPEED_CRUISE": 20, "ROLL_LIMIT_DEG": 45}, "TECS_VERT_ACC"),
        (VehicleKind.ARDUCOPTER, {"WPNAV_SPEED": 500}, "WP_ACC or WPNAV_ACCEL"),
        (VehicleKind.PX4_FIXED_WING, {"FW_AIRSPD_TRIM": 15}, "FW_R_LIM"),
        (VehicleKind.PX4_MULTICOPTER, {"MPC_ACC_HOR": 3}, "MPC_XY_CRUISE"),
    ],
)
def test_missing_parameter_is_named(kind, params, missing):
    with pytest.raises(LimitsError, match=f"parameter {missing} is missing"):
        derive_limits(kind, params)


@pytest.mark.parametrize(
    "params,match",
    [
        ({**ARDUPLANE, "ROLL_LIMIT_DEG": 0.0}, "ROLL_LIMIT_DEG = 0 deg must be between 0 and 90"),
        ({**ARDUPLANE, "ROLL_LIMIT_DEG": 90.0}, "between 0 and 90"),
        ({**ARDUPLANE, "AIRSPEED_CRUISE": 0.0}, "AIRSPEED_CRUISE = 0 must be positive"),
        ({**ARDUPLANE, "TECS_VERT_ACC": -1.0}, "TECS_VERT_ACC = -1 must be positive"),
        ({**ARDUPLANE, "AIRSPEED_CRUISE": math.nan}, "not a number"),
    ],
)
def test_impossible_values_are_refused(params, match):
    with pytest.raises(LimitsError, match=match):
        derive_limits(VehicleKind.ARDUPLANE, params)


def test_config_fixed_values_and_named_parameters():
    cfg = LimitsConfig(r1_m=75.0, r2_param="MY_R2_CM", r2_scale=0.01, clearance_m=10.0)
    lim = derive_limits(VehicleKind.ARDUPLANE, {**ARDUPLANE, "MY_R2_CM": 5000}, cfg)
    assert (lim.r1_m, lim.r2_m, lim.clearance_m) == (75.0, 50.0, 10.0)  # config clearance > FENCE_MARGIN 3
    assert "R1 75 m fixed by config" in lim.sources
    with pytest.raises(LimitsError, match="parameter MY_R2_CM is missing"):
        derive_limits(VehicleKind.ARDUPLANE, ARDUPLANE, cfg)


def test_config_speed_drives_the_radius():
    lim = derive_limits(VehicleKind.ARDUCOPTER, ARDUCOPTER, LimitsConfig(speed_ms=5.0))
    assert lim.r1_m == pytest.approx(10.0)  # 25 / 2.5
    lim = derive_limits(
        VehicleKind.ARDUCOPTER,
        {**ARDUCOPTER, "RTL_SPEED": 300},
        LimitsConfig(speed_param="RTL_SPEED", speed_scale=0.01),
    )
    assert lim.speed_ms == pytest.approx(3.0) and lim.r1_m == pytest.approx(3.6)
    # Copters need no parameters at all when both radii are fixed.
    lim = derive_limits(VehicleKind.PX4_MULTICOPTER, {}, LimitsConfig(r1_m=0.0, r2_m=0.0, speed_ms=4.0))
    assert (lim.r1_m, lim.r2_m) == (0.0, 0.0)


def test_describe_is_one_line():
    text = derive_limits(VehicleKind.ARDUCOPTER, ARDUCOPTER).describe()
    assert "\n" not in text and "R1 40.0 m" in text and "R2 100.0 m" in text
