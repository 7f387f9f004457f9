"""Mission planning: insertion, order of other items, DO_JUMP renumbering, frames, 0,0 items, failures."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.files.plans import with_home
from companion.geo.geodesy import GeoPoint, enu_to_horizontal, horizontal_to_enu
from companion.mavlink.items import MissionItem
from companion.planning.mission import LegFailure, MissionPlanError, plan_mission

HOME = GeoPoint(-35.3632621, 149.1652374, 584.0)
REL, AMSL, MISSION_FRAME = 3, 0, 2


def wp(x, y, z, cmd=16, frame=REL, params=(0.0, 0.0, 0.0, 0.0)):
    lat, lon = enu_to_horizontal(x, y, HOME)
    return MissionItem(0, cmd, frame, params, float(lat), float(lon), z)


def do(cmd, *params):
    p = tuple(float(v) for v in params) + (0.0,) * (4 - len(params))
    return MissionItem(0, cmd, MISSION_FRAME, p)


def detour_over_x200(start, goal):
    """A fake planner: legs crossing x = 200 at low y go round through (200, 80)."""
    if min(start[0], goal[0]) < 200 < max(start[0], goal[0]) and max(abs(start[1]), abs(goal[1])) < 50:
        return [(200.0, 80.0, (start[2] + goal[2]) / 2)]
    return []


def test_waypoints_are_inserted_before_the_leg_end_after_do_items():
    items = with_home(
        HOME,
        [
            MissionItem(0, 22, REL, (15.0, 0, 0, 0), 0.0, 0.0, 30.0),  # takeoff here
            wp(100, 0, 30),
            do(178, 0, 12, -1),  # DO_CHANGE_SPEED
            do(206, 25, 0, 1),  # DO_SET_CAM_TRIGG_DIST
            wp(300, 0, 40, params=(5.0, 2.0, 0.0, 0.0)),
            do(20),  # RTL (not a position item)
        ],
    )
    result = plan_mission(items, HOME, detour_over_x200)
    cmds = [i.command for i in result.items]
    assert cmds == [16, 22, 16, 178, 206, 16, 16, 16, 20]  # the way home after the RTL goes round too
    assert [i.seq for i in result.items] == list(range(9))
    new = result.items[5]
    x, y = horizontal_to_enu(new.lat_deg, new.lon_deg, HOME)
    assert (float(x), float(y), new.alt_m) == pytest.approx((200.0, 80.0, 35.0), abs=1e-4)
    assert new.frame == REL and new.params == (0.0, 0.0, 0.0, 0.0)
    assert result.items[6].params == (5.0, 2.0, 0.0, 0.0)  # original params kept
    assert result.items[3].params == (0.0, 12.0, -1.0, 0.0)
    assert result.inserted_count == 2 and result.leg_count == 4
    assert result.seq_map == {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 6, 6: 8}
    assert [(leg.from_seq, leg.to_seq, leg.inserted, leg.planned) for leg in result.legs] == [
        (0, 1, 0, False),
        (1, 2, 0, True),
        (2, 5, 1, True),
        (5, 6, 1, True),  # from the last position to home, after the RTL at seq 6
    ]
    assert result.legs[2].length_m == pytest.approx(2 * math.hypot(100, 80) + 0, abs=0.5)


def test_takeoff_at_zero_zero_is_here_and_its_leg_is_not_planned():
    calls = []

    def record(start, goal):
        calls.append((tuple(start), tuple(goal)))
        return []

    items = with_home(
        HOME,
        [
            MissionItem(0, 22, REL, (15.0, 0, 0, 0), 0.0, 0.0, 30.0),
            wp(100, 50, 60),
            MissionItem(0, 21, REL, (0, 0, 0, 0), 0.0, 0.0, 0.0),
        ],
    )  # LAND here
    result = plan_mission(items, HOME, record)
    assert calls[0][0] == pytest.approx((0.0, 0.0, 30.0))  # leg from the takeoff, at home x, y, takeoff alt
    assert calls[0][1] == pytest.approx((100.0, 50.0, 60.0), abs=1e-6)
    assert calls[1][1] == pytest.approx((100.0, 50.0, 0.0), abs=1e-6)  # LAND at 0,0: previous end's x, y
    assert len(calls) == 2  # the takeoff leg itself was not sent to the planner
    assert result.legs[0].planned is False


def test_a_takeoff_holding_a_position_climbs_where_the_vehicle_stands_and_the_next_leg_starts_there():
    """ArduPilot climbs where it stands whatever position NAV_TAKEOFF holds: the leg after it starts at
    home, so a zone between home and the next waypoint is planned round (the takeoff's own position
    would have hidden it)."""
    calls = []

    def record(start, goal):
        calls.append((tuple(start), tuple(goal)))
        return []

    items = with_home(HOME, [wp(300, 0, 30, cmd=22), wp(300, 600, 30)])
    plan_mission(items, HOME, record)
    assert calls[0][0] == pytest.approx((0.0, 0.0, 30.0), abs=1e-6)  # from home, not from (300, 0)
    assert calls[0][1] == pytest.approx((300.0, 600.0, 30.0), abs=1e-6)


def test_amsl_frame_gets_home_altitude_back():
    items = with_home(HOME, [wp(0, 0, HOME.alt_m + 20, frame=AMSL), wp(400, 0, HOME.alt_m + 40, frame=AMSL)])
    result = plan_mission(items, HOME, detour_over_x200)
    new = result.items[2]
    assert new.frame == AMSL and new.alt_m == pytest.approx(HOME.alt_m + 30.0)


def test_do_jump_targets_follow_their_item():
    items = with_home(
        HOME,
        [
            wp(0, 10, 30),  # seq 1
            wp(100, 0, 30),  # seq 2
            do(206, 25, 0, 1),  # seq 3
            wp(300, 0, 30),  # seq 4: one waypoint inserted before it
            wp(600, 0, 30),  # seq 5: one more (no: x=200 is not crossed) -> none
            do(177, 3, 2),  # seq 6: DO_JUMP to seq 3
            do(177, 4, 1),  # seq 7: DO_JUMP to seq 4 (a leg end with an inserted waypoint before it)
            wp(600, 300, 30),
        ],
    )
    result = plan_mission(items, HOME, detour_over_x200)
    by_seq = {i.seq: i for i in result.items}
    jumps = [i for i in result.items if i.command == 177]
    assert [j.params[:2] for j in jumps] == [(result.seq_map[3], 2.0), (result.seq_map[4], 1.0)]
    assert by_seq[int(jumps[0].params[0])].command == 206
    assert by_seq[int(jumps[1].params[0])].same_as(replace(items[4], seq=result.seq_map[4]))
    assert result.seq_map[4] == 5  # shifted by the inserted waypoint
    assert [(j.from_seq, j.to_seq) for j in result.jump_legs] == [(5, 4), (5, 4)]


def test_blocked_jump_flight_fails_the_plan():
    items = with_home(HOME, [wp(100, 0, 30), wp(300, 0, 30), do(177, 1, 1)])
    with pytest.raises(MissionPlanError, match=r"jump \(DO_JUMP seq 3\) from seq 2 to seq 1"):
        plan_mission(items, HOME, detour_over_x200)


def test_failed_leg_names_the_leg_and_the_reason():
    items = with_home(HOME, [wp(100, 0, 30), do(178, 0, 10), wp(300, 0, 30)])

    def fail(start, goal):
        return LegFailure("goal unreachable") if goal[0] > 200 else []

    with pytest.raises(MissionPlanError, match=r"leg from seq 1 to seq 3: goal unreachable"):
        plan_mission(items, HOME, fail)

    def boom(start, goal):
        raise RuntimeError("start inside obstacle 4")

    with pytest.raises(MissionPlanError, match=r"leg from seq 0 to seq 1: start inside obstacle 4"):
        plan_mission(items, HOME, boom)


@pytest.mark.parametrize(
    "items,match",
    [
        ([], "empty"),
        (with_home(HOME, [do(178, 0, 10), do(20)]), "no position items"),
        (with_home(HOME, [wp(10, 0, 30, frame=10)]), r"item seq 1: frame 10"),
        (with_home(HOME, [wp(10, 0, 30), do(177, 40, 1)]), r"item seq 2: DO_JUMP target 40"),
        ([MissionItem(1, 16)], r"index 0: seq is 1"),
    ],
)
def test_unplannable_missions_are_refused(items, match):
    with pytest.raises(MissionPlanError, match=match):
        plan_mission(items, HOME, lambda s, g: [])


def test_planner_returning_the_whole_path_or_2d_points_is_accepted():
    items = with_home(HOME, [wp(0, 0, 10), wp(400, 0, 50)])

    def full(start, goal):
        if goal[0] < 100:  # the climb from home is clear
            return [tuple(start), tuple(goal)]
        return [tuple(start), (100.0, 80.0), (300.0, 80.0), tuple(goal)]

    result = plan_mission(items, HOME, full)
    assert result.inserted_count == 2
    z = [i.alt_m for i in result.items[2:4]]
    # 2D points get the altitude by distance flown: 10 + 40 * d / total.
    total = 2 * math.hypot(100, 80) + 200
    assert z == pytest.approx(
        [10 + 40 * math.hypot(100, 80) / total, 10 + 40 * (math.hypot(100, 80) + 200) / total]
    )


# ---------------------------------------------------------------- property: nothing but waypoints is added


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.tuples(st.just("wp"), st.floats(-1000, 1000), st.floats(-1000, 1000)),
            st.tuples(st.just("do"), st.sampled_from([178, 206, 183, 112]), st.just(0.0)),
            st.tuples(st.just("jump"), st.integers(1, 30), st.just(0.0)),
        ),
        min_size=1,
        max_size=25,
    ),
    st.integers(0, 3),
)
def test_original_items_survive_in_order(spec, detour_points):
    body = []
    for kind, a, b in spec:
        if kind == "wp":
            body.append(wp(a, b, 50.0))
        elif kind == "do":
            body.append(do(a, 1.5, 2.5))
        else:
            body.append(do(177, min(a, len(spec)), 1))
    items = with_home(HOME, body)
    if not any(i.is_position for i in items[1:]):
        return

    def planner(start, goal):
        mid = (np.asarray(start) + np.asarray(goal)) / 2
        return [tuple(mid + [0.0, 10.0 * k, 0.0]) for k in range(detour_points)]

    try:
        result = plan_mission(items, HOME, planner)
    except MissionPlanError as exc:
        assert "jump" in str(exc)  # only a jump whose flight the fake planner "blocks" may fail
        return
    kept = [i for i in result.items if i.seq in set(result.seq_map.values())]
    assert len(kept) == len(items)
    for old, new in zip(items, kept):
        assert new.seq == result.seq_map[old.seq]
        if old.command == 177:
            assert new.params[0] == result.seq_map[int(old.params[0])] and new.params[1:] == old.params[1:]
        else:
            assert (new.command, new.params, new.lat_deg, new.lon_deg, new.alt_m) == (
                old.command,
                old.params,
                old.lat_deg,
                old.lon_deg,
                old.alt_m,
            )
    added = [i for i in result.items if i.seq not in set(result.seq_map.values())]
    assert all(i.command == 16 for i in added)
    assert len(added) == result.inserted_count
    assert [i.seq for i in result.items] == list(range(len(result.items)))
