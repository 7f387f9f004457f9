"""Hostile MAVLink fields (issue 14): what the companion reads from the vehicle, fuzzed.

Mission and fence items are built from hostile wire fields (NaN / infinite / float32-extreme params
and altitudes, int32-extreme x/y, out-of-range lat/lon, unknown commands and frames, every
mission_type, any seq), packed and parsed as MAVLink 2 frames the way the link receives them, decoded
by `MissionItem.from_msg`, and put through what the companion applies to a read plan: the item rules
(`validate_items`), the fence (`group_zones`, `fence_to_world`) and the mission planner
(`plan_mission`, which also checks the seq order). Each either accepts or refuses with the project's
own `InputError` naming the item and the rule; no other exception. Derandomized ("ci" profile).
(tests/test_plan_fuzz.py fuzzes the same rules from .plan and .waypoints files.)
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError
from companion.files.plans import load_plan
from companion.geo.fence_items import FenceError, group_zones
from companion.geo.fence_world import fence_to_world
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem
from companion.planning.leg_planner import LegPlanner
from companion.planning.mission import plan_mission
from companion.transfer.validate import FLOAT32_MAX, validate_items
from tests.bad_plans import DEMO

INT32 = (-(2**31), 2**31 - 1)
_f32 = st.one_of(
    st.floats(width=32),
    st.sampled_from([math.nan, math.inf, -math.inf, FLOAT32_MAX, -FLOAT32_MAX, 1e-45, 0.0, -0.0]),
)
_int32 = st.one_of(st.integers(*INT32), st.sampled_from([*INT32, 0, 900_000_000, -1_800_000_001]))
_commands = st.one_of(
    st.sampled_from([16, 17, 19, 21, 22, 177, 5000, 5001, 5002, 5003, 5004, 5100, 0, 65535, 40000]),
    st.integers(0, 65535),
)
_frames = st.one_of(st.sampled_from([0, 2, 3, 5, 6, 10, 11, 255]), st.integers(0, 255))


@st.composite
def wire_fields(draw) -> dict:
    """Every field of a MISSION_ITEM_INT as a hostile vehicle could send it."""
    return {
        "seq": draw(st.integers(0, 65535)),
        "frame": draw(_frames),
        "command": draw(_commands),
        "current": draw(st.integers(0, 255)),
        "autocontinue": draw(st.integers(0, 255)),
        "params": [draw(_f32) for _ in range(4)],
        "x": draw(_int32),
        "y": draw(_int32),
        "z": draw(_f32),
        "mission_type": draw(st.sampled_from([0, 1, 2, 255]) | st.integers(0, 255)),
        "legacy": draw(st.booleans()),  # MISSION_ITEM: x/y are float degrees
        "fx": draw(_f32),
        "fy": draw(_f32),
    }


_MAV = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def received(f: dict) -> MissionItem:
    """The item as the link delivers it: packed into a MAVLink 2 frame, parsed back, decoded."""
    if f["legacy"]:
        msg = mavlink.MAVLink_mission_item_message(
            255, 190, f["seq"], f["frame"], f["command"], f["current"], f["autocontinue"],
            *f["params"], f["fx"], f["fy"], f["z"], f["mission_type"],
        )  # fmt: skip
    else:
        msg = mavlink.MAVLink_mission_item_int_message(
            255, 190, f["seq"], f["frame"], f["command"], f["current"], f["autocontinue"],
            *f["params"], f["x"], f["y"], f["z"], f["mission_type"],
        )  # fmt: skip
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    got = parser.parse_buffer(msg.pack(_MAV))
    assert got and got[0].get_type() == msg.get_type(), got
    return MissionItem.from_msg(got[0])


_KIND = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}


def _refused_well(exc: InputError, where: str) -> None:
    """One line naming the item (`where`) and saying which rule (a number or a word after `: `)."""
    text = str(exc)
    assert "\n" not in text and where in text, text
    assert re.search(r": \S", text.split(where, 1)[1]), text


@settings(max_examples=600)
@given(wire_fields(), st.sampled_from([MISSION, FENCE, RALLY]))
def test_fuzz_one_read_item_meets_the_item_rules_or_is_refused(fields, plan_type):
    item = received(fields)
    try:
        validate_items([item], plan_type)
    except InputError as exc:
        _refused_well(exc, f"{_KIND[plan_type]} item 0 (seq {item.seq})")
        return
    # accepted: what an upload would send fits the wire and means a place on Earth
    item.to_msg(1, 1).pack(mavlink.MAVLink(None))
    assert item.command in mavlink.enums["MAV_CMD"] and item.frame in mavlink.enums["MAV_FRAME"]
    if plan_type != MISSION or item.is_position:
        assert abs(item.lat_deg) <= 90 and abs(item.lon_deg) <= 180 and math.isfinite(item.alt_m)


# ---------------------------------------------------------------- a read fence with hostile items

_PLAN = load_plan(DEMO)
_FENCE = [replace(it, mission_type=FENCE) for it in _PLAN.fence]


def _hostile_fence(draw, base: list[MissionItem]) -> list[MissionItem]:
    items = list(base)
    for _ in range(draw(st.integers(1, 3))):
        k = draw(st.integers(0, len(items) - 1))
        f = draw(wire_fields())
        keep = draw(st.sampled_from(["command", "params", "position", "none"]))
        new = received(f)
        old = items[k]
        if keep == "command":  # a real fence command, hostile values
            new = replace(new, command=old.command)
        elif keep == "params":  # the run's vertex count, hostile position
            new = replace(new, command=old.command, params=old.params)
        elif keep == "position":
            new = replace(new, lat_deg=old.lat_deg, lon_deg=old.lon_deg)
        items[k] = replace(new, seq=old.seq)
    if draw(st.booleans()):
        items = draw(st.permutations(items))  # seq out of order: the read order is the vehicle's
    return items


@settings(max_examples=300)
@given(st.data())
def test_fuzz_read_fence_becomes_zones_or_is_refused_naming_the_item(data):
    items = _hostile_fence(data.draw, _FENCE)
    try:
        validate_items(items, FENCE)
        world = fence_to_world(items, _PLAN.home, {"FENCE_TYPE": 5}, 5.0)
    except InputError as exc:
        assert re.search(
            r"(fence item \d+ \(seq \d+\)|fence item seq -?\d+|seq \d+|inclusion|zones?)", str(exc)
        ), exc
        return
    assert world.zones and all(math.isfinite(c) for z in world.zones for v in z.vertices_m for c in v)


@settings(max_examples=300)
@given(st.data())
def test_fuzz_group_zones_alone_never_raises_another_error(data):
    """`group_zones` is the fence's first reader; it names the seq even without `validate_items` first."""
    items = _hostile_fence(data.draw, _FENCE)
    try:
        group_zones(items)
    except FenceError as exc:
        assert re.match(r"fence item seq -?\d+: \S", str(exc)), exc


# ---------------------------------------------------------------- a read mission with hostile items

_WORLD = fence_to_world(_FENCE, _PLAN.home, {"FENCE_TYPE": 5}, 5.0)
_LEGS = LegPlanner(_WORLD, 30.0, 30.0)


@settings(max_examples=60)
@given(st.data())
def test_fuzz_read_mission_plans_or_is_refused_naming_the_item(data):
    items = list(_PLAN.mission)
    k = data.draw(st.integers(1, len(items) - 1))
    new = received(data.draw(wire_fields()))
    keep_seq = data.draw(st.booleans())
    items[k] = replace(new, seq=items[k].seq) if keep_seq else new
    try:
        validate_items(items, MISSION)
        planned = plan_mission(items, _PLAN.home, _LEGS)
    except InputError as exc:
        assert re.search(r"(item \d+ \(seq \d+\)|item (at index|seq) \d+|leg from seq \d+)", str(exc)), exc
        return
    assert keep_seq or new.seq == k, "a mission numbered out of order was planned"
    for it in planned.items:
        if it.is_position:
            assert math.isfinite(it.lat_deg) and math.isfinite(it.lon_deg) and math.isfinite(it.alt_m)


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"x": INT32[1], "frame": 6}, "latitude/longitude (214.7483647, 8.545594) out of range"),
        ({"y": INT32[0], "frame": 6}, "latitude/longitude (47.397742, -214.7483648) out of range"),
        ({"params": [math.inf, 0, 0, 0]}, "param1 inf is infinite"),
        ({"z": math.nan}, "altitude nan is NaN"),
        ({"command": 40000}, "command 40000 is not a MAV_CMD"),
        ({"frame": 200}, "frame 200 is not a MAV_FRAME"),
        ({"legacy": True, "fx": math.nan, "frame": 3}, "latitude/longitude is NaN or infinite"),
    ],
)
def test_named_refusals_of_read_items(changes, words):
    fields = {
        "seq": 3, "frame": 6, "command": 16, "current": 0, "autocontinue": 1, "params": [0.0] * 4,
        "x": 473_977_420, "y": 85_455_940, "z": 50.0, "mission_type": 0, "legacy": False, "fx": 47.4, "fy": 8.5,
    }  # fmt: skip
    item = received({**fields, **changes})
    with pytest.raises(InputError) as exc:
        validate_items([item], MISSION)
    assert str(exc.value).startswith("mission item 0 (seq 3): ") and words in str(exc.value), exc.value
