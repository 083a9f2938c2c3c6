"""Frames of the hardware link (docs/hardware-link.md), packed with :mod:`struct`."""

from __future__ import annotations

import struct
from dataclasses import dataclass

MAGIC, VERSION = 0x4246, 1
SENSOR, COMMAND = 1, 2
ST_ENABLED, ST_ESTOP, ST_FAULT, ST_WATCHDOG, ST_SUPPLY_LOW = (1, 2, 4, 8, 16)
FL_ENABLE, FL_ESTOP, FL_HEARTBEAT = 1, 2, 4

_SENSOR = struct.Struct("<HBBIQIIdddf")
_COMMAND = struct.Struct("<HBBIId")
SENSOR_SIZE, COMMAND_SIZE = _SENSOR.size, _COMMAND.size
assert SENSOR_SIZE == 52 and COMMAND_SIZE == 20


class FrameError(ValueError):
    """A datagram that is not a valid frame of this protocol."""


@dataclass(frozen=True)
class Sensor:
    seq: int
    t_us: int
    status: int
    late: int
    y_m: float
    p_p_pa: float
    p_n_pa: float
    load_n: float


@dataclass(frozen=True)
class Command:
    seq: int
    flags: int
    u_v: float


def pack_sensor(s: Sensor) -> bytes:
    return _SENSOR.pack(
        MAGIC, VERSION, SENSOR, s.seq, s.t_us, s.status, s.late, s.y_m, s.p_p_pa, s.p_n_pa, s.load_n
    )


def pack_command(c: Command) -> bytes:
    return _COMMAND.pack(MAGIC, VERSION, COMMAND, c.seq, c.flags, c.u_v)


def _check(data: bytes, size: int, kind: int) -> None:
    if len(data) != size:
        raise FrameError(f"{len(data)} bytes, expected {size}")
    magic, version, got = struct.unpack_from("<HBB", data)
    if magic != MAGIC or version != VERSION or got != kind:
        raise FrameError(f"header {magic:#x}/{version}/{got}, expected {MAGIC:#x}/{VERSION}/{kind}")


def unpack_sensor(data: bytes) -> Sensor:
    _check(data, SENSOR_SIZE, SENSOR)
    return Sensor(*_SENSOR.unpack(data)[3:])


def unpack_command(data: bytes) -> Command:
    _check(data, COMMAND_SIZE, COMMAND)
    return Command(*_COMMAND.unpack(data)[3:])
