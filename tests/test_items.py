"""MissionItem wire conversion: the 1e7 scaling round-trips and local frames are not scaled."""

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.items import MissionItem, renumber


def test_global_item_round_trips_through_mission_item_int():
    item = MissionItem(
        seq=3,
        command=mavlink.MAV_CMD_NAV_WAYPOINT,
        params=(5.0, 2.0, 0.0, 90.0),
        lat_deg=-35.3632621,
        lon_deg=149.1652374,
        alt_m=42.5,
    )
    msg = item.to_msg(1, 1)
    assert msg.x == -353632621 and msg.y == 1491652374
    back = MissionItem.from_msg(msg)
    assert back.same_as(item)
    assert back.params == (5.0, 2.0, 0.0, 90.0)


def test_local_frame_is_not_scaled():
    item = MissionItem(
        seq=0,
        command=mavlink.MAV_CMD_NAV_WAYPOINT,
        frame=mavlink.MAV_FRAME_LOCAL_ENU,
        lat_deg=12.0,
        lon_deg=-7.0,
        alt_m=3.0,
    )
    msg = item.to_msg(1, 1)
    assert (msg.x, msg.y) == (12, -7)


def test_position_commands_and_renumber():
    wp = MissionItem(seq=9, command=mavlink.MAV_CMD_NAV_WAYPOINT)
    speed = MissionItem(seq=4, command=mavlink.MAV_CMD_DO_CHANGE_SPEED)
    assert wp.is_position and not speed.is_position
    assert [i.seq for i in renumber([wp, speed])] == [0, 1]
