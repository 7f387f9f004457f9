"""upload_verified against a fake vehicle that writes in place, as ArduPilot does."""

from __future__ import annotations

from dataclasses import dataclass, field

from companion.files.plans import load_plan
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import Download, MissionError, MissionResult, MissionType
from companion.service.config import UploadConfig
from companion.transfer.verified import UploadStatus, backup_mission, upload_verified

AP = Autopilot(1, 1, 3, 1)  # ArduPilot, fixed wing
FAST = UploadConfig(attempts=2, restore_attempts=3, restore_backoff_s=0.0)


def mission(n: int, alt: float) -> list[MissionItem]:
    home = MissionItem(0, 16, frame=0, lat_deg=-35.36, lon_deg=149.16, alt_m=584.0)
    return [home] + [
        MissionItem(i, 16, lat_deg=-35.36 + 1e-4 * i, lon_deg=149.16, alt_m=alt) for i in range(1, n)
    ]


@dataclass
class InPlaceVehicle:
    """Stores items as they arrive; `fail_after` items into an upload it stops (a lost link)."""

    stored: list[MissionItem]
    autopilot: Autopilot = AP
    fail_uploads: list[int | None] = field(default_factory=list)  # per upload: items written before failing
    uploads: int = 0

    async def download_with_id(self, mission_type=MissionType.MISSION) -> Download:
        return Download(list(self.stored), 7)

    async def upload(self, items, mission_type=MissionType.MISSION) -> int:
        fail = self.fail_uploads[self.uploads] if self.uploads < len(self.fail_uploads) else None
        self.uploads += 1
        del self.stored[len(items) :]
        for k, it in enumerate(items):
            if fail is not None and k >= fail:
                raise MissionError(MissionResult.TIMEOUT, f"stalled after item {k}", mission_type)
            if k < len(self.stored):
                self.stored[k] = it
            else:
                self.stored.append(it)
        return 7


async def test_uploaded_and_verified(tmp_path):
    old, new = mission(5, 50.0), mission(8, 80.0)
    v = InPlaceVehicle(list(old))
    out = await upload_verified(v, new, backup_dir=tmp_path, config=FAST)
    assert out.status is UploadStatus.UPLOADED and out.attempts == 1
    assert [it.alt_m for it in v.stored[1:]] == [80.0] * 7
    backup = load_plan(out.backup_path)
    assert [it.alt_m for it in backup.mission[1:]] == [50.0] * 4


async def test_retry_after_a_broken_upload(tmp_path):
    old, new = mission(5, 50.0), mission(8, 80.0)
    v = InPlaceVehicle(list(old), fail_uploads=[3])
    out = await upload_verified(v, new, backup_dir=tmp_path, config=FAST)
    assert out.status is UploadStatus.UPLOADED and out.attempts == 2


async def test_restores_the_original_when_the_new_one_never_gets_there(tmp_path):
    old, new = mission(5, 50.0), mission(8, 80.0)
    v = InPlaceVehicle(list(old), fail_uploads=[3, 2, 1])  # two failed uploads, one failed restore
    out = await upload_verified(v, new, backup_dir=tmp_path, config=FAST)
    assert out.status is UploadStatus.RESTORED and out.restore_attempts == 2
    assert len(v.stored) == 5 and all(a.same_as(b) for a, b in zip(old[1:], v.stored[1:]))
    assert out.backup_path.exists() and "stalled" in out.detail


async def test_failed_when_nothing_can_be_verified(tmp_path):
    old, new = mission(5, 50.0), mission(8, 80.0)
    v = InPlaceVehicle(list(old), fail_uploads=[3] * 10)
    out = await upload_verified(v, new, backup_dir=tmp_path, config=FAST)
    assert out.status is UploadStatus.FAILED and out.backup_path.exists()


def test_backups_are_pruned_to_keep(tmp_path):
    for _ in range(5):
        backup_mission(mission(3, 10.0), tmp_path, autopilot=AP, keep=3)
    assert len(list(tmp_path.glob("mission-*.plan"))) == 3


async def test_refused_before_any_item_leaves_the_original(tmp_path):
    old, new = mission(5, 50.0), mission(8, 80.0)
    v = InPlaceVehicle(list(old), fail_uploads=[0, 0])  # refused at MISSION_COUNT (NO_SPACE, say)
    out = await upload_verified(v, new, backup_dir=tmp_path, config=FAST)
    assert out.status is UploadStatus.RESTORED and out.restore_attempts == 0
