"""The lossy MAVLink relay the real-SITL loss tests put between the companion and SITL (companion/sitl/lossy.py)."""

from __future__ import annotations

import socket
import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.sitl.lossy import LossyRelay, split_frames


def frames(n: int) -> list[bytes]:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    out = []
    for k in range(n):
        msg = (
            mavlink.MAVLink_mission_current_message(k % 65535)
            if k % 2
            else mavlink.MAVLink_heartbeat_message(2, 3, 0, 0, 0, 3)
        )
        out.append(bytes(msg.pack(mav)))
    return out


def test_split_frames_finds_whole_frames_skips_garbage_and_keeps_a_partial_tail():
    fs = frames(5)
    buf = bytearray(b"\x00\x11" + b"".join(fs) + fs[0][:4])
    got, rest = split_frames(buf)
    assert got == fs
    assert bytes(rest) == fs[0][:4]


def test_relay_drops_about_the_asked_share_of_frames_and_passes_the_rest_whole():
    server = socket.create_server(("127.0.0.1", 0))
    relay = LossyRelay(server.getsockname()[:2], drop=0.2, seed=7).start()
    received = bytearray()

    def upstream() -> None:
        conn, _ = server.accept()
        conn.settimeout(2.0)
        try:
            while chunk := conn.recv(65536):
                received.extend(chunk)
        except OSError:
            pass

    t = threading.Thread(target=upstream, daemon=True)
    t.start()
    sent = frames(2000)
    with socket.create_connection(("127.0.0.1", relay.port)) as client:
        for f in sent:
            client.sendall(f)
        deadline = time.monotonic() + 10.0
        while relay.dropped + relay.passed < len(sent) and time.monotonic() < deadline:
            time.sleep(0.01)
    t.join(5)
    relay.stop()
    server.close()
    got, rest = split_frames(received)
    assert not rest and set(got) <= set(sent)
    parser = mavlink.MAVLink(None)
    assert all(parser.decode(bytearray(f)) is not None for f in got)
    assert 0.15 < 1 - len(got) / len(sent) < 0.25, len(got)
    assert relay.dropped + relay.passed == len(sent)


def test_udp_relay_forwards_both_ways_and_drops_about_the_asked_share():
    from companion.sitl.lossy import LossyUdpRelay

    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    listen = probe.getsockname()[1]
    probe.close()
    relay = LossyUdpRelay(listen, drop=0.2, seed=3).start()
    companion = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    companion.bind(("127.0.0.1", relay.port))
    companion.settimeout(1.0)
    try:
        sent = frames(1000)
        for k in range(0, len(sent), 4):  # several frames per datagram, as PX4 packs them
            vehicle.sendto(b"".join(sent[k : k + 4]), ("127.0.0.1", listen))
            time.sleep(0.0005)
        received = bytearray()
        try:
            while True:
                data, relay_addr = companion.recvfrom(65536)
                received.extend(data)
        except TimeoutError:
            pass
        got, rest = split_frames(received)
        assert not rest and set(got) <= set(sent)
        assert 0.15 < relay.dropped / len(sent) < 0.25 and len(got) == relay.passed
        companion.sendto(sent[0], relay_addr)  # the answer goes back to where the vehicle sends from
        vehicle.settimeout(1.0)
        for _ in range(10):
            try:
                assert vehicle.recvfrom(65536)[0] == sent[0]
                break
            except TimeoutError:
                companion.sendto(sent[0], relay_addr)  # lost (one in five): ask again
        else:
            raise AssertionError("nothing came back through the relay to the vehicle")
    finally:
        relay.stop()
        for s in (vehicle, companion):
            s.close()
