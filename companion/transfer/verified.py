"""The one verified transfer: validate, back up, upload, read back, compare, retry, restore.

ArduPilot writes an uploaded plan in place as the items arrive, and a
MISSION_ACK error does not roll it back: a failed or interrupted upload
leaves a mix of old and new items that nobody planned. So every upload of a
mission, fence or rally, the service's and the integrator's `companion
mission|fence|rally upload` alike, goes through `upload_verified`:

0. check every item (`companion.transfer.validate.validate_items`, and the
   caller's `validate`, e.g. the service's fence rules) before anything is
   read or sent: a broken rule raises `InputError` naming the item;
1. download the vehicle's current plan of that type (unless the caller has
   it) and write it to a timestamped `.plan` in the backup folder, before
   anything is sent;
2. upload the new plan, download it again and compare item by item
   (`companion.transfer.compare.plans_equal`: ArduPilot's home at mission
   seq 0 is not compared);
3. on a transfer error or a difference, try again (`UploadConfig.attempts`);
4. if it still is not there, upload the original and verify it the same way,
   with a growing pause between attempts (`restore_attempts`,
   `restore_backoff_s`) because the usual cause is a link that is down.

The result says which of the three endings happened: `UPLOADED` (the new
plan, verified), `RESTORED` (the original, verified) or `FAILED` (neither
could be verified: the vehicle's mission is unknown; the backup file is the
way back).
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from enum import Enum
from pathlib import Path
from typing import Protocol

from companion.errors import InputError
from companion.files.plans import Plan, save_plan, with_home
from companion.geo.geodesy import GeoPoint
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import Download, MissionError, MissionType
from companion.transfer.compare import plans_equal, read_back_differences
from companion.transfer.feasibility import mission_refusal
from companion.transfer.validate import validate_items
from companion.transfer.vehicle_form import from_vehicle, unsupported_reason

log = logging.getLogger("geoplan.upload")


@dataclass(frozen=True)
class UploadConfig:
    """Upload, read back, compare, retry, restore."""

    attempts: int = 2  # uploads of the planned mission before restoring the original
    restore_attempts: int = 5  # uploads of the original before giving up (the link may be down a while)
    restore_backoff_s: float = 1.0  # wait before the 2nd restore attempt, doubling


class UploadStatus(Enum):
    UPLOADED = "uploaded"  # the new plan is on the vehicle, read back and equal
    RESTORED = "restored"  # the new one could not be verified; the original is back, verified
    FAILED = "failed"  # neither is verified: the vehicle's mission is unknown


@dataclass(frozen=True)
class UploadOutcome:
    status: UploadStatus
    backup_path: Path | None
    attempts: int  # uploads of the new mission
    restore_attempts: int  # uploads of the original
    mission_id: int  # the vehicle's opaque id of what it now holds (0: none given or unknown)
    detail: str  # why the new plan is not there ("" when uploaded)
    stored: tuple[MissionItem, ...] = ()  # what the last read-back returned

    @property
    def ok(self) -> bool:
        return self.status is UploadStatus.UPLOADED


class MissionTransfer(Protocol):
    """What `upload_verified` needs: companion.mavlink.mission.MissionClient has it."""

    autopilot: Autopilot

    async def download_with_id(self, mission_type: MissionType = ...) -> Download: ...

    async def upload(self, items: list[MissionItem], mission_type: MissionType = ...) -> int: ...


# ---------------------------------------------------------------- backup


def backup_plan(
    items: list[MissionItem],
    backup_dir: str | Path,
    mission_type: MissionType = MissionType.MISSION,
    *,
    autopilot: Autopilot | None = None,
    home: GeoPoint | None = None,
    fence: list[MissionItem] | None = None,
    keep: int = 0,
    label: str | None = None,
) -> Path:
    """Write the vehicle's plan of `mission_type` to `backup_dir/label-<UTC time>.plan` (label: the type's name).

    A mission backup also holds the fence, when given. Keeps the `keep`
    newest backups with the label (0: all).
    """
    if mission_type is MissionType.MISSION:
        return backup_mission(
            items,
            backup_dir,
            autopilot=autopilot,
            home=home,
            fence=fence,
            keep=keep,
            label=label or "mission",
        )
    kind = mission_type.name.lower()
    numbered = [it.with_seq(i) for i, it in enumerate(items)]
    plan = Plan(
        home=home,
        mission=numbered if mission_type is MissionType.MISSION else [],
        fence=numbered if mission_type is MissionType.FENCE else [],
        rally=numbered if mission_type is MissionType.RALLY else [],
        firmware_type=autopilot.autopilot if autopilot else Plan.firmware_type,
        vehicle_type=autopilot.vehicle_type if autopilot else Plan.vehicle_type,
    )
    return _write_backup(plan, backup_dir, label or kind, keep)


def backup_mission(
    items: list[MissionItem],
    backup_dir: str | Path,
    *,
    autopilot: Autopilot | None = None,
    home: GeoPoint | None = None,
    fence: list[MissionItem] | None = None,
    keep: int = 0,
    label: str = "mission",
) -> Path:
    """Write the vehicle's mission (and fence, when given) to `backup_dir/label-<UTC time>.plan`.

    ArduPilot's seq 0 is home and is written as the plan's home; for other
    autopilots `home` is put in front. Keeps the `keep` newest backups (0: all).
    """
    ardupilot = autopilot is None or autopilot.flavour is Flavour.ARDUPILOT
    mission = list(items)
    if not ardupilot and home is not None:
        mission = from_vehicle(mission, autopilot, home)  # home in front, DO_JUMP targets counting it
    elif not mission and home is not None:
        mission = with_home(home, [])
    plan_home = (
        home
        if home is not None
        else (GeoPoint(mission[0].lat_deg, mission[0].lon_deg, mission[0].alt_m) if mission else None)
    )
    mission = [it.with_seq(i) for i, it in enumerate(mission)]
    fence_items = [it.with_seq(i) for i, it in enumerate(fence or [])]
    plan = Plan(
        home=plan_home,
        mission=mission,
        fence=fence_items,
        firmware_type=autopilot.autopilot if autopilot else Plan.firmware_type,
        vehicle_type=autopilot.vehicle_type if autopilot else Plan.vehicle_type,
    )
    return _write_backup(plan, backup_dir, label, keep)


def _write_backup(plan: Plan, backup_dir: str | Path, label: str, keep: int) -> Path:
    folder = Path(backup_dir).expanduser()
    folder.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    path = folder / f"{label}-{stamp}.plan"
    n = 1
    while path.exists():  # two backups in the same microsecond
        path = folder / f"{label}-{stamp}-{n}.plan"
        n += 1
    save_plan(plan, path)
    if keep > 0:
        old = sorted(folder.glob(f"{label}-*.plan"))
        for stale in old[:-keep]:
            stale.unlink(missing_ok=True)
    return path


# ---------------------------------------------------------------- upload, verify, restore


async def _upload_and_verify(
    client: MissionTransfer, items: list[MissionItem], mission_type: MissionType
) -> tuple[bool, int, list[MissionItem], str]:
    """One upload and read-back: (equal, vehicle's id, what it holds, why not)."""
    try:
        await client.upload(items, mission_type)
    except MissionError as exc:
        return False, 0, [], f"upload: {exc}"
    try:
        got = await client.download_with_id(mission_type)
    except MissionError as exc:
        return False, 0, [], f"read-back: {exc}"
    if plans_equal(items, got.items, mission_type, client.autopilot):
        return True, got.opaque_id, got.items, ""
    found = read_back_differences(items, got.items, mission_type, client.autopilot)
    shown = "; ".join(found[:3]) + (f"; {len(found) - 3} more" if len(found) > 3 else "")
    return False, got.opaque_id, got.items, f"read-back differs ({shown or 'items differ'})"


async def upload_verified(
    client: MissionTransfer,
    items: list[MissionItem],
    *,
    backup_dir: str | Path,
    mission_type: MissionType = MissionType.MISSION,
    original: list[MissionItem] | None = None,
    home: GeoPoint | None = None,
    fence: list[MissionItem] | None = None,
    config: UploadConfig = UploadConfig(),
    keep_backups: int = 0,
    validate: Callable[[list[MissionItem]], object] | None = None,
) -> UploadOutcome:
    """Put `items` on the vehicle so it ends with them or with its original plan of that type, both verified.

    Every item is checked first (`validate_items`, then `validate` when
    given; either raises `InputError`): nothing is read or sent for a plan
    that breaks a rule. `original` is the vehicle's plan as just downloaded
    (downloaded here when None: if that fails nothing is sent and
    MissionError propagates, since without a backup there is no way back).
    The backup is written before the first item is sent.
    """
    validate_items(items, mission_type)
    why_not = unsupported_reason(list(items), mission_type, client.autopilot)
    if why_not is not None:  # PX4 refuses the whole upload for one such item: send nothing
        raise InputError(f"{mission_type.name.lower()} {why_not}")
    if validate is not None:
        validate(list(items))
    renumbered = [it.with_seq(i) for i, it in enumerate(items)]
    kind = mission_type.name.lower()
    if original is None:
        original = (await client.download_with_id(mission_type)).items
    backup = backup_plan(
        original,
        backup_dir,
        mission_type,
        autopilot=client.autopilot,
        home=home,
        fence=fence,
        keep=keep_backups,
    )
    log.info("backed up the vehicle's %s (%d items) to %s", kind, len(original), backup)

    why = ""
    attempts = 0
    for attempts in range(1, config.attempts + 1):
        ok, mission_id, stored, why = await _upload_and_verify(client, renumbered, mission_type)
        if ok and mission_type is MissionType.MISSION:  # PX4 stores a mission it will not fly
            why = await mission_refusal(client, mission_id, renumbered) or ""
            if why:
                log.warning("uploaded %s read back equal, but not flyable: %s", kind, why)
                break  # the same mission would be refused again: restore the original
        if ok:
            log.info("uploaded %d items, read back and equal (attempt %d)", len(renumbered), attempts)
            return UploadOutcome(UploadStatus.UPLOADED, backup, attempts, 0, mission_id, "", tuple(stored))
        log.warning("upload attempt %d of %d not verified: %s", attempts, config.attempts, why)

    # A refusal before the first item (NO_SPACE, DENIED at MISSION_COUNT) leaves the original in place.
    try:
        held = await client.download_with_id(mission_type)
        if plans_equal(original, held.items, mission_type, client.autopilot):
            log.warning("new %s not uploaded (%s); the original is still on the vehicle, verified", kind, why)
            return UploadOutcome(
                UploadStatus.RESTORED, backup, attempts, 0, held.opaque_id, why, tuple(held.items)
            )
    except MissionError as exc:
        log.warning("read-back before restoring failed: %s", exc)

    delay = config.restore_backoff_s
    restore_why = ""
    for restores in range(1, config.restore_attempts + 1):
        ok, mission_id, stored, restore_why = await _upload_and_verify(client, list(original), mission_type)
        if ok:
            log.warning("restored the original %s (%d items) from %s, verified", kind, len(original), backup)
            return UploadOutcome(
                UploadStatus.RESTORED, backup, attempts, restores, mission_id, why, tuple(stored)
            )
        log.warning(
            "restore attempt %d of %d not verified: %s", restores, config.restore_attempts, restore_why
        )
        if restores < config.restore_attempts:
            await asyncio.sleep(delay)
            delay *= 2
    log.error(
        "the vehicle's %s is unknown: new one not verified (%s), original not restored (%s); "
        "upload the backup %s from the ground station",
        kind,
        why,
        restore_why,
        backup,
    )
    return UploadOutcome(
        UploadStatus.FAILED, backup, attempts, config.restore_attempts, 0, f"{why}; restore: {restore_why}"
    )
