"""The in-flight decision (companion.service.inflight) on flight states built from HEARTBEAT fields."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.fence_world import fence_to_world
from companion.geo.geodesy import GeoPoint, enu_to_geodetic
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.items import MissionItem
from companion.mavlink.telemetry import Position
from companion.service import inflight, report
from companion.service.config import ConfigError, config_from_dict
from companion.service.flight_state import Landed, from_messages, mode_name

HOME = GeoPoint(-35.363262, 149.165237, 584.0)
COPTER = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mavlink.MAV_TYPE_QUADROTOR)
PLANE = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mavlink.MAV_TYPE_FIXED_WING)
PX4 = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_TYPE_QUADROTOR)
CUSTOM = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def hb(base: int, custom: int):
    return SimpleNamespace(base_mode=base, custom_mode=custom)


def at(e: float, n: float) -> Position:
    lat, lon, alt = enu_to_geodetic(e, n, 50.0, HOME)
    return Position(float(lat), float(lon), float(alt), 50.0, 0, 0, 0, None, 0)


def world(margin: float = 5.0):
    lat, lon, _ = enu_to_geodetic(200.0, 0.0, 0.0, HOME)
    circle = MissionItem(0, 5004, frame=0, params=(40.0, 0, 0, 0), lat_deg=float(lat), lon_deg=float(lon))
    return fence_to_world([circle], HOME, {"FENCE_TYPE": 5}, margin)


def test_modes_and_armed_state_from_heartbeat():
    s = from_messages(COPTER, hb(CUSTOM | ARMED, 3))
    assert (s.armed, s.mode, s.auto, s.landed, s.airborne) == (True, "AUTO", True, None, True)
    assert from_messages(PLANE, hb(CUSTOM | ARMED, 10)).auto
    assert from_messages(PLANE, hb(CUSTOM, 3)).mode == "TRAINING"
    assert mode_name(COPTER, CUSTOM, 4) == "GUIDED"
    px4_mission = (4 << 16) | (4 << 24)
    assert from_messages(PX4, hb(CUSTOM | ARMED, px4_mission)).mode == "AUTO.MISSION"
    assert from_messages(PX4, hb(CUSTOM | ARMED, px4_mission)).auto
    on_ground = from_messages(COPTER, hb(CUSTOM | ARMED, 3), SimpleNamespace(landed_state=1))
    assert on_ground.landed is Landed.ON_GROUND and not on_ground.airborne
    assert not from_messages(COPTER, hb(CUSTOM, 3)).airborne


@pytest.mark.parametrize(
    ("policy", "base", "landed", "verdict"),
    [
        ("defer", CUSTOM | ARMED, None, inflight.Verdict.DEFER),
        ("defer", CUSTOM | ARMED, 2, inflight.Verdict.DEFER),
        ("defer", CUSTOM | ARMED, 1, inflight.Verdict.UPLOAD),  # armed on the ground
        ("defer", CUSTOM, None, inflight.Verdict.UPLOAD),
        ("refuse", CUSTOM | ARMED, 1, inflight.Verdict.REFUSE),
        ("refuse", CUSTOM, None, inflight.Verdict.UPLOAD),
    ],
)
def test_policy(policy, base, landed, verdict):
    ext = None if landed is None else SimpleNamespace(landed_state=landed)
    state = from_messages(COPTER, hb(base, 3), ext, None, at(-300.0, 0.0))
    d = inflight.decide(state, policy, world(), HOME, "new fence")
    assert d.verdict is verdict
    if verdict is inflight.Verdict.DEFER:
        assert d.report is not None and d.report.severity == report.WARNING
        assert d.report.text == "geoplan: fence changed in flight: replan deferred until landed/disarmed"
    if verdict is inflight.Verdict.REFUSE:
        assert d.report is not None and "while armed" in d.report.text


@pytest.mark.parametrize("policy", ["defer", "refuse"])
@pytest.mark.parametrize("where", [(200.0, 0.0), (200.0, 43.0)], ids=["inside", "in_margin"])
def test_armed_inside_a_zone_or_its_margin_is_critical(policy, where):
    state = from_messages(COPTER, hb(CUSTOM | ARMED, 3), None, None, at(*where))
    d = inflight.decide(state, policy, world(), HOME, "new fence")
    assert d.verdict is not inflight.Verdict.UPLOAD
    assert d.report is not None and d.report.severity == report.CRITICAL
    assert "circle" in d.report.text.lower() and "no plan uploaded" in d.report.text


def test_config_policy():
    assert config_from_dict({}).inflight.policy == "replan"  # a zone ahead is avoided by default
    assert config_from_dict({"inflight": {"policy": "refuse"}}).inflight.policy == "refuse"
    with pytest.raises(ConfigError, match="inflight.policy"):
        config_from_dict({"inflight": {"policy": "fly-on"}})


def test_replan_continuation_and_the_vehicle_waypoint():
    from companion.service.replan import continuation, with_vehicle_waypoint

    src = [
        MissionItem(0, 16, 0, lat_deg=HOME.lat_deg, lon_deg=HOME.lon_deg),
        MissionItem(1, 22, 3, alt_m=50),
        MissionItem(2, 16, 3, lat_deg=-35.36, lon_deg=149.17, alt_m=50),
        MissionItem(3, 16, 3, lat_deg=-35.35, lon_deg=149.17, alt_m=50),
        MissionItem(4, 177, 2, params=(3.0, 2.0, 0, 0)),  # DO_JUMP to 3
    ]
    seq_map = {0: 0, 1: 1, 2: 4, 3: 7, 4: 8}  # waypoints inserted before 2 and 3
    assert continuation(src, seq_map, 3) == 2  # an inserted waypoint before item 2
    assert continuation(src, seq_map, 5) == 3
    assert continuation(src, seq_map, 9) is None
    out = with_vehicle_waypoint(src, 3, -35.355, 149.17, 48.0)
    assert [it.seq for it in out] == list(range(6))
    assert out[3].command == 16 and out[3].alt_m == 48.0 and out[4].lat_deg == src[3].lat_deg
    assert out[5].params[0] == 4.0  # the DO_JUMP follows its target
