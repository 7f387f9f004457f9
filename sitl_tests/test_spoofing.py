"""Spoofed mission-protocol messages during transfers: another system, and an impostor with the
autopilot's own ids, send MISSION_ACK, MISSION_REQUEST and MISSION_COUNT to our client (real UDP
datagrams to its port) while it uploads and downloads. Every transfer ends correct, or cleanly failed
(and, for a verified upload, restored): never a mixed mission, never a transfer left open."""

from __future__ import annotations

import socket

import plans_fixtures as pf
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.connection import ConnectConfig
from companion.mavlink.mission import MissionError, MissionType, TransferConfig
from companion.sim import MissionServerConfig, SimConfig
from companion.transfer.verified import UploadConfig, UploadStatus, upload_verified

CONFIG = ConnectConfig(transfer=TransferConfig(timeout_s=0.25, retries=3))


class Spoofer:
    """Sends MAVLink as system `sysid`/`compid` straight to our client's UDP port."""

    def __init__(self, client_address: tuple[str, int], sysid: int, compid: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.address = client_address
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.sent = 0

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.address)
        self.sent += 1

    def barrage(self, n_items: int, mission_type: int = 0, us: tuple[int, int] = (255, 191)) -> None:
        """One of each: ACK accepted and errors, requests for the last item and past it, counts."""
        ts, tc = us
        self.send(self.mav.mission_ack_encode(ts, tc, mavlink.MAV_MISSION_ACCEPTED, mission_type))
        self.send(self.mav.mission_request_int_encode(ts, tc, n_items - 1, mission_type))
        self.send(self.mav.mission_request_encode(ts, tc, n_items + 5, mission_type))
        self.send(self.mav.mission_count_encode(ts, tc, 3, mission_type))
        self.send(self.mav.mission_ack_encode(ts, tc, mavlink.MAV_MISSION_ACCEPTED, mission_type))

    def hostile(self, mission_type: int = 0, us: tuple[int, int] = (255, 191)) -> None:
        ts, tc = us
        self.send(self.mav.mission_ack_encode(ts, tc, mavlink.MAV_MISSION_DENIED, mission_type))

    def close(self) -> None:
        self.sock.close()


async def _setup(start_sim, connect_to, seed: int):
    sim = await start_sim(SimConfig(seed=seed, missions=MissionServerConfig(rerequest_s=0.1, abandon_s=0.6)))
    old = pf.mission(sim.home, 22, alt_m=30.0)
    sim.set_plan(MissionType.MISSION, old)
    conn = await connect_to(sim, CONFIG)
    us = (conn.link.system_id, conn.link.component_id)
    return sim, old, conn, us


def _client_address(conn) -> tuple[str, int]:
    """Our client's UDP port as bound now (udpout binds on its first send)."""
    sock = conn.link.transport._transport.get_extra_info("socket")
    return "127.0.0.1", sock.getsockname()[1]


def _mixed(stored, old, new) -> bool:
    return not (pf.same_items(stored, old) or pf.same_items(stored, new, skip_home=True))


@pytest.mark.parametrize("impostor", ["other-system", "autopilot-ids"])
async def test_spoofed_messages_during_uploads_never_mix(start_sim, connect_to, tmp_path, impostor):
    sim, old, conn, us = await _setup(start_sim, connect_to, 11)
    ids = (77, 1) if impostor == "other-system" else (conn.autopilot.system_id, conn.autopilot.component_id)
    spoof = Spoofer(_client_address(conn), *ids)
    new = pf.mission(sim.home, 22, alt_m=80.0)
    outcomes = []
    try:
        for round_ in range(6):
            at = 2 + 3 * round_

            struck: list[bool] = []

            def on_item(msg, at=at, hostile=round_ % 2 == 1, struck=struck):  # strike once, mid-upload
                if msg.get_type() == "MISSION_ITEM_INT" and msg.seq == at and not struck:
                    struck.append(True)
                    spoof.barrage(22, 0, us)
                    if hostile:
                        spoof.hostile(0, us)

            remove = sim.link.add_listener(on_item)
            target = new if round_ % 2 == 0 else old
            out = await upload_verified(
                conn.mission,
                target,
                backup_dir=tmp_path,
                config=UploadConfig(attempts=2, restore_backoff_s=0.2),
            )
            remove()
            outcomes.append(out.status)
            assert not _mixed(sim.mission, old, new), (round_, out)
            if out.status is UploadStatus.UPLOADED:
                assert pf.same_items(sim.mission, target, skip_home=True)
            assert out.status is not UploadStatus.FAILED
            assert sim.missions.upload is None  # no transfer left open on the vehicle
    finally:
        spoof.close()
    assert spoof.sent > 0
    if impostor == "other-system":  # nothing of another system counts: every upload goes through
        assert all(s is UploadStatus.UPLOADED for s in outcomes)
    assert conn.mission.ignored > 0


@pytest.mark.parametrize("impostor", ["other-system", "autopilot-ids"])
async def test_spoofed_messages_during_downloads(start_sim, connect_to, impostor):
    sim, old, conn, us = await _setup(start_sim, connect_to, 12)
    ids = (77, 1) if impostor == "other-system" else (conn.autopilot.system_id, conn.autopilot.component_id)
    spoof = Spoofer(_client_address(conn), *ids)
    results = {"ok": 0, "failed": 0}
    try:
        for round_ in range(6):
            kind = "MISSION_REQUEST_LIST" if round_ % 2 == 0 else "MISSION_REQUEST_INT"

            def on_request(msg, kind=kind):
                if msg.get_type() == kind and (kind == "MISSION_REQUEST_LIST" or msg.seq == 7):
                    spoof.barrage(22, 0, us)

            remove = sim.link.add_listener(on_request)
            try:
                got = await conn.mission.download()
            except MissionError as exc:
                results["failed"] += 1
                assert "another system" in str(exc) or exc.result.value in ("timeout", "invalid"), exc
            else:
                results["ok"] += 1
                assert pf.same_items(got, old), round_
            remove()
            assert pf.same_items(sim.mission, old)
    finally:
        spoof.close()
    if impostor == "other-system":
        assert results == {"ok": 6, "failed": 0}
    else:  # a spoofed count with the autopilot's ids is caught: the download fails, never mixed
        assert results["failed"] >= 1
