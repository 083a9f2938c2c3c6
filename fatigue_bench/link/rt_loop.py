"""The host's real-time loop: receive a sensor frame, run the controller step, answer it.

:func:`session_loop` runs for a whole session in compiled code, without the interpreter
(numba, ``nogil``): the C library's ``recv`` and ``send``, the controller step, the
record, the safety checks and the MAC. Its timing does not depend on the interpreter's
scheduling, on the garbage collector or on the other threads of the run (the progress
display, the journal). The interpreter talks to it through a mailbox
(:mod:`fatigue_bench.link.rt_layout`): it posts jobs (the rows of a cycle, of a homing
move) and says what to do between them (answer with disables, or hold the last row of
the last job under control); the loop reports its progress, its counts and why it
stopped.

What the loop trusts: only sensor frames of its session whose MAC holds; a frame whose
sample number is already known is a duplicate, one that comes after a later one is
reordered (neither is answered: the device has moved on), one that runs further ahead
than the time elapsed allows is foreign. A gap is a lost frame: its sample of the job
runs on the last sensed signals held (the device held its command too), and it counts.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..control.layout import R, S
from ..control.record import record_sample
from ..control.step import controller_step
from ..drive.limits import breach
from . import protocol as P
from .rt_layout import (
    LB,
    LC,
    QUIT,
    REST,
    STOP_ASKED,
    STOP_DEVICE,
    STOP_LINK_LOST,
    STOP_LOST,
    STOP_NOT_ARMED,
)
from .wire import (
    SENSOR_BODY,
    now_ns,
    read_sensor,
    receive,
    send,
    sleep_until,
    valid,
    write_command,
)

WINDOW = 100  # the frames over which the lost share is judged
# the loop sleeps until SPIN_NS before the next frame is due, then polls for it (a thread
# woken by the frame itself can take hundreds of us to run on a virtual machine's idle
# CPU), for at most SPIN_NS + LATE_NS; a later frame is waited for in recv()
SPIN_NS, LATE_NS = 300_000, 300_000
# the earliest arrival of sample k tells when the device sends (arrival - k T); it may
# creep later by this much per frame (a device clock 50 ppm slow)
DRIFT_NS = 50.0
#: status bits that end a run once the device has reported itself enabled
STOP_BITS = P.ST_ESTOP | P.ST_WATCHDOG | P.ST_FAULT | P.ST_SUPPLY_LOW


@njit(cache=True, nogil=True)
def _stop(box, code: int, k: int, value: float, status: int) -> None:
    box[LB.stop], box[LB.stop_k], box[LB.stop_value], box[LB.stop_status] = code, k, value, status
    box[LB.stop_ack] = -1.0  # until the device acknowledges it


@njit(cache=True, nogil=True)
def _start_job(box, head) -> None:
    for f in (LB.foreign, LB.duplicates, LB.reordered, LB.lost):
        box[f] = 0.0
    box[LB.late_start], box[LB.ignored_start] = head[2], head[3]
    box[LB.job_k] = 0.0


@njit(cache=True, nogil=True)
def _finish_job(box, head, rows, n, rest, st, st_end) -> None:
    st_end[:] = st
    rest[:] = rows[n - 1]
    box[LB.late_end], box[LB.ignored_end] = head[2], head[3]
    box[LB.done_job] = box[LB.job]


@njit(cache=True, nogil=True)
def _classify(seq, expected, t, last_t, win, cfg, box, in_job, job_start) -> int:
    """How far ``seq`` runs ahead of the next expected sample (0: it is the one), or -1
    when the frame is not to be answered (a duplicate, a reordered or a foreign one)."""
    if expected < 0:
        return 0
    if seq < expected:
        if expected - seq <= WINDOW and win[seq % WINDOW] == 1:
            win[seq % WINDOW] = 0  # it came after all, too late to be answered
            box[LB.reordered] += 1
            if in_job and seq >= job_start:
                box[LB.lost] -= 1
        else:
            box[LB.duplicates] += 1
        return -1
    gap = seq - expected
    if gap > (t - last_t) / cfg[LC.period_ns] + cfg[LC.jump_slack]:
        box[LB.foreign] += 1  # further ahead than the time elapsed allows
        return -1
    return gap


@njit(cache=True, nogil=True)
def _advance_window(win, expected, seq) -> int:
    """Mark the samples ``expected .. seq-1`` missing and ``seq`` received; the count of
    missing ones in the window."""
    if expected >= 0:
        if seq - expected >= WINDOW:
            win[:] = 1
        else:
            for j in range(expected, seq):
                win[j % WINDOW] = 1
    win[seq % WINDOW] = 0
    return int(win.sum())


@njit(cache=True, nogil=True)
def next_frame(fd, buf, ts, due: float) -> int:
    """The next datagram (its size, < 0 when none came): at once if one waits, else by
    polling from SPIN_NS before it is ``due`` (ns) until LATE_NS after, else in recv()."""
    got = receive(fd, buf, False)
    if got >= 0 or due <= 0:
        return got if got >= 0 else receive(fd, buf, True)
    now = now_ns(ts)
    if now < due - SPIN_NS:
        sleep_until(ts, int(due - SPIN_NS))
    while now_ns(ts) < due + LATE_NS:
        got = receive(fd, buf, False)
        if got >= 0:
            return got
    return receive(fd, buf, True)


@njit(cache=True, nogil=True)
def session_loop(fd, key, cfg, box, rows, rest, record, arrivals, st, st_end, c, p_nom) -> None:
    """Serve the device until asked to quit or a stop: see the module's docstring.

    Long because it is the one real-time loop of the host: receive, trust, count, run the
    job's sample, check and answer, in the order the period runs them; split further,
    the state it carries from frame to frame would be scattered over functions."""
    buf, out = np.zeros(512, np.uint8), np.zeros(128, np.uint8)
    scratch, md_len, ts = np.zeros(64, np.uint8), np.zeros(1, np.uint32), np.zeros(2, np.int64)
    head, meas, held = np.zeros(4, np.int64), np.zeros(4), np.zeros(4)
    win = np.zeros(WINDOW, np.uint8)
    session = np.uint32(cfg[LC.session])
    expected, last_t = -1, now_ns(ts)
    in_job, k, n, job_start = False, 0, 0, 0
    enabling, armed = 0, False
    stopping, stop_seq = False, 0
    base = 0.0  # when the device sends sample 0, on this clock (ns): from the arrivals
    while True:
        due = base + (expected * cfg[LC.period_ns]) if expected >= 0 else 0.0
        got = next_frame(fd, buf, ts, due)
        t = now_ns(ts)
        if got < 0:  # the socket's timeout: nothing came
            quit_now = box[LB.mode] == QUIT and not stopping
            if t - last_t > cfg[LC.timeout_ns] or quit_now:
                if not stopping:
                    code = STOP_ASKED if quit_now else STOP_LINK_LOST
                    _stop(box, code, k if in_job else -1, (t - last_t) / 1e6, 0)
                seq = max(expected, 0)
                m = write_command(out, session, seq, P.FL_ESTOP, 0.0, key, scratch, md_len)
                send(fd, out, m)  # say it, whether anyone hears
                break
            continue
        if not valid(buf, got, P.SENSOR, SENSOR_BODY, session, key, scratch, md_len):
            box[LB.foreign] += 1
            continue
        read_sensor(buf, meas, head)
        seq = head[0]
        gap = _classify(seq, expected, t, last_t, win, cfg, box, in_job, job_start)
        if gap < 0:
            continue
        lost_now = _advance_window(win, expected, seq)
        sent_at = t - seq * cfg[LC.period_ns]
        base = sent_at if expected < 0 else min(base + DRIFT_NS, sent_at)
        expected, last_t = seq + 1, t
        box[LB.frames] += 1
        box[LB.seq], box[LB.y], box[LB.status] = seq, meas[0], head[1]
        if stopping:  # repeat the stop until the device says it is in its safe state
            if head[1] & P.ST_ESTOP and not head[1] & P.ST_ENABLED:
                box[LB.stop_ack] = seq - stop_seq
                break
            if seq - stop_seq > cfg[LC.ack_frames]:
                box[LB.stop_ack] = -1.0
                break
            send(fd, out, write_command(out, session, seq, P.FL_ESTOP, 0.0, key, scratch, md_len))
            continue
        # the samples of the job that never came run on the signals held
        if in_job:
            for _ in range(gap):
                if k == n:
                    break
                u = controller_step(st, held, rows[k], c, p_nom)
                record_sample(record[k], held, u, st, c)
                arrivals[k] = 0
                box[LB.lost] += 1
                k += 1
            if k == n:
                _finish_job(box, head, rows, n, rest, st, st_end)
                in_job = False
        if box[LB.mode] == QUIT:
            _stop(box, STOP_ASKED, k if in_job else -1, 0.0, head[1])
            in_job = False
            stopping, stop_seq = True, seq
            send(fd, out, write_command(out, session, seq, P.FL_ESTOP, 0.0, key, scratch, md_len))
            continue
        if not in_job and box[LB.job] > box[LB.done_job]:
            in_job, k, n, job_start = True, 0, int(box[LB.job_n]), seq
            _start_job(box, head)
        if not in_job and box[LB.mode] != REST:  # idle: the device waits in its safe state
            send(fd, out, write_command(out, session, seq, 0, 0.0, key, scratch, md_len))
            enabling, armed = 0, False
            held[:] = meas
            continue
        if enabling == 0:  # the bench is enabled from now on: losses count from here
            win[:] = 0
            lost_now = 0
        row = rows[k] if in_job else rest
        u = controller_step(st, meas, row, c, p_nom)
        if in_job:
            record_sample(record[k], meas, u, st, c)
            arrivals[k] = t
        enabling += 1
        armed = armed or (head[1] & P.ST_ENABLED) != 0
        code, value = 0, 0.0
        if armed and head[1] & STOP_BITS:
            code, value = STOP_DEVICE, float(head[1])
        elif not armed and enabling > cfg[LC.arm_frames]:
            code, value = STOP_NOT_ARMED, float(head[1])
        if code == 0:
            code, value = breach(cfg[LC.position_min :], meas, row[R.y_d], st[S.mode] < 0.5)
        if code == 0 and lost_now > cfg[LC.max_lost_fraction] * WINDOW:
            code, value = STOP_LOST, lost_now / WINDOW
        if code:
            _stop(box, code, k if in_job else -1, value, head[1])
            if in_job:
                box[LB.done_job] = box[LB.job]
                in_job = False
            stopping, stop_seq = True, seq
            send(fd, out, write_command(out, session, seq, P.FL_ESTOP, 0.0, key, scratch, md_len))
            continue
        send(fd, out, write_command(out, session, seq, P.FL_ENABLE, u, key, scratch, md_len))
        held[:] = meas
        if in_job:
            k += 1
            box[LB.job_k] = k
            if k == n:
                _finish_job(box, head, rows, n, rest, st, st_end)
                in_job = False
    box[LB.stopped] = 1.0
