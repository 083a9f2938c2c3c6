"""The link's frames in compiled code: read and write them in a byte buffer, with the MAC.

The host's real-time loop (:mod:`fatigue_bench.link.rt_loop`) runs without the
interpreter, so it cannot use :class:`~fatigue_bench.link.protocol.Link`. These functions
read and write the same frames at the offsets :mod:`~fatigue_bench.link.protocol`'s
layouts give (a test checks that both agree, byte for byte). The keyed MAC is OpenSSL's
HMAC-SHA256, called in ``libcrypto`` (the library Python's own ``hashlib`` uses); the
socket calls and the clock are the C library's.
"""

from __future__ import annotations

import ctypes.util
import sys

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types

from . import protocol as P


def _libcrypto() -> str | None:
    """Where OpenSSL's libcrypto is: the system's, or the one Python's hashlib loaded."""
    name = ctypes.util.find_library("crypto")
    if name:
        return name
    try:
        import _hashlib  # noqa: F401  (loads libcrypto into the process)

        with open("/proc/self/maps") as maps:
            for line in maps:
                if "libcrypto" in line:
                    return line.split()[-1]
    except (ImportError, OSError):
        pass
    return None


def _load() -> str:
    """Make libcrypto's symbols resolvable by compiled code; '' when it cannot be."""
    if sys.byteorder != "little":
        return "the link's frames are little-endian and this machine is not"
    path = _libcrypto()
    if path is None:
        return "OpenSSL's libcrypto was not found (install it: it gives the link its MAC)"
    try:
        llvm.load_library_permanently(path)
    except RuntimeError as exc:
        return f"{path} could not be loaded: {exc}"
    return ""


#: why the compiled link cannot run here ('' when it can)
UNSUPPORTED = _load()

_recv = types.ExternalFunction(
    "recv", types.intp(types.int32, types.intp, types.uintp, types.int32)
)
_send = types.ExternalFunction(
    "send", types.intp(types.int32, types.intp, types.uintp, types.int32)
)
_clock_gettime = types.ExternalFunction("clock_gettime", types.int32(types.int32, types.intp))
_clock_nanosleep = types.ExternalFunction(
    "clock_nanosleep", types.int32(types.int32, types.int32, types.intp, types.intp)
)
_evp_sha256 = types.ExternalFunction("EVP_sha256", types.intp())
_hmac = types.ExternalFunction(
    "HMAC",
    types.intp(
        types.intp, types.intp, types.int32, types.intp, types.uintp, types.intp, types.intp
    ),
)

CLOCK_MONOTONIC, TIMER_ABSTIME = 1, 1
MSG_DONTWAIT = 0x40
MAGIC, VERSION, HEADER_SIZE, MAC_SIZE = P.MAGIC, P.VERSION, P.HEADER_SIZE, P.MAC_SIZE
SENSOR, COMMAND = P.SENSOR, P.COMMAND
# the payload's offsets, from the protocol's layouts
S_STATUS, S_LATE, S_IGNORED, S_T_US, S_Y, S_PP, S_PN, S_LOAD = P.field_offsets(P.SENSOR)
C_FLAGS, C_U = P.field_offsets(P.COMMAND)
SENSOR_BODY = P.Link().size(P.SENSOR)
COMMAND_BODY = P.Link().size(P.COMMAND)
TELEMETRY_BODY = P.Link().size(P.TELEMETRY)
READY_BODY = P.Link().size(P.JOB_READY)
HEARTBEAT_BODY = P.Link().size(P.HEARTBEAT)
RESEND_BODY = P.Link().size(P.RESEND)


@njit(cache=True, nogil=True)
def now_ns(ts: np.ndarray) -> int:
    """The monotonic clock, in ns (``ts``: two int64 of scratch)."""
    _clock_gettime(CLOCK_MONOTONIC, ts.ctypes.data)
    return ts[0] * 1_000_000_000 + ts[1]


@njit(cache=True, nogil=True)
def sleep_until(ts: np.ndarray, t_ns: int) -> None:
    """Sleep until the monotonic clock reads ``t_ns`` (``ts``: two int64 of scratch)."""
    ts[0], ts[1] = t_ns // 1_000_000_000, t_ns % 1_000_000_000
    _clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, ts.ctypes.data, 0)


@njit(cache=True, nogil=True)
def receive(fd: int, buf: np.ndarray, wait: bool) -> int:
    """One datagram into ``buf`` (its size; < 0 when none came: the socket's timeout, or
    none waiting when not ``wait``)."""
    return _recv(fd, buf.ctypes.data, buf.size, 0 if wait else MSG_DONTWAIT)


@njit(cache=True, nogil=True)
def mac(key: np.ndarray, buf: np.ndarray, n: int, out: np.ndarray, md_len: np.ndarray) -> None:
    """HMAC-SHA256 of ``buf[:n]`` with ``key``, into ``out`` (32 bytes)."""
    _hmac(
        _evp_sha256(),
        key.ctypes.data,
        key.size,
        buf.ctypes.data,
        n,
        out.ctypes.data,
        md_len.ctypes.data,
    )


@njit(cache=True, nogil=True)
def u32(buf: np.ndarray, at: int) -> int:
    return buf[at : at + 4].view(np.uint32)[0]


@njit(cache=True, nogil=True)
def f64(buf: np.ndarray, at: int) -> float:
    return buf[at : at + 8].view(np.float64)[0]


@njit(cache=True, nogil=True)
def valid(buf, n, kind, body, session, key, scratch, md_len) -> bool:
    """Whether ``buf[:n]`` is a frame of ``kind`` (``body`` bytes unkeyed) of ``session``
    whose MAC holds (``key`` empty: an unkeyed link)."""
    if n != body + (MAC_SIZE if key.size else 0) or n < HEADER_SIZE:
        return False
    if buf[0] | (buf[1] << 8) != MAGIC or buf[2] != VERSION or buf[3] != kind:
        return False
    if u32(buf, 4) != session:
        return False
    if key.size:
        mac(key, buf, body, scratch, md_len)
        diff = 0
        for i in range(MAC_SIZE):  # in constant time
            diff |= scratch[i] ^ buf[body + i]
        return diff == 0
    return True


@njit(cache=True, nogil=True)
def read_sensor(buf: np.ndarray, meas: np.ndarray, head: np.ndarray) -> None:
    """The sensed signals into ``meas`` (y, p_P, p_N, load) and ``seq, status, late,
    ignored`` into ``head``."""
    head[0] = u32(buf, 8)
    head[1] = u32(buf, S_STATUS)
    head[2] = u32(buf, S_LATE)
    head[3] = u32(buf, S_IGNORED)
    meas[0] = f64(buf, S_Y)
    meas[1] = f64(buf, S_PP)
    meas[2] = f64(buf, S_PN)
    meas[3] = buf[S_LOAD : S_LOAD + 4].view(np.float32)[0]


@njit(cache=True, nogil=True)
def write_command(out, session, seq, flags, u_v, key, scratch, md_len) -> int:
    """A command frame in ``out``; its size."""
    write_header(out, COMMAND, session, seq)
    out[C_FLAGS : C_FLAGS + 4].view(np.uint32)[0] = flags
    out[C_U : C_U + 8].view(np.float64)[0] = u_v
    return seal(out, COMMAND_BODY, key, scratch, md_len)


@njit(cache=True, nogil=True)
def write_header(out, kind, session, seq) -> None:
    out[0], out[1], out[2], out[3] = MAGIC & 0xFF, MAGIC >> 8, VERSION, kind
    out[4:8].view(np.uint32)[0] = session
    out[8:12].view(np.uint32)[0] = seq


@njit(cache=True, nogil=True)
def seal(out, n, key, scratch, md_len) -> int:
    """The MAC after ``out[:n]`` on a keyed link; the frame's size."""
    if key.size:
        mac(key, out, n, scratch, md_len)
        out[n : n + MAC_SIZE] = scratch[:MAC_SIZE]
        n += MAC_SIZE
    return n


@njit(cache=True, nogil=True)
def send(fd: int, out: np.ndarray, n: int) -> int:
    return _send(fd, out.ctypes.data, n, 0)
