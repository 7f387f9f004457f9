"""Upload, read back, and restore the previous plan on failure.

ArduPilot writes a mission in place as items arrive: a failed upload leaves
a mix of old and new items and MISSION_ACK errors do not roll back. So every
path that uploads a mission backs the old plan up, uploads, reads the result
back, compares item by item, and on any failure puts the old plan back.
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionClient, MissionError, MissionResult, MissionType, plans_equal


@dataclass(frozen=True)
class UploadOutcome:
    previous: list[MissionItem]  # the plan before the upload (the backup)
    stored: list[MissionItem]  # what the vehicle holds now, read back
    opaque_id: int


class VerifyError(MissionError):
    """The upload failed or read back different; `restored` says whether the old plan is back."""

    def __init__(self, result: MissionResult, detail: str, mission_type: MissionType, restored: bool,
                 previous: list[MissionItem]) -> None:
        self.restored = restored
        self.previous = previous
        super().__init__(result, detail + ("; previous plan restored" if restored else
                                           "; previous plan NOT restored"), mission_type)


async def upload_verified(client: MissionClient, items: list[MissionItem],
                          mission_type: MissionType = MissionType.MISSION,
                          previous: list[MissionItem] | None = None) -> UploadOutcome:
    """Upload `items` and prove the vehicle holds them; on failure restore `previous` (downloaded if None)."""
    if previous is None:
        previous = await client.download(mission_type)
    try:
        opaque_id = await client.upload(items, mission_type)
        stored = await client.download(mission_type)
        if not plans_equal(items, stored, mission_type, client.autopilot):
            raise MissionError(MissionResult.ERROR, "read-back differs from the upload", mission_type)
        return UploadOutcome(previous, stored, opaque_id)
    except MissionError as exc:
        restored = False
        try:
            await client.upload(previous, mission_type)
            restored = plans_equal(previous, await client.download(mission_type), mission_type, client.autopilot)
        except MissionError:
            pass
        raise VerifyError(exc.result, exc.detail or str(exc), mission_type, restored, previous) from exc
