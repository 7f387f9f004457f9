"""What geoplan writes opens in MAVSDK-Python's QGroundControl importer (an independent reader) with every item.

`MissionRaw.import_qgroundcontrol_mission` needs a connected system (it inserts ArduPilot's home
item when the autopilot is ArduPilot), so MAVSDK is connected to the simulated ArduPilot vehicle.
Each written .plan is imported and compared item by item (command, frame, x/y as MAVLink 1e7
integers, z, params) with what geoplan reads back: a hand-written plan with NaN params, a DO_JUMP, a
fence of every zone kind and rally points, and every file of the real-file corpus that the reader
reads (../shared/realfiles or $GEOPLAN_REALFILES; skipped when absent). MAVSDK does not import a
fence's breach return point, so that item is left out of the fence comparison.
"""

from __future__ import annotations

import asyncio
import math
import os
from pathlib import Path

import numpy as np
import pytest

mavsdk = pytest.importorskip("mavsdk.asyncio")


from companion.errors import InputError  # noqa: E402
from companion.files.plans import Plan, load_plan, save_plan, with_home  # noqa: E402
from companion.geo.geodesy import GeoPoint  # noqa: E402
from companion.mavlink.items import FENCE, RALLY, MissionItem  # noqa: E402
from companion.transfer.validate import validate_fence_upload  # noqa: E402

REALFILES = Path(
    os.environ.get("GEOPLAN_REALFILES") or Path(__file__).resolve().parents[1].parent / "shared" / "realfiles"
)
FENCE_RETURN = 5000


def sample_plan() -> Plan:
    home = GeoPoint(-35.3632621, 149.1652374, 584.09)
    mission = with_home(
        home,
        [
            MissionItem(0, 22, 3, (15.0, 0.0, 0.0, math.nan), -35.3625, 149.1652, 30.0),
            MissionItem(0, 16, 3, (0.0, 2.0, 0.0, math.nan), -35.3612345, 149.1671234, 50.0),
            MissionItem(0, 178, 2, (1.0, 12.0, -1.0, 0.0)),
            MissionItem(0, 16, 0, (0.0, 0.0, 0.0, 0.0), -35.3602345, 149.1681234, 650.5, autocontinue=False),
            MissionItem(0, 177, 2, (2.0, 3.0, 0.0, 0.0)),
            MissionItem(0, 20, 2),
        ],
    )
    square = [(-35.37, 149.16), (-35.37, 149.18), (-35.35, 149.18), (-35.35, 149.16)]
    fence = [
        MissionItem(i, 5001, 0, (4.0, 0, 0, 0), a, b, mission_type=FENCE) for i, (a, b) in enumerate(square)
    ]
    fence += [MissionItem(4 + i, 5002, 0, (3.0, 0, 0, 0), a, b, mission_type=FENCE) for i, (a, b) in enumerate([(-35.361, 149.166), (-35.361, 149.168), (-35.359, 149.167)])]  # fmt: skip
    fence += [
        MissionItem(7, 5004, 0, (45.5, 0, 0, 0), -35.365, 149.17, mission_type=FENCE),
        MissionItem(8, 5003, 0, (900.0, 0, 0, 0), -35.362, 149.166, mission_type=FENCE),
        MissionItem(9, 5000, 3, lat_deg=-35.362, lon_deg=149.165, alt_m=80.0, mission_type=FENCE),
    ]
    rally = [MissionItem(0, 5100, 3, lat_deg=-35.364, lon_deg=149.164, alt_m=70.0, mission_type=RALLY)]
    return Plan(
        home=home, mission=mission, fence=fence, rally=rally, cruise_speed_ms=18.0, hover_speed_ms=6.0
    )


def _f32_equal(a: float, b: float) -> bool:
    a32, b32 = np.float32(a), np.float32(b)
    return bool(a32 == b32 or (np.isnan(a32) and np.isnan(b32)))


def assert_same(ours: list[MissionItem], theirs, name: str) -> None:
    assert len(theirs) == len(ours), name
    for k, (a, b) in enumerate(zip(ours, theirs)):
        msg = a.to_msg(1, 1)
        where = f"{name} item {k}"
        assert (b.command, b.frame) == (msg.command, msg.frame), where
        # x/y within one unit of 1e-7 degrees: MAVSDK rounds a half away from zero, Python to even
        assert abs(b.x - msg.x) <= 1 and abs(b.y - msg.y) <= 1, where
        assert _f32_equal(b.z, msg.z), where
        for p, q in zip(
            (b.param1, b.param2, b.param3, b.param4), (msg.param1, msg.param2, msg.param3, msg.param4)
        ):
            assert _f32_equal(p, q), where


def compare(path: Path, imported) -> None:
    ours = load_plan(path)
    # for an ArduPilot system MAVSDK puts plannedHomePosition in front as seq 0 (as ours); only the position
    # of home is compared: MAVSDK writes its frame as GLOBAL_INT and its params as 0
    items = imported.mission_items
    if ours.mission:
        home = items[0]
        msg = ours.mission[0].to_msg(1, 1)
        assert abs(home.x - msg.x) <= 1 and abs(home.y - msg.y) <= 1, path.name
        assert_same(ours.mission[1:], items[1:], f"{path.name} mission")
    else:
        assert len(items) <= 1, path.name  # MAVSDK adds home even to an empty mission
    assert_same(
        [f for f in ours.fence if f.command != FENCE_RETURN], imported.geofence_items, f"{path.name} fence"
    )
    assert_same(ours.rally, imported.rally_items, f"{path.name} rally")


async def test_a_written_plan_imports_in_mavsdk_item_for_item(mission_raw, tmp_path):
    path = tmp_path / "sample.plan"
    save_plan(sample_plan(), path)
    imported = await asyncio.wait_for(mission_raw.import_qgroundcontrol_mission(str(path)), 10)
    assert len(imported.mission_items) == len(sample_plan().mission)
    compare(path, imported)
    assert imported.mission_items[5].param1 == 2.0  # the DO_JUMP still points at seq 2


async def test_every_real_file_rewritten_as_plan_imports_in_mavsdk(mission_raw, tmp_path):
    if not REALFILES.is_dir():
        pytest.skip(f"the real-file corpus is not at {REALFILES} (set GEOPLAN_REALFILES)")
    written = 0
    for k, src in enumerate(sorted(REALFILES.glob("*/*"))):
        if src.name in ("README.md", "MANIFEST.tsv"):
            continue
        try:
            plan = load_plan(src)
        except InputError:
            continue  # the NEGATIVE files (tests/test_realfiles_read.py checks their refusal)
        out = tmp_path / f"{k}-{src.stem}.plan"
        try:
            save_plan(plan, out)
        except InputError:  # a polygon whose vertex count does not match its run has no .plan form
            with pytest.raises(InputError):
                validate_fence_upload(plan.fence)  # and no upload takes it either
            continue
        imported = await asyncio.wait_for(mission_raw.import_qgroundcontrol_mission(str(out)), 10)
        compare(out, imported)
        written += 1
    assert written >= 50
