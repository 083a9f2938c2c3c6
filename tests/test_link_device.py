"""Device-executed sessions: the device runs the shared controller step from jobs sent ahead.

Frame by frame first (the job's assembly and checks, the device's rules, the host's
replay), then against the real emulator in real time.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.control.record import REC
from fatigue_bench.control.step import controller_step
from fatigue_bench.drive.limits import limit_values
from fatigue_bench.emulator.device import DeviceSession
from fatigue_bench.link import protocol as P
from fatigue_bench.link.job import INCOMPLETE, READY, REFUSED, Job, JobAssembly
from fatigue_bench.link.replay import replay
from fatigue_bench.link.rt_layout import STOP_POSITION

from .support.cli import cli, start
from .support.link_client import RawClient

LINK = str(Path(__file__).parent / "data" / "link-quick.yaml")
HOST, INTRUDER = ("127.0.0.1", 40000), ("127.0.0.1", 40001)


@pytest.fixture(scope="module")
def ctl():
    return assembly.controller(load_checked(LINK))


def a_job(ctl, rows=None, take_state=True):
    rows = ctl.refs[:50] if rows is None else rows
    return Job(limit_values(load_checked(LINK).safety), ctl.c, ctl.p_nom, ctl.st, rows, take_state)


def test_a_job_is_assembled_from_its_chunks_in_any_order_and_checked(ctl):
    job = a_job(ctl, ctl.refs)  # a whole cycle: 3500 rows
    link = P.Link(None)
    frames = job.frames(link, 7, 3)
    assert len(frames) == -(-job.words.size // P.JOB_WORDS) and len(frames[0]) < 1472
    asm = JobAssembly(3)
    order = np.random.default_rng(1).permutation(len(frames))
    missing = int(order[-1])
    for i in order[:-1]:
        asm.add(*link.unpack(frames[i]).payload[:2], np.asarray(link.unpack(frames[i]).payload[3:]))
    state, first, _ = asm.check(job.commit())
    assert state == INCOMPLETE and first == missing * P.JOB_WORDS
    f = link.unpack(frames[missing])
    asm.add(f.payload[0], f.payload[1], np.asarray(f.payload[3:]))
    state, _, got = asm.check(job.commit())
    assert state == READY and np.array_equal(got.rows, ctl.refs) and np.array_equal(got.c, ctl.c)
    bad_crc = (*job.commit()[:1], job.commit()[1] ^ 1, *job.commit()[2:])
    assert asm.check(bad_crc)[:2] == (REFUSED, 2)
    other_step = (*job.commit()[:7], job.commit()[7] ^ 1, job.commit()[8])
    assert asm.check(other_step)[:2] == (REFUSED, 3)
    bad_sizes = (*job.commit()[:2], job.commit()[2] + 1, *job.commit()[3:])
    assert asm.check(bad_sizes)[:2] == (REFUSED, 1)


class Device:
    """A DeviceSession in a device-executed session, driven period by period."""

    def __init__(self, heartbeat=100, key=None):
        self.shared = P.Link(key)
        self.dev = DeviceSession(self.shared, u_max=10.0, period_us=1000,
                                 heartbeat_periods=heartbeat)  # fmt: skip
        ch = self.shared.unpack(self.dev.receive(self._hello(0), HOST, 0))
        w = self.shared.unpack(self.dev.receive(self._hello(ch.payload[4]), HOST, 0))
        assert w.payload[1] & P.CAP_EXECUTE and self.dev.executes
        self.s = w.session
        self.link = self.shared.for_session(5, ch.payload[4], w.session)
        self.beats = 0

    def _hello(self, cookie):
        return self.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_DEVICE, 0, 5, cookie)

    def send(self, data, addr=HOST):
        reply = self.dev.receive(data, addr, 0)
        return None if reply is None else self.link.unpack(reply)

    def load(self, job, job_id=1, addr=HOST):
        for f in job.frames(self.link, self.s, job_id):
            self.send(f, addr)
        return self.send(self.link.pack(P.JOB_COMMIT, self.s, job_id, *job.commit()), addr)

    def heartbeat(self, job_id=1, flags=P.FL_ENABLE | P.FL_RUN, session=None, seen=None):
        """A heartbeat as the host sends it: the next counter, the newest sample sent."""
        self.beats += 1
        seen = self.dev.telemetry.k if seen is None else seen
        s = self.s if session is None else session
        return self.link.pack(P.HEARTBEAT, s, self.beats, flags, job_id, seen, 0)

    def beat(self, job_id=1, flags=P.FL_ENABLE | P.FL_RUN, addr=HOST, session=None, seen=None):
        self.send(self.heartbeat(job_id, flags, session, seen), addr)

    def period(self, meas):
        out = self.dev.execute(meas)
        self.dev.telemetry.add(self.dev.status, *out, 0, meas, self.dev.u)
        self.dev.end_period()
        return out


MEAS = np.array([-0.227, 3.0e5, 3.0e5, 0.0])


def test_the_device_runs_the_job_with_the_shared_step_then_holds_its_last_row(ctl):
    d, job = Device(), a_job(ctl)
    assert d.load(job).payload == (READY, 0)
    assert d.period(MEAS) == (0, -1) and d.dev.u == 0.0  # committed, not started
    d.beat()
    st = ctl.st.copy()
    for k in range(50):
        assert d.period(MEAS) == (1, k)
        assert d.dev.u == controller_step(st, MEAS.copy(), ctl.refs[k], ctl.c, ctl.p_nom)
    assert d.period(MEAS) == (1, -1)  # holding on the last row
    assert d.dev.status & P.ST_ENABLED


def test_an_intruder_cannot_load_start_or_stop_a_device_executed_job(ctl):
    d, job = Device(), a_job(ctl)
    assert d.load(job, addr=INTRUDER) is None  # not the session's host
    d.beat(addr=INTRUDER)
    d.beat(session=d.s ^ 1)
    assert d.period(MEAS) == (0, -1) and d.dev.counters.foreign > 0
    d.load(job)
    d.beat()
    d.period(MEAS)
    d.beat(flags=P.FL_ESTOP, addr=INTRUDER)
    assert d.period(MEAS)[0] == 1 and d.dev.status & P.ST_ENABLED


def test_a_stop_a_lost_heartbeat_and_a_breached_limit_each_halt_the_device(ctl):
    d = Device(heartbeat=10)
    d.load(a_job(ctl))
    d.beat()
    d.period(MEAS)
    d.beat(job_id=999_999, flags=P.FL_ESTOP)  # any number
    assert d.period(MEAS) == (0, -1) and d.dev.status & P.ST_ESTOP and d.dev.u == 0.0
    d = Device(heartbeat=10)
    d.load(a_job(ctl))
    d.beat()
    for _ in range(12):
        d.period(MEAS)
    assert d.dev.status & P.ST_WATCHDOG and not d.dev.status & P.ST_ENABLED
    d = Device()
    d.load(a_job(ctl))
    d.beat()
    d.period(MEAS)
    out_of_window = np.array([0.249, 3e5, 3e5, 0.0])
    assert d.period(out_of_window) == (1, 1)
    assert d.dev.status & P.ST_LIMIT and d.dev.u == 0.0 and d.period(MEAS) == (0, -1)


def test_the_hosts_replay_finds_a_device_that_does_not_run_the_shared_step(ctl):
    n = 40
    meas = np.tile(MEAS, (n, 1))
    u_dev, st = np.zeros(n), ctl.st.copy()
    for k in range(n):
        u_dev[k] = controller_step(st, meas[k].copy(), ctl.refs[k], ctl.c, ctl.p_nom)
    cfg = limit_values(load_checked(LINK).safety)
    rec = np.zeros((n, REC.size))
    rows, row = ctl.refs[:n], np.arange(n)

    def again():  # from the job's first state, every time
        return replay(meas, u_dev, row, rows, rows[-1], ctl.st.copy(), ctl.c, ctl.p_nom, cfg, rec)

    assert again() == (n, 0, 0.0)
    assert np.allclose(rec[:, REC.index.u_v], u_dev)
    u_dev[17] += 1e-3
    assert again()[:2] == (17, -1)
    meas[30, 0] = 0.3
    assert again()[:2] == (17, -1)  # the first thing wrong
    u_dev[17] -= 1e-3
    assert again()[:2] == (30, STOP_POSITION)


# --- against the emulator in real time ------------------------------------------------
def start_emulator(*args, env=None):
    proc = start("emulate", LINK, "--listen", "127.0.0.1:0", *args, env=env)
    line = proc.stdout.readline()
    assert line.startswith("listening on"), proc.stderr.read()
    return proc, int(line.rsplit(":", 1)[1])


def run_device(port, out, *extra, profile=LINK, env=None):
    plant = f"udp://127.0.0.1:{port}?executes=device"
    return cli("run", profile, "--plant", plant, "--out", str(out), "--no-report", *extra, env=env)


def test_a_device_executed_cycle_holds_the_papers_figures_through_loss_and_an_intruder(tmp_path):
    """20 % of the telemetry frames lost (asked for again), and a third party sending
    HELLOs and run/stop commands throughout: the cycle is the host's, and complete."""
    proc, port = start_emulator("--loss", "0.2")
    stop = threading.Event()

    def intrude() -> None:
        c = RawClient(port)
        c.wait_for_a_host(stop)
        c.sock.setblocking(False)
        while not stop.is_set():
            c.say_hello_and_leave(11, P.MODE_DEVICE)
            for seq in range(1, 50):
                flags = P.FL_ESTOP if seq % 2 else P.FL_RUN | P.FL_ENABLE
                c.sock.send(c.link.pack(P.HEARTBEAT, seq * 7919, seq, flags, seq, 0, 0))
            time.sleep(0.002)
        c.close()

    t = threading.Thread(target=intrude, daemon=True)
    try:
        t.start()
        r = run_device(port, tmp_path / "rt", "--cycles", "1")
        stop.set()
        t.join(timeout=10)
        assert r.returncode == 0, r.stdout + r.stderr
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    row = pd.read_parquet(tmp_path / "rt" / "cycles.parquet").iloc[0]
    assert row.pos_mae_mm < 1.6 and row.u_sat_frac == 0.0 and row.force_max_err_n < 14.0
    assert row.lost_frames == 0 and row.late_commands == 0 and row.reordered_frames > 10
    man = json.loads((tmp_path / "rt" / "manifest.json").read_text())
    assert man["sessions"][0]["executes"] == "device"


def test_a_device_executed_run_stops_on_the_devices_own_limit_check_with_the_data_kept(tmp_path):
    """On a keyed link: the job, the heartbeats, the telemetry all carry their MAC."""
    prof = tmp_path / "p.yaml"
    prof.write_text(f"extends: {LINK}\nname: fault\nsafety: {{max_pressure_pa: 4.6e5}}\n")
    env = {P.KEY_ENV: "a lab's shared key, 32 bytes long"}
    proc, port = start_emulator(env=env)
    try:
        r = run_device(port, tmp_path / "rt", "--quiet", profile=str(prof), env=env)
        assert r.returncode == 3, r.stdout + r.stderr
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    man = json.loads((tmp_path / "rt" / "manifest.json").read_text())
    assert man["status"] == "aborted" and "chamber pressure" in man["reason"], man["reason"]
    assert man["sessions"][0]["keyed"] is True
    partial = list((tmp_path / "rt" / "traces").glob("cycle-*-partial.parquet"))
    if "homing" in man["reason"]:  # before the first cycle: nothing of a cycle to keep
        assert man["completed_cycles"] == 0 and not partial
    else:  # the cycle cut short is kept up to the breach (none of it when at its sample 0:
        # a slow upload leaves the bench holding the rest row that long, and it can breach)
        sample = int(man["reason"].split("sample ")[1].split(":")[0])
        kept = len(pd.read_parquet(partial[0])) if partial else 0
        assert len(partial) <= 1 and kept == sample
    assert "acknowledged the emergency stop 0 period(s)" in man["reason"]  # it stopped itself


def test_a_wrong_link_option_is_a_clear_error(tmp_path):
    r = cli("run", LINK, "--plant", "udp://127.0.0.1:9?executes=gpu", "--out", str(tmp_path))
    assert r.returncode == 2 and "?executes=device" in r.stderr and "Traceback" not in r.stderr


def test_a_host_killed_mid_cycle_leaves_the_device_in_its_safe_state(tmp_path):
    """kill -9 of the host while the device runs its cycle: no stop is ever said, and the
    device's heartbeat watchdog must end the motion by itself."""
    proc, port = start_emulator("--heartbeat-periods", "50")
    try:
        plant = f"udp://127.0.0.1:{port}?executes=device"
        host = start("run", LINK, "--plant", plant, "--out", str(tmp_path / "rt"), "--no-report")
        deadline = time.time() + 120
        while not (tmp_path / "rt" / "manifest.json").exists() and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(4.0)  # homed (about 2 s), well into the first cycle
        assert host.poll() is None, host.communicate()
        host.kill()
        host.communicate(timeout=30)
        time.sleep(1.5)  # the device's session ends 1000 periods after its host fell silent
        c = RawClient(port)
        assert c.hello()
        frames = [c.sensor() for _ in range(200)]
        c.bye()
        c.close()
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    assert frames[0].status & P.ST_WATCHDOG and not frames[0].status & P.ST_ENABLED
    y = np.array([f.y_m for f in frames])
    assert np.ptp(y) < 1e-4  # at rest: the valves are shut, the carriage stopped
