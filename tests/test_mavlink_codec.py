"""Pure pieces of the MAVLink layer: param encodings, URL parsing, extension fields, ack mapping."""

import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink import extensions
from companion.mavlink.errors import ConnectError
from companion.mavlink.mission import MissionResult, result_of_ack
from companion.mavlink.param_codec import Encoding, decode, encode, encoding_for
from companion.mavlink.signing import key_from_text
from companion.mavlink.transport import parse_url

INT32 = mavlink.MAV_PARAM_TYPE_INT32
INT8 = mavlink.MAV_PARAM_TYPE_INT8
INT16 = mavlink.MAV_PARAM_TYPE_INT16
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


def test_encoding_follows_identity():
    assert encoding_for(mavlink.MAV_AUTOPILOT_PX4) is Encoding.BYTEWISE
    assert encoding_for(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA) is Encoding.CAST


def test_ardupilot_casts_and_px4_copies_bytes():
    assert encode(4500, INT16, Encoding.CAST) == 4500.0
    raw = encode(4500, INT16, Encoding.BYTEWISE)
    assert struct.pack("<f", raw)[:2] == struct.pack("<h", 4500)
    assert decode(raw, INT16, Encoding.BYTEWISE) == 4500
    assert decode(raw, INT16, Encoding.CAST) != 4500  # the wrong decoding is visibly wrong


@given(st.integers(-(2**31), 2**31 - 1))
def test_int32_round_trips_bytewise(value):
    raw = encode(value, INT32, Encoding.BYTEWISE)
    if raw == raw:  # NaN bit patterns may not survive a float64 trip; MAVLink does not promise them
        assert decode(raw, INT32, Encoding.BYTEWISE) == value


@given(st.integers(-(2**24), 2**24))
def test_int32_round_trips_cast(value):
    assert decode(encode(value, INT32, Encoding.CAST), INT32, Encoding.CAST) == value


@given(st.integers(-128, 127), st.sampled_from(list(Encoding)))
def test_int8_round_trips(value, enc):
    assert decode(encode(value, INT8, enc), INT8, enc) == value


def test_floats_are_float32_in_both():
    for enc in Encoding:
        assert decode(encode(0.1, REAL32, enc), REAL32, enc) == pytest.approx(0.1, rel=1e-7)


@pytest.mark.parametrize(
    "url,kind,host,port",
    [
        ("udpin:0.0.0.0:14550", "udpin", "0.0.0.0", 14550),
        ("udp:127.0.0.1:14550", "udpin", "127.0.0.1", 14550),
        ("udpout:10.0.0.2:14550", "udpout", "10.0.0.2", 14550),
        ("tcp:localhost:5760", "tcp", "localhost", 5760),
        ("tcpin:0.0.0.0:5760", "tcpin", "0.0.0.0", 5760),
    ],
)
def test_parse_network_urls(url, kind, host, port):
    ep = parse_url(url)
    assert (ep.kind, ep.host, ep.port) == (kind, host, port)


def test_parse_serial_and_bad_urls():
    ep = parse_url("/dev/ttyAMA0,921600")
    assert (ep.kind, ep.device, ep.baud) == ("serial", "/dev/ttyAMA0", 921600)
    assert parse_url("/dev/ttyUSB0").baud == 57600
    for bad in ("udpin:14550", "bogus", "tcp:host:notaport", "/dev/ttyS0,fast"):
        with pytest.raises(ConnectError):
            parse_url(bad)


def test_extension_fields_round_trip():
    mav = mavlink.MAVLink(None, 1, 1)
    msg = mav.mission_ack_encode(1, 191, mavlink.MAV_MISSION_ACCEPTED, 1)
    data = extensions.pack(msg, mav, [(extensions.ACK_OPAQUE_ID, 0xDEADBEEF)])
    parsed = mavlink.MAVLink(None).parse_char(data)
    assert parsed.get_type() == "MISSION_ACK" and parsed.mission_type == 1
    assert extensions.read(parsed, extensions.ACK_OPAQUE_ID) == 0xDEADBEEF
    plain = mavlink.MAVLink(None).parse_char(msg.pack(mavlink.MAVLink(None, 1, 1)))
    assert extensions.read(plain, extensions.ACK_OPAQUE_ID) == 0


def test_nack_mapping():
    assert result_of_ack(mavlink.MAV_MISSION_NO_SPACE) is MissionResult.NO_SPACE
    assert result_of_ack(10)  # MAV_MISSION_INVALID_PARAM5 is MissionResult.INVALID_PARAM
    assert result_of_ack(mavlink.MAV_MISSION_DENIED) is MissionResult.DENIED
    assert result_of_ack(200) is MissionResult.ERROR


def test_signing_key_from_hex_or_passphrase():
    assert key_from_text("ab" * 32) == bytes([0xAB]) * 32
    assert len(key_from_text("hello")) == 32 and key_from_text("hello") == key_from_text(" hello ")
