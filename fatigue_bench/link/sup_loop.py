"""The host's supervision of a device-executed session, in compiled code.

:func:`supervise` runs for the whole session outside the interpreter (numba, ``nogil``,
at real-time priority where the system grants it), so that nothing the interpreter does
(uploading the next job, writing a cycle away, a collection of its garbage, a machine
loaded with other work) can hold back the heartbeat. It:

* receives every datagram of the session: TELEMETRY frames go into slots (one per frame
  of samples, indexed by its first sample) that the run takes in order; JOB_READY
  answers go into the mailbox;
* sends the HEARTBEAT every ``beat_ns``: a counter that only grows, the job to run (or a
  disable, or the emergency stop once it is asked) and one past the newest telemetry
  sample received, which tells the device how fresh the host's view is;
* asks again (RESEND) for the telemetry frames that have not come;
* notices when the device falls silent for the link timeout, and when the run has not
  looked in for ``pet_timeout_ns`` (then it says the emergency stop by itself).

The interpreter talks to it through the mailbox :data:`~fatigue_bench.link.rt_layout.SUP_BOX`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import protocol as P
from .job import HISTORY
from .rt_layout import SB, SC
from .wire import (
    HEADER_SIZE,
    HEARTBEAT_BODY,
    READY_BODY,
    RESEND_BODY,
    TELEMETRY_BODY,
    now_ns,
    receive,
    seal,
    send,
    u32,
    valid,
    write_header,
)

T = P.TELEMETRY_SAMPLES
#: telemetry frames the host holds for the run (about 98 s at 1 kHz)
SLOTS = 4096
SLOT_BYTES = TELEMETRY_BODY + P.MAC_SIZE
SAMPLES_AT = HEADER_SIZE + P.TELEMETRY_HEAD  # the first sample in a TELEMETRY frame
S_STATUS, S_Y = 0, 16  # offsets in a sample (job.SAMPLE)
#: RESENDs said in one heartbeat's round at most
ASK_AT_ONCE = 50


def new_slots() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The slots' bytes, the first sample each holds (-1: free), when each was asked for."""
    return (np.zeros((SLOTS, SLOT_BYTES), np.uint8), np.full(SLOTS, -1, np.int64),
            np.zeros(SLOTS, np.int64))  # fmt: skip


@njit(cache=True, nogil=True)
def _heartbeat(out, box, session, key, scratch, md_len) -> int:
    if box[SB.stopping] or box[SB.hung]:
        flags, job = P.FL_ESTOP, 0
    elif box[SB.run_id] > 0:
        flags, job = P.FL_ENABLE | P.FL_RUN, int(box[SB.run_id])
    else:
        flags, job = 0, 0  # a disable: the safe state, latches reset
    box[SB.beats] += 1
    write_header(out, P.HEARTBEAT, session, int(box[SB.beats]))
    out[12:16].view(np.uint32)[0] = flags
    out[16:20].view(np.uint32)[0] = job
    out[20:24].view(np.uint32)[0] = int(box[SB.top])
    out[24:28].view(np.uint32)[0] = 0
    return seal(out, HEARTBEAT_BODY, key, scratch, md_len)


@njit(cache=True, nogil=True)
def _ask_missing(fd, out, box, slot_k0, asked, t, cfg, session, key, scratch, md_len) -> None:
    """RESEND the frames between the run's cursor and the newest that have not come."""
    top, said = int(box[SB.top]), 0
    k = int(box[SB.cursor])
    while k < top - T and said < ASK_AT_ONCE:
        slot = (k // T) % SLOTS
        if slot_k0[slot] != k:
            if k < top - HISTORY:
                box[SB.forgotten] = 1.0  # the device no longer has it: the run cannot go on
                box[SB.lost] += 1
                return
            if t - asked[slot] > cfg[SC.ask_again_ns]:
                write_header(out, P.RESEND, session, k)
                out[12:16].view(np.uint32)[0] = 1
                send(fd, out, seal(out, RESEND_BODY, key, scratch, md_len))
                asked[slot] = t
                said += 1
        k += T


@njit(cache=True, nogil=True)
def _telemetry(buf, n, box, slots, slot_k0, t) -> None:
    k0 = u32(buf, 8)
    top = int(box[SB.top])
    if k0 % T or k0 > top + HISTORY:
        box[SB.foreign] += 1
        return
    slot = (k0 // T) % SLOTS
    if k0 < box[SB.cursor] or slot_k0[slot] == k0:
        box[SB.duplicates] += 1
        return
    if slot_k0[slot] >= 0:  # still holds a frame the run has not taken
        box[SB.overflow] = 1.0
        return
    if k0 < top:
        box[SB.reordered] += 1  # it fills a gap (resent, or overtaken)
    slots[slot, :n] = buf[:n]
    slot_k0[slot] = k0  # last: the run takes the slot once this is set
    count = min(u32(buf, HEADER_SIZE), T)
    box[SB.late], box[SB.ignored] = u32(buf, HEADER_SIZE + 4), u32(buf, HEADER_SIZE + 8)
    if k0 + T > top:
        box[SB.top] = k0 + T
        if count:
            box[SB.status] = u32(buf, SAMPLES_AT + (count - 1) * P.SAMPLE_SIZE + S_STATUS)
    box[SB.last_rx_ns] = t
    if not box[SB.has_y0] and count:
        box[SB.y0] = buf[SAMPLES_AT + S_Y : SAMPLES_AT + S_Y + 8].view(np.float64)[0]
        box[SB.has_y0] = 1.0
    if (box[SB.stopping] or box[SB.hung]) and box[SB.ack_k] < 0:
        for i in range(count):
            status = u32(buf, SAMPLES_AT + i * P.SAMPLE_SIZE + S_STATUS)
            if status & P.ST_ESTOP and not status & P.ST_ENABLED:
                box[SB.ack_k] = k0 + i
                break


@njit(cache=True, nogil=True)
def supervise(fd, key, cfg, box, slots, slot_k0, asked) -> None:
    """Supervise the session until ``box[quit]``: see the module's docstring. The socket
    ``fd`` is connected to the device and blocks in ``recv`` for about a millisecond."""
    buf, out = np.zeros(2048, np.uint8), np.zeros(64, np.uint8)
    scratch, md_len, ts = np.zeros(64, np.uint8), np.zeros(1, np.uint32), np.zeros(2, np.int64)
    session = np.uint32(cfg[SC.session])
    t = now_ns(ts)
    box[SB.last_rx_ns] = t
    next_beat = t
    while not box[SB.quit]:
        got = receive(fd, buf, True)
        t = now_ns(ts)
        if got > 0:
            if valid(buf, got, P.TELEMETRY, TELEMETRY_BODY, session, key, scratch, md_len):
                _telemetry(buf, got, box, slots, slot_k0, t)
            elif valid(buf, got, P.JOB_READY, READY_BODY, session, key, scratch, md_len):
                box[SB.ready_state] = u32(buf, 12)
                box[SB.ready_detail] = u32(buf, 16)
                box[SB.ready_job] = u32(buf, 8)
                box[SB.last_rx_ns] = t
            else:
                box[SB.foreign] += 1
        if t - box[SB.pet_ns] > cfg[SC.pet_timeout_ns] and not box[SB.hung]:
            box[SB.stop_from], box[SB.hung], box[SB.beat_now] = box[SB.top], 1.0, 1.0
        if t >= next_beat or box[SB.beat_now]:
            box[SB.beat_now] = 0.0
            send(fd, out, _heartbeat(out, box, session, key, scratch, md_len))
            _ask_missing(fd, out, box, slot_k0, asked, t, cfg, session, key, scratch, md_len)
            next_beat = t + cfg[SC.beat_ns]
        if not box[SB.lost_ms] and t - box[SB.last_rx_ns] > cfg[SC.timeout_ns]:
            box[SB.lost_ms] = (t - box[SB.last_rx_ns]) / 1e6
