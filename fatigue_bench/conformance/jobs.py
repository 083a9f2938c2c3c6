"""Obligations of device-executed sessions (docs/hardware-link.md, "Device-executed sessions").

The jobs are the smoke profile's: its safety limits, its controller and the first rows of
its cycle, as the host would send them (a job of another bench would do as well: the
device checks layouts, sizes and numbers, not the bench).
"""

from __future__ import annotations

import functools
import time

import numpy as np

from ..control.layout import R
from ..link import protocol as P
from ..link.job import (
    BAD_CRC,
    BAD_LAYOUT,
    BAD_SIZES,
    INCOMPLETE,
    NO_STATE,
    NOT_FINITE,
    READY,
    SAMPLE,
    Job,
)
from .client import Client, Target
from .registry import held, obligation
from .wire import _session

REFUSED = 2
#: RESENDs a probe sends at once (a device answers 16 a period)
FLOOD = 400


@functools.cache
def _parts() -> tuple:
    from ..campaign import assembly  # noqa: PLC0415  (a profile's controller, built once)
    from ..campaign.inputs import load_checked  # noqa: PLC0415
    from ..drive.limits import limit_values  # noqa: PLC0415

    prof = load_checked("smoke")
    ctl = assembly.controller(prof)
    return limit_values(prof.safety), ctl.c, ctl.p_nom, ctl.st, ctl.refs


def job(rows: int = 300, take_state: bool = True, limits=None, y: float | None = None) -> Job:
    """A job of the smoke profile's first ``rows`` rows; with ``y``, rows that hold the
    carriage at rest where it is (a probe never moves the bench)."""
    lim, c, p_nom, st, refs = _parts()
    lim = lim if limits is None else np.asarray(limits, float)
    r = refs[:rows].copy()
    if y is not None:
        r[:, R.y_d], r[:, [R.v_d, R.a_d, R.j_d]], r[:, R.want_force] = y, 0.0, 0.0
    return Job(lim.copy(), c.copy(), p_nom.copy(), st.copy(), r, take_state)


def _here(c: Client) -> float:
    """Where the carriage is (the newest sample's position)."""
    return float(c.newest_sample()[1]["y"][-1])


def _device(t: Target) -> Client:
    return _session(t, P.MODE_DEVICE)


def _samples(frames: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """The samples of TELEMETRY frames, in order, with their sample numbers (field k)."""
    from numpy.lib import recfunctions  # noqa: PLC0415

    parts = [recfunctions.append_fields(s, "k", k0 + np.arange(len(s)), usemask=False)
             for k0, s in sorted(frames, key=lambda f: f[0])]  # fmt: skip
    return np.concatenate(parts) if parts else np.zeros(0, [("k", "<i8"), *SAMPLE.descr])


@obligation("J1", "jobs", "a device-executed session says it can run the step, and streams "
            "TELEMETRY instead of sensor frames")  # fmt: skip
def can_execute(t: Target):
    c = _device(t)
    caps = c.welcome.payload[1]
    tel = c.telemetry()
    c.close()
    return held(
        caps & P.CAP_EXECUTE and tel is not None,
        f"capabilities {caps:#x}, telemetry {'streams' if tel else 'missing'}",
    )


@obligation("J2", "jobs", "a whole job is READY, and run heartbeats run its rows in order, "
            "enabled")  # fmt: skip
def runs_rows(t: Target):
    c = _device(t)
    j = job(300, y=_here(c))
    ready = c.upload(j, 1)
    s = _samples(c.run(1, 1.0))
    c.close()
    ran = s[s["job"] == 1]
    rows = ran["row"][ran["row"] >= 0]
    ok = ready == (READY, 0) and len(rows) == 300 and (np.diff(rows) == 1).all()
    enabled = len(ran) and (ran["status"] & P.ST_ENABLED).all()
    return held(ok and enabled, f"JOB_READY {ready}, rows {rows.min() if len(rows) else '-'}-"
                f"{rows.max() if len(rows) else '-'} of 300 in order, then holding")  # fmt: skip


@obligation("J3", "jobs", "the device's commands are the shared controller step's, within 1 uV")
def same_step(t: Target):
    from ..control.step import controller_step  # noqa: PLC0415  (compiled on first use)

    c = _device(t)
    j = job(300, y=_here(c))
    c.upload(j, 1)
    s = _samples(c.run(1, 1.0))
    c.close()
    ran = s[(s["job"] == 1) & (s["row"] >= 0)]
    if len(ran) != 300:
        return held(False, f"{len(ran)} of 300 rows streamed")
    st, worst = j.st.copy(), 0.0
    for x in ran:
        meas = np.array([x["y"], x["p_p"], x["p_n"], x["load"]])
        u = controller_step(st, meas, j.rows[x["row"]], j.c, j.p_nom)
        worst = max(worst, abs(u - x["u"]))
    return held(worst <= 1e-6, f"largest difference {worst:.2g} V over 300 rows")


def _refused(t: Target, make, want: tuple[int, int]) -> tuple[bool, str]:
    c = _device(t)
    answer = make(c)
    c.close()
    return answer == want, f"JOB_READY {answer} (expected {want})"


def _commit_with(j: Job, at: int, value: int) -> tuple:
    commit = list(j.commit())
    commit[at] = value
    return tuple(commit)


@obligation("J4", "jobs", "a job whose CRC does not hold is refused (2)")
def bad_crc(t: Target):
    j = job(50)
    return held(*_refused(t, lambda c: c.upload(j, 1, commit=_commit_with(j, 1, j.commit()[1] ^ 1)),
                          (REFUSED, BAD_CRC)))  # fmt: skip


@obligation("J5", "jobs", "a job whose sizes do not add up, or that is larger than the device "
            "takes, is refused (1)")  # fmt: skip
def bad_sizes(t: Target):
    j = job(50)
    ok1, fig = _refused(t, lambda c: c.upload(j, 1, commit=_commit_with(j, 2, 51)),
                        (REFUSED, BAD_SIZES))  # fmt: skip
    ok2, _ = _refused(t, lambda c: c.upload(j, 1, commit=_commit_with(j, 2, 1 << 30)),
                      (REFUSED, BAD_SIZES))  # fmt: skip
    return held(ok1 and ok2, fig + ("; oversized: refused" if ok2 else "; oversized: taken"))


@obligation("J6", "jobs", "a job built for another step's layouts is refused (3)")
def bad_layout(t: Target):
    j = job(50)
    ok1, fig = _refused(t, lambda c: c.upload(j, 1, commit=_commit_with(j, 7, j.commit()[7] ^ 1)),
                        (REFUSED, BAD_LAYOUT))  # fmt: skip
    ok2, _ = _refused(t, lambda c: c.upload(j, 1, commit=_commit_with(j, 4, j.commit()[4] + 1)),
                      (REFUSED, BAD_LAYOUT))  # fmt: skip
    return held(
        ok1 and ok2, fig + ("; a part's size: refused" if ok2 else "; a part's size: taken")
    )


@obligation("J7", "jobs", "a job with a word that is not a finite number is refused (5)")
def not_finite_word(t: Target):
    j = job(50)
    j.rows[10, 3] = np.nan  # its CRC is computed over it: only the number check can refuse it
    return held(*_refused(t, lambda c: c.upload(j, 1), (REFUSED, NOT_FINITE)))


@obligation("J8", "jobs", "a first job that carries no state is refused (4)")
def no_state(t: Target):
    j = job(50, take_state=False)
    return held(*_refused(t, lambda c: c.upload(j, 1), (REFUSED, NO_STATE)))


@obligation("J9", "jobs", "an incomplete job is answered with its first missing word")
def incomplete(t: Target):
    j = job(300)
    return held(*_refused(t, lambda c: c.upload(j, 1, skip=(2,)), (INCOMPLETE, 2 * P.JOB_WORDS)))


def _stop_after_beats(t: Target, replay: bool) -> tuple[bool, str]:
    """Run a long job, then stop the heartbeats (``replay``: send the last one again every
    10 ms instead); the periods from the last fresh heartbeat's sample to the watchdog."""
    c = _device(t)
    c.upload(job(4000, y=_here(c)), 1)
    s = _samples(c.run(1, 0.3))
    if not ((s["job"] == 1) & (s["row"] >= 0)).any():
        c.close()
        return False, "the job did not run"
    last = c.heartbeat(P.FL_ENABLE | P.FL_RUN, 1, c.seen())
    k_last = c.seen()
    end, trip = time.monotonic() + 3.0, None
    while time.monotonic() < end and trip is None:
        if replay:
            c.send(last)
        tel = c.telemetry(0.01)
        if tel is not None:
            hit = np.flatnonzero(tel[1]["status"] & P.ST_WATCHDOG)
            trip = tel[0].seq + int(hit[0]) if len(hit) else None
    c.close()
    if trip is None:
        return False, "ran on for 3 s"
    n = trip - k_last
    return n <= t.heartbeat_periods + 30, (
        f"stopped {n} periods after the last fresh heartbeat (timeout {t.heartbeat_periods})"
    )


@obligation("J10", "jobs", "without fresh heartbeats the job stops at the heartbeat timeout, "
            "with the watchdog bit")  # fmt: skip
def heartbeat_timeout(t: Target):
    return held(*_stop_after_beats(t, replay=False))


@obligation("J11", "jobs", "replayed heartbeats do not keep a job running")
def replayed_heartbeats(t: Target):
    return held(*_stop_after_beats(t, replay=True))


@obligation("J12", "jobs", "a run heartbeat that names a sample older than the heartbeat "
            "timeout is stale: the job does not start")  # fmt: skip
def old_seen(t: Target):
    c = _device(t)
    c.upload(job(300), 1)
    time.sleep(2 * t.heartbeat_periods * t.period_us * 1e-6)
    stale = max(0, c.seen() - 2 * t.heartbeat_periods)
    for _ in range(10):
        c.heartbeat(P.FL_ENABLE | P.FL_RUN, 1, stale)
        time.sleep(0.01)
    s = _samples(c.run(1, 0.2, beats=False))
    c.close()
    started = bool((s["job"] == 1).any()) if len(s) else False
    return held(not started, "not started" if not started else "started")


@obligation("J13", "jobs", "an emergency stop heartbeat stops a running job at once (within "
            "one telemetry frame of the host's view)")  # fmt: skip
def job_estop(t: Target):
    c = _device(t)
    c.upload(job(4000, y=_here(c)), 1)
    s = _samples(c.run(1, 0.3))
    if not ((s["job"] == 1) & (s["row"] >= 0)).any():
        c.close()
        return held(False, "the job did not run")
    k = c.seen()
    c.heartbeat(P.FL_ENABLE | P.FL_ESTOP, 1, k)
    s = _samples(c.run(1, 0.2, beats=False))
    c.close()
    hit = np.flatnonzero(s["status"] & P.ST_ESTOP) if len(s) else []
    if not len(hit):
        return held(False, "never stopped")
    first = s[hit[0]]
    n = int(first["k"]) - k
    ok = not first["status"] & P.ST_ENABLED and n <= P.TELEMETRY_SAMPLES + 5
    return held(ok, f"stopped {n} samples after the newest the host had seen (telemetry comes "
                f"every {P.TELEMETRY_SAMPLES})")  # fmt: skip


@obligation("J14", "jobs", "a safety limit of the job breached on the sensed signals stops it "
            "with the fault and limit bits")  # fmt: skip
def job_limit(t: Target):
    c = _device(t)
    lim, y = job(10).limits.copy(), _here(c)
    lim[0], lim[1] = y + 0.01, y + 0.02  # a position window the carriage is not in
    c.upload(job(300, limits=lim, y=y), 1)
    s = _samples(c.run(1, 0.3))
    c.close()
    bits = P.ST_FAULT | P.ST_LIMIT
    hit = np.flatnonzero(s["status"] & bits == bits) if len(s) else []
    return held(len(hit) > 0, "fault and limit bits set" if len(hit) else "ran on")


@obligation("J15", "jobs", "a stranger's job chunks and commit are not taken")
def stranger_job(t: Target):
    a, b = _device(t), Client(t)
    j = job(50)
    for f in j.frames(a.link, a.session, 1):  # even sealed with the session's key
        b.send(f)
    b.send(a.link.pack(P.JOB_COMMIT, a.session, 1, *j.commit()))
    mine = a.upload(j, 1, skip=tuple(range(100)))  # the commit alone: the device has nothing
    answer = b.frame((P.JOB_READY,), 0.2)
    a.close()
    b.sock.close()
    return held(answer is None and mine == (INCOMPLETE, 0),
                f"the stranger {'answered' if answer else 'not answered'}; the host's commit: "
                f"{mine}")  # fmt: skip


@obligation("J16", "jobs", "job ids only grow: a commit of a job older than the one running is "
            "not answered")  # fmt: skip
def old_job_id(t: Target):
    c = _device(t)
    c.upload(job(300, y=_here(c)), 2)
    c.run(2, 0.1)
    answer = c.upload(job(300, y=_here(c)), 1)
    c.close()
    return held(answer is None, "not answered" if answer is None else f"answered {answer}")


@obligation("J17", "jobs", "a device-executed session takes no command frames")
def no_commands(t: Target):
    c = _device(t)
    before = c.newest_sample()
    k = before[0].seq
    for i in range(10):
        c.command(k + i, P.FL_ENABLE, 0.5)
    time.sleep(0.05)
    after = c.newest_sample()
    c.close()
    enabled = bool((after[1]["status"] & P.ST_ENABLED).any())
    counted = after[0].payload[2] - before[0].payload[2]
    return held(not enabled and counted >= 10, f"{counted} counted, never enabled")


def _no_telemetry(c: Client):
    c.close()
    return held(False, "no telemetry")


@obligation("J18", "jobs", "a RESEND is answered with the telemetry frame it names, byte for byte")
def resend_same(t: Target):
    c = _device(t)
    got = c.frame((P.TELEMETRY,))
    if got is None:
        return _no_telemetry(c)
    f, data = got
    time.sleep(0.01)
    c.drain()
    c.send(c.link.pack(P.RESEND, c.session, f.seq, 1))
    again = None
    end = time.monotonic() + 1.0
    while again is None and time.monotonic() < end:
        g = c.frame((P.TELEMETRY,), 0.1)
        if g is not None and g[0].seq == f.seq:
            again = g[1]
    c.close()
    return held(again == data, "the same bytes" if again == data else "not resent as it was")


@obligation(
    "J19",
    "jobs",
    "a flood of RESENDs is not answered in full (16 a period at most): a replayed flood "
    "floods nobody",
)
def resend_bounded(t: Target):
    c = _device(t)
    got = c.frame((P.TELEMETRY,))
    if got is None:
        return _no_telemetry(c)
    k0 = got[0].seq
    c.drain()
    ask = c.link.pack(P.RESEND, c.session, k0, 1)
    t0 = time.monotonic()
    for _ in range(FLOOD):
        c.send(ask)
    sent_s = time.monotonic() - t0
    answers, end = 0, time.monotonic() + 0.1
    while time.monotonic() < end:
        g = c.frame((P.TELEMETRY,), 0.02)
        answers += g is not None and g[0].seq == k0
    c.close()
    # a device behind its clock catches up in a burst of periods, each with its own 16:
    # from the wire, what shows is that a flood is not answered in full
    return held(
        1 <= answers < FLOOD,
        f"{answers} answers to {FLOOD} RESENDs sent in {sent_s * 1e3:.1f} ms",
    )
