"""A hostile network, frame by frame: what an attacker with a packet capture can replay.

The attacker sees every frame and can send any datagram from any source address, the
host's included, but does not hold the key (docs/hardware-link.md, "Threat model").
Each probe here was first made against a running emulator; the real-time version of the
whole attack (a keyed device-executed campaign with everything replayed) is in
tests/test_link_replay.py.
"""

from __future__ import annotations

import threading
import zlib

import numpy as np
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.drive.limits import limit_values
from fatigue_bench.emulator.device import RESENDS_PER_PERIOD
from fatigue_bench.link import protocol as P
from fatigue_bench.link.host import stop_text
from fatigue_bench.link.job import (
    BAD_LAYOUT,
    BAD_SIZES,
    LIMITS,
    NOT_FINITE,
    READY,
    REFUSED,
    TAKE_STATE,
    Job,
    step_layout_id,
)
from fatigue_bench.link.rt_layout import BOX, LB, STOP_LINK_LOST

from .support.cli import cli
from .support.link_client import RawClient
from .test_link_device import LINK, MEAS, Device, start_emulator

KEY = b"a lab's shared key, 32 bytes long"


@pytest.fixture(scope="module")
def ctl():
    return assembly.controller(load_checked(LINK))


def a_job(ctl, n=50, rows=None):
    limits = limit_values(load_checked(LINK).safety)
    rows = ctl.refs[:n] if rows is None else rows
    return Job(limits, ctl.c, ctl.p_nom, ctl.st, rows, True)


def running(ctl, heartbeat=100):
    """A device running a job of 5000 periods at rest: the first row of the cycle held,
    so that the fixed measurement ``MEAS`` never strays from the reference (the job would
    stop on its own following-error limit once the cycle's move began)."""
    d = Device(heartbeat=heartbeat, key=KEY)
    rest = np.repeat(ctl.refs[:1], 5000, axis=0)
    assert d.load(a_job(ctl, rows=rest)).payload == (READY, 0)
    d.beat()
    return d


def test_a_replayed_heartbeat_does_not_keep_a_job_running_after_its_host_is_gone(ctl):
    """The issue's probe: the host falls silent at period 500; a heartbeat captured then
    is replayed from its address every 10 periods. The watchdog ends the job."""
    d = running(ctl)
    captured = None
    for k in range(500):
        if k % 10 == 0:
            captured = d.heartbeat()
            d.send(captured)
        assert d.period(MEAS)[0] == 1
    for k in range(400):
        if k % 10 == 0:
            d.send(captured)
        d.period(MEAS)
    assert d.dev.status & P.ST_WATCHDOG and not d.dev.status & P.ST_ENABLED
    assert d.dev.u == 0.0 and d.period(MEAS) == (0, -1)
    assert d.dev.counters.stale >= 39


@pytest.mark.parametrize("delay", [50, 150])
def test_a_heartbeat_held_back_counts_only_within_the_heartbeat_timeout(ctl, delay):
    """An attacker on the path holds every heartbeat back and delivers it ``delay``
    periods late (their counters still grow): within the timeout (100 periods) the job
    runs on; later than that, no heartbeat counts, and the device stops by itself. So
    after the host's last heartbeat a job runs two timeouts at most, however long the
    attacker held it."""
    d = running(ctl)
    in_transit: list[tuple[int, bytes]] = []
    for k in range(600):
        if k % 10 == 0 and k < 400:  # the host dies at period 400
            in_transit.append((k + delay, d.heartbeat()))
        while in_transit and in_transit[0][0] <= k:
            d.send(in_transit.pop(0)[1])
        d.period(MEAS)
        if k == 350:
            assert bool(d.dev.status & P.ST_ENABLED) == (delay < 100), delay
    assert d.dev.status & P.ST_WATCHDOG and not d.dev.status & P.ST_ENABLED
    assert (d.dev.counters.stale > 0) == (delay > 100)


@pytest.mark.parametrize("flags", [0, P.FL_ESTOP], ids=["disable", "emergency-stop"])
def test_a_replayed_stop_or_disable_does_not_stop_a_job(ctl, flags):
    d = running(ctl)
    d.period(MEAS)
    stop = d.heartbeat(flags=flags)  # captured on the wire, never delivered
    for k in range(200):
        if k % 10 == 0:
            d.beat()
        d.period(MEAS)
    for _ in range(5):
        d.send(stop)  # its counter is older than the beats that came since
        d.period(MEAS)
    assert d.dev.status & P.ST_ENABLED and not d.dev.status & P.ST_ESTOP
    d.beat(flags=flags)  # the host's own, fresh: obeyed at once
    assert not d.dev.status & P.ST_ENABLED and d.period(MEAS) == (0, -1)


def test_a_device_executed_session_takes_no_per_sample_command(ctl):
    d = running(ctl)
    d.send(d.link.command(d.s, P.Command(0, P.FL_ESTOP, 0.0)))
    d.period(MEAS)
    assert d.dev.status & P.ST_ENABLED and d.dev.counters.foreign == 1


def _commit_with(job, **parts):
    """The JOB_COMMIT of ``job`` with some sizes said otherwise (keys of its payload)."""
    names = ("words", "crc", "rows", "row", "constants", "model", "state", "layout", "flags")
    values = dict(zip(names, job.commit(), strict=True))
    values.update(parts)
    return tuple(values[n] for n in names)


def _refused(ctl, job, commit, words=None):
    d = Device(key=KEY)
    w = job.words if words is None else words
    for at in range(0, w.size, P.JOB_WORDS):
        part = w[at : at + P.JOB_WORDS]
        chunk = np.zeros(P.JOB_WORDS)
        chunk[: part.size] = part
        d.send(d.link.pack(P.JOB_DATA, d.s, 1, at, part.size, 0, *chunk))
    answer = d.send(d.link.pack(P.JOB_COMMIT, d.s, 1, *commit))
    d.beat()
    assert d.period(MEAS) == (0, -1) and d.dev.u == 0.0  # nothing runs
    return answer.payload


def test_a_job_whose_parts_add_up_but_do_not_match_the_layout_is_refused(ctl):
    """The issue's probes: 127 constants instead of 141 (the total kept by 14 more row
    words), a state of 0 words, a model of another size, a row of another size."""
    job = a_job(ctl)
    n_c = job.c.size
    assert _refused(ctl, job, _commit_with(job, constants=n_c - 14, rows=51)) == (
        REFUSED,
        BAD_LAYOUT,
    )
    st = job.st.size
    assert _refused(ctl, job, _commit_with(job, state=0, constants=n_c + st))[1] == BAD_LAYOUT
    assert _refused(ctl, job, _commit_with(job, model=0, constants=n_c + job.p_nom.size))[1] == (
        BAD_LAYOUT
    )
    assert _refused(ctl, job, _commit_with(job, row=7, rows=100))[1] == BAD_LAYOUT
    assert _refused(ctl, job, _commit_with(job, layout=step_layout_id() ^ 1))[1] == BAD_LAYOUT
    assert _refused(ctl, job, _commit_with(job, flags=TAKE_STATE | 8))[1] == BAD_LAYOUT
    assert _refused(ctl, job, _commit_with(job, rows=0, words=job.words.size - 700))[1] == (
        BAD_SIZES
    )


def test_a_job_with_a_word_that_is_not_a_number_is_refused(ctl):
    job = a_job(ctl)
    for at in (0, len(LIMITS) + 3, job.words.size - 1):  # a limit, a constant, a row
        w = job.words.copy()
        w[at] = np.nan
        bad = Job(
            *np.split(w, np.cumsum([len(LIMITS), job.c.size, job.p_nom.size, job.st.size]))[
                :4
            ],  # fmt: skip
            w[-job.rows.size :].reshape(job.rows.shape),
            True,
        )
        assert _refused(ctl, bad, bad.commit(), w) == (REFUSED, NOT_FINITE)


def test_replayed_chunks_and_commits_of_an_older_job_change_nothing(ctl):
    d = Device(key=KEY)
    first = a_job(ctl)
    old = first.frames(d.link, d.s, 1)
    old_commit = d.link.pack(P.JOB_COMMIT, d.s, 1, *first.commit())
    assert d.load(first).payload == (READY, 0)
    d.beat()
    d.period(MEAS)
    second = Job(first.limits, first.c, first.p_nom, first.st, ctl.refs[100:160], False)
    new = second.frames(d.link, d.s, 2)
    for i, frame in enumerate(new):  # the upload of job 2, the replays between
        d.send(frame)
        d.send(old[i % len(old)])
    d.send(old_commit)
    answer = d.send(d.link.pack(P.JOB_COMMIT, d.s, 2, *second.commit()))
    assert answer.payload == (READY, 0)
    assert d.send(old_commit).payload == (READY, 0)  # job 1 runs: it is said again
    for _ in range(60):
        d.period(MEAS)
    d.beat(job_id=2)
    assert d.period(MEAS) == (2, 0)
    assert d.send(old_commit) is None  # an older job than the one that runs: no answer
    assert d.dev.counters.stale >= len(old)


def test_a_replayed_flood_of_resends_is_answered_a_few_times_a_period(ctl):
    d = running(ctl)
    for _ in range(48):
        d.period(MEAS)
    ask = d.link.pack(P.RESEND, d.s, 0, 1)
    answered = sum(d.send(ask) is not None for _ in range(200))
    assert answered == RESENDS_PER_PERIOD
    d.period(MEAS)
    assert d.send(ask) is not None  # the next period answers again


def test_a_frame_of_another_session_of_the_same_host_does_not_hold(ctl):
    """Two sessions of one host, keyed: a heartbeat of the first, replayed into the
    second (its session id rewritten: the MAC was made with the first session's key)."""
    first, second = Device(key=KEY), Device(key=KEY)
    beat = bytearray(first.heartbeat())
    beat[4:8] = second.s.to_bytes(4, "little")
    second.load(a_job(ctl))
    second.send(bytes(beat))
    assert second.period(MEAS) == (0, -1) and second.dev.counters.foreign == 1


def test_replays_do_not_hold_a_session_open_for_a_host_that_has_gone(ctl):
    """Only fresh frames tell that the host is alive: a session whose host is gone ends
    after ``session_timeout`` periods however much of it is replayed, and the next host
    is welcomed."""
    d = running(ctl)
    d.dev.session_timeout = 300
    captured = []
    for k in range(100):
        if k % 10 == 0:
            captured.append(d.heartbeat())
            d.send(captured[-1])
        d.period(MEAS)
    ask = d.link.pack(P.RESEND, d.s, 0, 1)
    for k in range(400):  # the host is gone; its frames come back every period
        d.send(captured[k % len(captured)])
        d.send(ask)
        d.period(MEAS)
    assert not d.dev.open
    other = d.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, 77, 0)
    ch = d.shared.unpack(d.dev.receive(other, ("127.0.0.1", 40002), 500))
    assert ch.kind == P.CHALLENGE and not ch.payload[0] & P.CH_BUSY


# --- over the wire, against the running emulator ----------------------------------------
def test_a_malformed_job_over_the_wire_is_refused_and_the_emulator_lives_on(ctl):
    """The issue's probes, sent by a keyed host of its own session: a state of 0 words
    and 127 constants (the total kept), a word that is not a number. The device refuses
    each (it crashed with SIGSEGV, or applied -10 V), runs nothing, and serves on."""
    env = {P.KEY_ENV: KEY.decode()}
    proc, port = start_emulator(env=env)
    try:
        c = RawClient(port, key=KEY)
        assert c.hello(mode=P.MODE_DEVICE)
        job = a_job(ctl)
        n_c, st = job.c.size, job.st.size
        bad = {
            1: _commit_with(job, state=0, constants=n_c + st),
            2: _commit_with(job, constants=n_c - 14, rows=51),
        }
        for job_id, commit in bad.items():
            for f in job.frames(c.link, c.session, job_id):
                c.sock.send(f)
            c.sock.send(c.link.pack(P.JOB_COMMIT, c.session, job_id, *commit))
            assert _ready(c, job_id) == (REFUSED, BAD_LAYOUT)
        w = job.words.copy()
        w[len(LIMITS) + 2] = np.nan
        for at in range(0, w.size, P.JOB_WORDS):
            part = np.zeros(P.JOB_WORDS)
            part[: min(P.JOB_WORDS, w.size - at)] = w[at : at + P.JOB_WORDS]
            c.sock.send(c.link.pack(P.JOB_DATA, c.session, 3, at,
                                    min(P.JOB_WORDS, w.size - at), 0, *part))  # fmt: skip
        crc_ok = _commit_with(job, crc=zlib.crc32(w.astype("<f8").tobytes()))
        c.sock.send(c.link.pack(P.JOB_COMMIT, c.session, 3, *crc_ok))
        assert _ready(c, 3) == (REFUSED, NOT_FINITE)
        c.sock.send(c.link.pack(P.HEARTBEAT, c.session, 1, P.FL_ENABLE | P.FL_RUN, 1, 0, 0))
        c.bye()
        c.close()
        again = RawClient(port, key=KEY)
        assert again.hello(), "the emulator did not serve on"
        frames = [again.sensor() for _ in range(20)]
        again.bye()
        again.close()
        assert proc.poll() is None and not any(f.status & P.ST_ENABLED for f in frames)
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def _ready(c, job_id: int) -> tuple[int, int]:
    """The device's JOB_READY for ``job_id`` (the telemetry around it is passed over)."""
    c.sock.settimeout(5.0)
    while True:
        f = c.link.unpack(c.sock.recv(4096))
        if f.kind == P.JOB_READY and f.seq == job_id:
            return f.payload


def test_a_second_host_is_told_the_bench_serves_another_and_a_lost_device_run_says_telemetry(
    ctl, tmp_path
):
    """Words: a host refused because the device serves another is told so (it was told
    its key was wrong), and a device-executed run that loses its device says it heard
    no telemetry (it said no sensor frame)."""
    env = {P.KEY_ENV: KEY.decode()}
    proc, port = start_emulator(env=env)
    stop = threading.Event()

    def hold() -> None:  # a host that keeps its session: it answers every frame (disabled)
        while not stop.is_set():
            s = holder.latest_sensor()
            holder.command(s.seq, 0, 0.0)

    try:
        holder = RawClient(port, key=KEY)
        assert holder.hello()
        t = threading.Thread(target=hold, daemon=True)
        t.start()
        r = cli("run", LINK, "--plant", f"udp://127.0.0.1:{port}", "--out", str(tmp_path / "rt"),
                "--no-report", env=env, timeout=300)  # fmt: skip
        stop.set()
        t.join(timeout=10)
        holder.bye()
        holder.close()
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    assert r.returncode == 2, r.stdout + r.stderr
    assert f"the bench at 127.0.0.1:{port} serves another host" in r.stderr
    assert "key" not in r.stderr.split("serves another host")[1]
    box = np.zeros(BOX.size)
    box[LB.stop], box[LB.stop_value] = STOP_LINK_LOST, 205.0
    assert stop_text(box, load_checked(LINK).safety, "h:1", heard="telemetry") == (
        "no telemetry from h:1 for 205 ms"
    )
