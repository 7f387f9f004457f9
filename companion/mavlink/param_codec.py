"""Parameter value encoding: ArduPilot casts integers to float, PX4 copies their bytes.

PARAM_VALUE and PARAM_SET carry every value in a float field. ArduPilot
stores an integer parameter as the float of the same number (C-cast);
PX4 (and the MAVLink spec's "byte-wise" encoding) puts the integer's bytes
in the float's four bytes. The autopilot's identity decides which.
"""

from __future__ import annotations

import struct
from enum import Enum

from pymavlink.dialects.v20 import ardupilotmega as mavlink


class Encoding(Enum):
    CAST = "cast"  # ArduPilot
    BYTEWISE = "bytewise"  # PX4, MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE


_INT_FORMATS = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B",
    mavlink.MAV_PARAM_TYPE_INT8: "<b",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H",
    mavlink.MAV_PARAM_TYPE_INT16: "<h",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I",
    mavlink.MAV_PARAM_TYPE_INT32: "<i",
}
_FLOATS = {mavlink.MAV_PARAM_TYPE_REAL32, mavlink.MAV_PARAM_TYPE_REAL64}


def encoding_for(autopilot: int) -> Encoding:
    """BYTEWISE for PX4, CAST for ArduPilot and everyone else."""
    return Encoding.BYTEWISE if autopilot == mavlink.MAV_AUTOPILOT_PX4 else Encoding.CAST


def is_integer(param_type: int) -> bool:
    return param_type in _INT_FORMATS


def _f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def decode(raw: float, param_type: int, encoding: Encoding) -> int | float:
    """The parameter's value from PARAM_VALUE.param_value."""
    if param_type in _FLOATS or param_type not in _INT_FORMATS:
        return _f32(raw)
    fmt = _INT_FORMATS[param_type]
    if encoding is Encoding.CAST:
        return int(round(raw))
    data = struct.pack("<f", raw)
    return struct.unpack(fmt, data[: struct.calcsize(fmt)])[0]


def encode(value: int | float, param_type: int, encoding: Encoding) -> float:
    """The float to put in PARAM_SET.param_value / PARAM_VALUE.param_value."""
    if param_type in _FLOATS or param_type not in _INT_FORMATS:
        return _f32(float(value))
    fmt = _INT_FORMATS[param_type]
    ivalue = int(round(value))
    if encoding is Encoding.CAST:
        return float(ivalue)
    data = struct.pack(fmt, ivalue).ljust(4, b"\0")
    return struct.unpack("<f", data)[0]
