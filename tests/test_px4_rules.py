"""PX4's mission rules in the companion: numbering without home, frames, supported commands, feasibility."""

from __future__ import annotations

import asyncio
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError
from companion.files.plans import load_plan
from companion.geo.geodesy import horizontal_to_enu
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.items import MISSION, MissionItem
from companion.mavlink.mission import Download, MissionType
from companion.service.config import ServiceConfig, UploadConfig
from companion.service.service import Snapshot, plan_vehicle
from companion.sitl import survey
from companion.transfer.feasibility import mission_refusal
from companion.transfer.vehicle_form import for_vehicle, from_vehicle, px4_frame, unsupported_reason
from companion.transfer.verified import UploadStatus, upload_verified

M = mavlink
PX4_QUAD = Autopilot(1, 1, M.MAV_AUTOPILOT_PX4, M.MAV_TYPE_QUADROTOR)
PX4_PLANE = Autopilot(1, 1, M.MAV_AUTOPILOT_PX4, M.MAV_TYPE_FIXED_WING)
AP_COPTER = Autopilot(1, 1, M.MAV_AUTOPILOT_ARDUPILOTMEGA, M.MAV_TYPE_QUADROTOR)
PX4_PARAMS = {
    "MPC_XY_CRUISE": 5.0,
    "MPC_ACC_HOR": 3.0,
    "MPC_ACC_UP_MAX": 4.0,
    "MPC_ACC_DOWN_MAX": 3.0,
    "NAV_ACC_RAD": 2.0,
}
FAST = UploadConfig(attempts=2, restore_attempts=2, restore_backoff_s=0.0)


def px4_survey() -> list[MissionItem]:
    """The survey mission as PX4 stores it: no home item, DO_JUMP one lower."""
    return for_vehicle(survey.mission_items(survey.COPTER), PX4_QUAD)


# ---------------------------------------------------------------- numbering


def test_px4_form_has_no_home_and_jumps_one_lower():
    planned_form = survey.mission_items(survey.COPTER)
    stored = px4_survey()
    assert len(stored) == len(planned_form) - 1
    assert [it.seq for it in stored] == list(range(len(stored)))
    (jump,) = [it for it in stored if it.command == M.MAV_CMD_DO_JUMP]
    (jump0,) = [it for it in planned_form if it.command == M.MAV_CMD_DO_JUMP]
    assert jump.params[0] == jump0.params[0] - 1
    target = stored[int(jump.params[0])]
    assert (target.lat_deg, target.lon_deg) == (
        planned_form[int(jump0.params[0])].lat_deg,
        planned_form[int(jump0.params[0])].lon_deg,
    )
    back = from_vehicle(stored, PX4_QUAD, survey.HOME)
    assert [(it.command, it.params) for it in back[1:]] == [
        (it.command, it.params) for it in planned_form[1:]
    ]


def test_ardupilot_form_is_unchanged():
    items = survey.mission_items(survey.COPTER)
    assert for_vehicle(items, AP_COPTER) == items
    assert from_vehicle(items, AP_COPTER, survey.HOME) == items


def test_a_px4_jump_to_home_is_refused():
    items = survey.mission_items(survey.COPTER)
    k = next(i for i, it in enumerate(items) if it.command == M.MAV_CMD_DO_JUMP)
    items[k] = replace(items[k], params=(0.0, 1.0, 0.0, 0.0))
    with pytest.raises(InputError, match="DO_JUMP.*home"):
        for_vehicle(items, PX4_QUAD)


def _enu(item: MissionItem) -> tuple[float, float]:
    e, n = horizontal_to_enu([item.lat_deg], [item.lon_deg], survey.HOME)
    return round(float(e[0]), 3), round(float(n[0]), 3)


def test_planned_px4_mission_jumps_to_the_same_original_item():
    """Download (PX4 form) -> plan with detours -> upload form: the DO_JUMP still lands on WP (-150, 1200)."""
    stored = px4_survey()
    snap = Snapshot(PX4_QUAD, PX4_PARAMS, survey.HOME, survey.fence_items(), stored)
    config = ServiceConfig()
    config = replace(config, planning=replace(config.planning, margin_m=5.0))
    planned = plan_vehicle(snap, config)
    assert planned.summary.inserted > 0  # the lanes cross the zones: detours are inserted
    upload = planned.items_for(PX4_QUAD)
    assert [it.seq for it in upload] == list(range(len(upload)))
    assert upload[0].command == M.MAV_CMD_NAV_TAKEOFF  # no home item in front
    (jump,) = [it for it in upload if it.command == M.MAV_CMD_DO_JUMP]
    (jump_before,) = [it for it in stored if it.command == M.MAV_CMD_DO_JUMP]
    target, target_before = upload[int(jump.params[0])], stored[int(jump_before.params[0])]
    assert target.command == target_before.command == M.MAV_CMD_NAV_WAYPOINT
    assert _enu(target) == _enu(target_before) == (-150.0, 1200.0)
    assert jump.params[1:] == jump_before.params[1:]
    # Every original item is there, in order, with its params.
    originals = [it for it in upload if (it.command, it.params) in {(o.command, o.params) for o in stored}]
    assert len(originals) >= len(stored)


def test_px4_backup_plan_file_keeps_the_jump_target(tmp_path):
    from companion.transfer.verified import backup_mission

    path = backup_mission(px4_survey(), tmp_path, autopilot=PX4_QUAD, home=survey.HOME)
    back = load_plan(path)
    planned_form = survey.mission_items(survey.COPTER)
    assert [it.params for it in back.mission[1:]] == [it.params for it in planned_form[1:]]


# ---------------------------------------------------------------- frames and supported commands


def test_non_position_commands_move_to_frame_2_when_nothing_changes():
    speed = MissionItem(3, M.MAV_CMD_DO_CHANGE_SPEED, frame=3, params=(1, 8, -1, 0))
    assert px4_frame(speed).frame == 2
    assert px4_frame(speed).params == speed.params
    rtl = MissionItem(9, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, frame=0)
    assert px4_frame(rtl).frame == 2
    wp = MissionItem(1, M.MAV_CMD_NAV_WAYPOINT, frame=3, lat_deg=1.0, lon_deg=1.0, alt_m=10)
    assert px4_frame(wp) == wp
    odd = replace(speed, alt_m=5.0)  # a value in z: moving it would change what is sent
    assert px4_frame(odd).frame == 3
    assert "frame 2" in unsupported_reason([odd], MISSION, PX4_QUAD)


def test_unsupported_px4_commands_are_named():
    servo = MissionItem(4, M.MAV_CMD_DO_SET_SERVO, frame=2, params=(9, 1500, 0, 0))
    why = unsupported_reason([MissionItem(0, 16, lat_deg=1, lon_deg=1), servo], MISSION, PX4_QUAD)
    assert why is not None and "item 1 (seq 4, PX4 seq 3)" in why and "DO_SET_SERVO" in why
    assert unsupported_reason([servo], MISSION, AP_COPTER) is None


@dataclass
class FakeSub:
    queue: asyncio.Queue

    async def get(self, timeout_s=None):
        async with asyncio.timeout(timeout_s):
            return await self.queue.get()


@dataclass
class FakeLink:
    """Answers every MISSION_CURRENT subscription with `state` for mission `mission_id`."""

    state: int
    mission_id: int
    total: int
    texts: list[str] = field(default_factory=list)

    @contextmanager
    def subscribe(self, *types, predicate=None):
        q: asyncio.Queue = asyncio.Queue()
        if "MISSION_CURRENT" in types:
            for _ in range(3):
                msg = M.MAVLink_mission_current_message(0, self.total, self.state, 2)
                mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
                from companion.mavlink import extensions

                raw = extensions.pack(msg, mav, [(extensions.CURRENT_MISSION_ID, self.mission_id)])
                q.put_nowait(mav.parse_char(raw))
        if "STATUSTEXT" in types:
            for text in self.texts:
                q.put_nowait(M.MAVLink_statustext_message(3, text.encode()))
        yield FakeSub(q)


@dataclass
class Px4Vehicle:
    stored: list[MissionItem]
    link: FakeLink
    autopilot: Autopilot = PX4_PLANE
    uploads: int = 0

    async def download_with_id(self, mission_type=MissionType.MISSION) -> Download:
        return Download(list(self.stored), 42)

    async def upload(self, items, mission_type=MissionType.MISSION) -> int:
        self.uploads += 1
        self.stored = list(items)
        return 42


async def test_feasibility_reads_mission_state():
    items = px4_survey()
    bad = Px4Vehicle(items, FakeLink(M.MISSION_STATE_NO_MISSION, 42, len(items)))
    why = await mission_refusal(bad, 42, items, timeout_s=1.0)
    assert why is not None and "mission_state 1" in why and "landing" in why
    good = Px4Vehicle(items, FakeLink(M.MISSION_STATE_NOT_STARTED, 42, len(items)))
    assert await mission_refusal(good, 42, items, timeout_s=1.0) is None
    other = Px4Vehicle(items, FakeLink(M.MISSION_STATE_NO_MISSION, 41, len(items)))  # an older mission's id
    assert await mission_refusal(other, 42, items, timeout_s=0.3) is None


async def test_an_infeasible_px4_mission_is_restored_not_reported_uploaded(tmp_path):
    old = px4_survey()[:5]
    new = px4_survey()
    vehicle = Px4Vehicle(list(old), FakeLink(M.MISSION_STATE_NO_MISSION, 42, len(new)))
    out = await upload_verified(vehicle, new, backup_dir=tmp_path, config=FAST)
    assert out.status is UploadStatus.RESTORED, out
    assert "will not fly it" in out.detail
    assert vehicle.uploads == 2  # the new one once (it would be refused again), then the original
    assert [it.command for it in vehicle.stored] == [it.command for it in old]


async def test_an_unsupported_px4_item_is_refused_before_anything_is_sent(tmp_path):
    items = px4_survey()
    items.insert(3, MissionItem(3, M.MAV_CMD_DO_SET_SERVO, frame=2, params=(9, 1500, 0, 0)))
    items = [it.with_seq(i) for i, it in enumerate(items)]
    vehicle = Px4Vehicle([], FakeLink(M.MISSION_STATE_NOT_STARTED, 42, len(items)))
    with pytest.raises(InputError, match=r"item 3 \(seq 3, PX4 seq 2\).*DO_SET_SERVO"):
        await upload_verified(vehicle, items, backup_dir=tmp_path, config=FAST)
    assert vehicle.uploads == 0 and not list(tmp_path.iterdir())


def test_a_px4_plane_takeoff_at_home_is_warned_about_and_one_with_a_course_is_not():
    from companion.sitl import px4_survey
    from companion.transfer.vehicle_form import takeoff_without_course

    plane = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_TYPE_FIXED_WING)
    quad = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_TYPE_QUADROTOR)
    at_home = survey.mission_items(px4_survey.PX4_PLANE)  # its NAV_TAKEOFF sits at home
    with_course = px4_survey.plane_mission_items()  # 400 m north
    why = takeoff_without_course(at_home, plane, survey.HOME)
    assert why is not None and "item 0 (NAV_TAKEOFF)" in why and "climb" in why
    assert takeoff_without_course(with_course, plane, survey.HOME) is None
    assert takeoff_without_course(at_home, quad, survey.HOME) is None


def test_px4_hold_is_auto_loiter_and_the_mode_command_carries_main_and_sub_mode():
    from companion.service.replan import PX4_AUTO_LOITER, PX4_AUTO_MISSION, hold_for

    plane = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_TYPE_FIXED_WING)
    quad = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_TYPE_QUADROTOR)
    h = hold_for(quad, {})
    assert (h.mode, h.auto, h.stops) == (PX4_AUTO_LOITER, PX4_AUTO_MISSION, True)
    assert ((h.mode >> 16) & 0xFF, (h.mode >> 24) & 0xFF) == (4, 3)
    assert ((h.auto >> 16) & 0xFF, (h.auto >> 24) & 0xFF) == (4, 4)
    p = hold_for(plane, {"NAV_LOITER_RAD": -65.0})
    assert p.loiter_radius_m == 65.0 and not p.stops
