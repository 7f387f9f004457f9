"""Parameter files as Mission Planner, MAVProxy, ArduPilot and QGroundControl write them; bad lines refused."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from companion.files.param_file import ParamFileError, load_params, parse_params

MISSION_PLANNER = """#NOTE: 04/05/2024 10:12:31 Frame : Quad
ACRO_BAL_PITCH,1
WPNAV_SPEED,1000
WPNAV_ACCEL,250.5
FENCE_MARGIN,3
"""

MAVPROXY = """# MAVProxy param save
WPNAV_SPEED      1000.000000
WPNAV_ACCEL      250.000000  # cm/s/s
FENCE_TYPE       0x07
FRAME_TYPE\t0
"""

ARDUPILOT_DEFAULTS = """# defaults for SITL
SERIAL0_PROTOCOL 2 @READONLY
AIRSPEED_CRUISE 22.00
ROLL_LIMIT_DEG\t65.00

WP_LOITER_RAD   80
"""

QGC = """# Onboard parameters for Vehicle 1
#
# Stack: ArduPilot
# Vehicle: Multi-Rotor
# Version: 4.5.7 Official
#
# Vehicle-Id Component-Id Name Value Type
1\t1\tWPNAV_SPEED\t1000\t9
1\t1\tFENCE_TYPE\t7\t2
1\t154\tWPNAV_SPEED\t5\t9
1\t1\tWPNAV_ACCEL\t250.000000000000000000\t9
2\t1\tWPNAV_SPEED\t333\t9
"""


def test_mission_planner_comma_form():
    got = parse_params(MISSION_PLANNER)
    assert got.form == "name-value" and got.lines == 4
    assert got.params == {
        "ACRO_BAL_PITCH": 1.0,
        "WPNAV_SPEED": 1000.0,
        "WPNAV_ACCEL": 250.5,
        "FENCE_MARGIN": 3.0,
    }


def test_mavproxy_space_form_with_trailing_comments_hex_and_tabs():
    got = parse_params(MAVPROXY)
    assert got.params == {"WPNAV_SPEED": 1000.0, "WPNAV_ACCEL": 250.0, "FENCE_TYPE": 7.0, "FRAME_TYPE": 0.0}


def test_ardupilot_defaults_file_with_readonly_marker():
    got = parse_params(ARDUPILOT_DEFAULTS)
    assert got.params == {
        "SERIAL0_PROTOCOL": 2.0,
        "AIRSPEED_CRUISE": 22.0,
        "ROLL_LIMIT_DEG": 65.0,
        "WP_LOITER_RAD": 80.0,
    }


def test_qgc_params_first_vehicle_and_the_autopilot_component_win():
    got = parse_params(QGC)
    assert got.form == "qgc"
    # component 154's WPNAV_SPEED (a gimbal, say) does not replace the autopilot's; vehicle 2 is not read
    assert got.params == {"WPNAV_SPEED": 1000.0, "FENCE_TYPE": 7.0, "WPNAV_ACCEL": 250.0}


def test_a_name_given_twice_keeps_the_last_value():
    assert parse_params("WP_SPD,5\nWP_SPD,7\n").params == {"WP_SPD": 7.0}


def test_windows_line_endings_and_a_byte_order_mark(tmp_path):
    path = tmp_path / "vehicle.param"
    path.write_bytes(b"\xef\xbb\xbfWPNAV_SPEED,1000\r\nWPNAV_ACCEL,250\r\n")
    assert load_params(path).params == {"WPNAV_SPEED": 1000.0, "WPNAV_ACCEL": 250.0}


@pytest.mark.parametrize(
    "text, match",
    [
        (
            "WPNAV_SPEED,1000\nWPNAV_ACCEL\n",
            r"vehicle.param line 2: expected NAME,VALUE or NAME VALUE, got 1 fields",
        ),
        ("WPNAV_SPEED,1000\n\n# c\nWPNAV_ACCEL,fast\n", r"line 4: value 'fast' is not a number"),
        ("WPNAV_SPEED 1000 2000\n", r"line 1: expected NAME,VALUE or NAME VALUE, got 3 fields"),
        ("WPNAV_SPEED,nan\n", r"line 1: value 'nan' is not finite"),
        ("WPNAV_SPEED,1e999\n", r"line 1: value '1e999' is not finite"),
        ("A_NAME_LONGER_THAN_16,1\n", r"line 1: 'A_NAME_LONGER_THAN_16' is not a parameter name"),
        ("WPNAV-SPEED,1\n", r"line 1: 'WPNAV-SPEED' is not a parameter name"),
        ("@include copter.parm\n", r"line 1: directive '@include' is not read"),
        ("# only comments\n\n", r"vehicle.param: holds no parameter"),
        (
            "1\t1\tWPNAV_SPEED\t1000\t9\n1\t1\tWPNAV_ACCEL\n",
            r"line 2: expected QGroundControl's VEHICLE COMPONENT",
        ),
    ],
)
def test_a_malformed_line_is_refused_naming_the_line(tmp_path, text, match):
    path = tmp_path / "vehicle.param"
    path.write_text(text)
    with pytest.raises(ParamFileError, match=match):
        load_params(path)


def test_not_a_text_file_or_no_file_is_one_line(tmp_path):
    utf16 = tmp_path / "utf16.param"
    utf16.write_bytes("WPNAV_SPEED,1000\n".encode("utf-16"))
    with pytest.raises(ParamFileError, match="utf16.param: not text"):
        load_params(utf16)
    latin = tmp_path / "latin.param"
    latin.write_bytes(b"# caf\xe9\nWP_SPD,5\n")
    with pytest.raises(ParamFileError, match="latin.param: not UTF-8"):
        load_params(latin)
    with pytest.raises(ParamFileError, match="absent.param: cannot read"):
        load_params(tmp_path / "absent.param")


def test_pymavlink_reads_the_name_value_forms_alike(tmp_path):
    """pymavlink's own loader (mavparm, what MAVProxy uses) reads the same values from the same files."""
    from pymavlink.mavparm import MAVParmDict

    for text in (MISSION_PLANNER, MAVPROXY):
        path = tmp_path / "p.parm"
        path.write_text(text)
        theirs = MAVParmDict()
        theirs.load(str(path))
        assert dict(theirs) == load_params(path).params


SITL = Path(
    os.environ.get(
        "GEOPLAN_ARDUPILOT_SITL", Path(__file__).resolve().parents[2] / "shared" / "ardupilot-sitl"
    )
)


@pytest.mark.parametrize("name", ["copter.parm", "plane.parm"])
def test_ardupilot_sitl_defaults_files(name):
    """ArduPilot's own SITL defaults files (Tools/autotest) read as pymavlink reads them."""
    from pymavlink.mavparm import MAVParmDict

    path = SITL / name
    if not path.is_file():
        pytest.skip(f"{path} is absent (set GEOPLAN_ARDUPILOT_SITL to the folder with the .parm files)")
    ours = load_params(path).params
    theirs = MAVParmDict()
    theirs.load(str(path))
    assert ours == dict(theirs) and len(ours) > 50
