"""Frames of the hardware link, version 3 (docs/hardware-link.md is normative).

Every frame is ``header | payload | mac``: the header ``magic, version, kind, session,
seq`` (little-endian, 12 bytes), a payload fixed by the kind, and, on a keyed link, the
first 16 bytes of HMAC-SHA256 over header and payload. A device opens a session to one
host in three frames: the host's HELLO, the device's CHALLENGE (a cookie only this
device makes, valid for about a second), the host's HELLO again with that cookie,
answered by WELCOME with a fresh random session id. The handshake is sealed with the
shared key; every frame of the session with a key of its own, derived from the shared
key, both nonces and the session id (:meth:`Link.for_session`), so that nothing of one
session holds in another. Within a session every frame that changes what the device
does is fresh: a command answers the newest sample, a heartbeat carries a counter that
only grows and the newest sample the host has seen.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import struct
from dataclasses import dataclass
from pathlib import Path

MAGIC, VERSION = 0x4246, 3
SENSOR, COMMAND, HELLO, WELCOME, BYE = 1, 2, 3, 4, 5
# a device-executed session's frames (job.py)
JOB_DATA, JOB_COMMIT, JOB_READY, TELEMETRY, RESEND = 6, 7, 8, 9, 10
#: the handshake's challenge (device -> host), and a device-executed session's heartbeat
CHALLENGE, HEARTBEAT = 11, 12
#: CHALLENGE flags: the device serves another host (no session for this one now)
CH_BUSY = 1
ST_ENABLED, ST_ESTOP, ST_FAULT, ST_WATCHDOG, ST_SUPPLY_LOW, ST_BAD_COMMAND, ST_LIMIT = (
    1,
    2,
    4,
    8,
    16,
    32,
    64,
)
FL_ENABLE, FL_ESTOP, FL_RUN = 1, 2, 4
#: who runs the controller step in a session (HELLO), what a device can (WELCOME)
MODE_HOST, MODE_DEVICE = 0, 1
CAP_EXECUTE = 1
MAC_SIZE = 16
JOB_WORDS = 160  # float64 words per JOB_DATA frame
MAX_JOB_WORDS = 1 << 22  # the largest job a device takes (32 MiB)
TELEMETRY_SAMPLES, SAMPLE_SIZE, TELEMETRY_HEAD = 24, 56, 20
#: environment variables that give the shared key (never the command line)
KEY_ENV, KEY_FILE_ENV = "FATIGUE_BENCH_LINK_KEY", "FATIGUE_BENCH_LINK_KEY_FILE"

_HEADER = struct.Struct("<HBBII")
# every field at an offset that is a multiple of its size (the header is 12 bytes)
_PAYLOAD = {
    # status, late, ignored, t_us, y_m, p_p_pa, p_n_pa, load_n
    SENSOR: struct.Struct("<IIIQdddf"),
    COMMAND: struct.Struct("<Id"),  # flags, u_v
    # the host's sample period (us), the mode, 0, its nonce, the device's cookie (0: none yet)
    HELLO: struct.Struct("<IIIQQ"),
    # flags (CH_BUSY), the device's sample period (us), 0, the nonce answered, the cookie
    CHALLENGE: struct.Struct("<IIIQQ"),
    # the device's sample period (us), its capabilities, 0, the nonce and cookie answered
    WELCOME: struct.Struct("<IIIQQ"),
    # flags, the job to run, the newest telemetry sample the host has (one past it), 0
    HEARTBEAT: struct.Struct("<IIII"),
    BYE: struct.Struct("<"),
    JOB_DATA: struct.Struct(f"<III{JOB_WORDS}d"),  # offset, count, 0, the words
    # words, CRC-32, rows, row size, constants, parameters, state size, layout id, flags
    JOB_COMMIT: struct.Struct("<IIIIIIIII"),
    JOB_READY: struct.Struct("<II"),  # state (0 ready, 1 incomplete, 2 refused), detail
    # count, late, ignored, 0, 0, then the samples (job.SAMPLE)
    TELEMETRY: struct.Struct(f"<IIIII{TELEMETRY_SAMPLES * SAMPLE_SIZE}x"),
    RESEND: struct.Struct("<I"),  # the frames to send again, from the one at seq
}
HEADER, HEADER_SIZE = _HEADER, _HEADER.size  # (a device reads a header before the MAC)
assert HEADER_SIZE == 12


def field_offsets(kind: int) -> list[int]:
    """Byte offsets of the payload fields of ``kind`` in a frame (for the compiled codec)."""
    offsets, at = [], HEADER_SIZE
    for code in _PAYLOAD[kind].format[1:]:
        offsets.append(at)
        at += struct.calcsize("<" + code)
    return offsets


class FrameError(ValueError):
    """A datagram that is not a valid frame of this protocol (or of this key)."""


@dataclass(frozen=True)
class Frame:
    kind: int
    session: int
    seq: int
    payload: tuple


@dataclass(frozen=True)
class Sensor:
    seq: int
    status: int
    late: int  # periods so far without a command in time
    ignored: int  # datagrams so far that the device did not follow (not of the session)
    t_us: int
    y_m: float
    p_p_pa: float
    p_n_pa: float
    load_n: float


@dataclass(frozen=True)
class Command:
    seq: int
    flags: int
    u_v: float


class Link:
    """Packs and checks frames of one end of a link: its key (None: unkeyed)."""

    def __init__(self, key: bytes | None = None):
        self.key = key

    def size(self, kind: int) -> int:
        return HEADER_SIZE + _PAYLOAD[kind].size + (MAC_SIZE if self.key else 0)

    def for_session(self, nonce: int, cookie: int, session: int) -> Link:
        """The link of one session: keyed with :func:`session_key` (unkeyed stays unkeyed)."""
        return Link(session_key(self.key, nonce, cookie, session) if self.key else None)

    def _mac(self, data: bytes) -> bytes:
        return hmac.new(self.key, data, hashlib.sha256).digest()[:MAC_SIZE]

    def pack(self, kind: int, session: int, seq: int, *payload) -> bytes:
        data = _HEADER.pack(MAGIC, VERSION, kind, session, seq) + _PAYLOAD[kind].pack(*payload)
        return self.seal(data)

    def seal(self, data: bytes) -> bytes:
        """``data`` (header and payload) with its MAC, on a keyed link."""
        return data + self._mac(data) if self.key else data

    def unpack(self, data: bytes) -> Frame:
        """The frame in ``data``; FrameError for anything else (another protocol, version,
        size, or a MAC that does not hold)."""
        if len(data) < HEADER_SIZE:
            raise FrameError(f"{len(data)} bytes: shorter than a header")
        magic, version, kind, session, seq = _HEADER.unpack_from(data)
        if magic != MAGIC or version != VERSION or kind not in _PAYLOAD:
            raise FrameError(f"header {magic:#x}/{version}/{kind}: not a frame of this link")
        if len(data) != self.size(kind):
            raise FrameError(f"{len(data)} bytes for kind {kind}, expected {self.size(kind)}")
        body = data[: len(data) - MAC_SIZE] if self.key else data
        if self.key and not hmac.compare_digest(self._mac(body), data[len(body) :]):
            raise FrameError("its MAC does not hold")
        payload = _PAYLOAD[kind].unpack_from(data, HEADER_SIZE)
        return Frame(kind, session, seq, payload)

    # --- the frames in their roles --------------------------------------------------
    def sensor(self, session: int, s: Sensor) -> bytes:
        return self.pack(
            SENSOR,
            session,
            s.seq,
            s.status,
            s.late,
            s.ignored,
            s.t_us,
            s.y_m,
            s.p_p_pa,
            s.p_n_pa,
            s.load_n,
        )

    def command(self, session: int, c: Command) -> bytes:
        return self.pack(COMMAND, session, c.seq, c.flags, c.u_v)


def telemetry_head(session: int, k0: int, count: int, late: int, ignored: int) -> bytes:
    """Header and head of a TELEMETRY frame (its samples follow)."""
    return _HEADER.pack(MAGIC, VERSION, TELEMETRY, session, k0) + struct.pack(
        "<IIIII", count, late, ignored, 0, 0
    )


def as_sensor(f: Frame) -> Sensor:
    return Sensor(f.seq, *f.payload)


def as_command(f: Frame) -> Command:
    return Command(f.seq, *f.payload)


SESSION_LABEL = b"fatigue-bench/3 session key"


def session_key(key: bytes, nonce: int, cookie: int, session: int) -> bytes:
    """The key of one session: HMAC-SHA256 with the shared key over a label, the host's
    nonce, the device's cookie and the session id (32 bytes)."""
    data = SESSION_LABEL + struct.pack("<QQI", nonce, cookie, session)
    return hmac.new(key, data, hashlib.sha256).digest()


def new_session_id() -> int:
    return secrets.randbelow(2**32 - 1) + 1  # 0 is "no session"


def new_nonce() -> int:
    return secrets.randbits(64)


def key_from_environment() -> bytes | None:
    """The shared key: the file named by FATIGUE_BENCH_LINK_KEY_FILE, or the text of
    FATIGUE_BENCH_LINK_KEY; None when neither is set (an unkeyed link)."""
    path = os.environ.get(KEY_FILE_ENV)
    if path:
        data = Path(path).read_bytes().strip()
        if len(data) < 16:
            raise ValueError(f"{path}: a link key is at least 16 bytes")
        return data
    text = os.environ.get(KEY_ENV)
    if text:
        if len(text.encode()) < 16:
            raise ValueError(f"{KEY_ENV}: a link key is at least 16 bytes")
        return text.encode()
    return None
