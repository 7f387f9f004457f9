"""The serial transport (pyserial) over a pseudo-terminal pair, with real MAVLink bytes both ways.

The companion opens the pty's terminal side as its serial port (`/dev/pts/N,BAUD`);
the test plays the autopilot on the controlling side with pymavlink's own encoder
and parser.
"""

from __future__ import annotations

import asyncio
import os
import sys

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.errors import ConnectError, ConnectResult
from companion.mavlink.link import Link
from companion.mavlink.transport import SerialTransport, open_transport, parse_url

pytestmark = pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal (POSIX)")


class _Sink:
    """Collects what pymavlink's encoder writes."""

    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, data: bytes) -> None:
        self.data += data


@pytest.fixture
def pty_pair():
    """(controlling fd, terminal path); both ends closed afterwards."""
    master, slave = os.openpty()
    os.set_blocking(master, False)
    path = os.ttyname(slave)
    yield master, path
    os.close(master)
    os.close(slave)


def _autopilot() -> tuple[mavlink.MAVLink, _Sink]:
    sink = _Sink()
    mav = mavlink.MAVLink(sink, srcSystem=1, srcComponent=1)
    return mav, sink


def _heartbeat(mav: mavlink.MAVLink) -> mavlink.MAVLink_heartbeat_message:
    return mav.heartbeat_encode(
        mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, mavlink.MAV_STATE_STANDBY
    )


async def _read_messages(fd: int, parser: mavlink.MAVLink, count: int, timeout_s: float = 3.0) -> list:
    """Read from the controlling side until `count` messages parse."""
    messages: list = []
    async with asyncio.timeout(timeout_s):
        while len(messages) < count:
            try:
                data = os.read(fd, 4096)
            except BlockingIOError:
                await asyncio.sleep(0.01)
                continue
            for msg in parser.parse_buffer(data) or []:
                messages.append(msg)
    return messages


def test_serial_url_parses():
    ep = parse_url("/dev/ttyAMA0,921600")
    assert (ep.kind, ep.device, ep.baud) == ("serial", "/dev/ttyAMA0", 921600)
    assert parse_url("/dev/ttyUSB0").baud == 57600


async def test_link_over_pty_both_ways(pty_pair):
    master, path = pty_pair
    link = await Link.connect(f"{path},115200", system_id=1, component_id=191)
    try:
        assert isinstance(link.transport, SerialTransport)
        # autopilot -> companion: a HEARTBEAT and a PARAM_VALUE arrive as messages
        ap, sink = _autopilot()
        with link.subscribe("HEARTBEAT", "PARAM_VALUE") as sub:
            ap.send(_heartbeat(ap))
            ap.send(ap.param_value_encode(b"FENCE_MARGIN", 7.5, mavlink.MAV_PARAM_TYPE_REAL32, 300, 12))
            os.write(master, bytes(sink.data))
            hb = await sub.get(timeout_s=3)
            pv = await sub.get(timeout_s=3)
        assert hb.get_type() == "HEARTBEAT" and hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
        assert pv.param_id == "FENCE_MARGIN" and pv.param_value == pytest.approx(7.5)
        assert link.stats.received == 2 and link.stats.rejected == 0
        # companion -> autopilot: a PARAM_REQUEST_READ as the autopilot's parser sees it
        link.send(link.mav.param_request_read_encode(1, 1, b"FENCE_MARGIN", -1))
        parser = mavlink.MAVLink(_Sink(), srcSystem=1, srcComponent=1)
        (req,) = await _read_messages(master, parser, 1)
        assert req.get_type() == "PARAM_REQUEST_READ" and req.param_id == "FENCE_MARGIN"
        assert req.get_srcSystem() == 1 and req.get_srcComponent() == 191
    finally:
        await link.close()


async def test_burst_larger_than_the_tty_buffer_arrives_whole_and_in_order(pty_pair):
    """What the port cannot take at once waits for it to be writable again, in order."""
    master, path = pty_pair
    link = await Link.connect(f"{path},921600")
    try:
        n = 2000  # 2000 x 63 bytes: well over the pty's buffer
        texts = [f"line {i:04d} ".ljust(50, "x") for i in range(n)]
        for text in texts:
            link.send(link.mav.statustext_encode(mavlink.MAV_SEVERITY_INFO, text.encode()))
        assert isinstance(link.transport, SerialTransport) and link.transport._pending  # the rest waits
        parser = mavlink.MAVLink(_Sink(), srcSystem=1, srcComponent=1)
        messages = await _read_messages(master, parser, n, timeout_s=20)
        assert [m.text for m in messages] == texts
        assert [m.get_seq() for m in messages[:3]] == [0, 1, 2]
        assert parser.total_receive_errors == 0
    finally:
        await link.close()


async def test_open_errors_are_connect_errors(tmp_path):
    with pytest.raises(ConnectError) as err:
        await open_transport(parse_url(str(tmp_path / "dev" / "ttyNONE") + ",57600"))
    assert err.value.result == ConnectResult.BAD_URL  # not under /dev/: not a serial URL
    with pytest.raises(ConnectError) as err:
        await open_transport(parse_url("/dev/geoplan-no-such-tty,57600"))
    assert err.value.result == ConnectResult.OPEN_FAILED
    assert "No such file or directory" in str(err.value)


@pytest.mark.skipif(sys.platform != "linux", reason="a second open of the same tty is refused on Linux")
async def test_port_is_opened_exclusively(pty_pair):
    _, path = pty_pair
    first = await open_transport(parse_url(f"{path},57600"))
    try:
        with pytest.raises(ConnectError) as err:
            await open_transport(parse_url(f"{path},57600"))
        assert err.value.result == ConnectResult.OPEN_FAILED
    finally:
        first.close()


async def test_close_is_idempotent_and_stops_delivery(pty_pair):
    master, path = pty_pair
    transport = await open_transport(parse_url(f"{path},57600"))
    got: list[bytes] = []
    transport.receiver = got.append
    os.write(master, b"\xfd\x00")
    async with asyncio.timeout(3):
        while not got:
            await asyncio.sleep(0.01)
    transport.close()
    transport.close()
    transport.send(b"ignored after close")
    # A second transport on the same port sees the late bytes: once it has them, the first had its chance.
    second = await open_transport(parse_url(f"{path},57600"))
    later: list[bytes] = []
    second.receiver = later.append
    try:
        os.write(master, b"late")
        async with asyncio.timeout(3):
            while b"".join(later) != b"late":
                await asyncio.sleep(0.01)
    finally:
        second.close()
    assert b"".join(got) == b"\xfd\x00"
