"""The real-time path end to end over loopback: emulator and host, against the offline run,
and every probe of a third party or a careless colleague against the running emulator."""

from __future__ import annotations

import json
import signal
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.link import protocol as P

from .support.cli import ENV, cli, start, wait_rows
from .support.link_client import RawClient

#: subprocesses, real time or sweeps: not in the fast lane (pytest -m 'not slow')
pytestmark = pytest.mark.slow

#: smoke with a link timeout a shared machine holds (the file says why)
LINK = str(Path(__file__).parent / "data" / "link-quick.yaml")


@pytest.fixture()
def emulator():
    # a watchdog trip ends the run (the device went to its safe state); at the default
    # 20 periods a host that stopped answering between cycles (tens of ms while it
    # writes a cycle away) trips it, the few-ms stalls of a shared machine do not
    proc, port = start_emulator()
    yield proc, port
    proc.kill()
    proc.communicate(timeout=30)


def run(*args):
    return cli("run", *args)


def test_smoke_over_the_link_agrees_with_the_offline_run(emulator, tmp_path):
    _, port = emulator
    r = run(LINK, "--cycles", "2", "--plant", f"udp://127.0.0.1:{port}", "--out",
            str(tmp_path / "rt"), "--no-report")  # fmt: skip
    assert r.returncode in (0, 1), r.stdout + r.stderr
    print(r.stdout)  # the p99 jitter and the late commands, for the log
    assert "real-time link: p99 jitter" in r.stdout
    off = run(LINK, "--cycles", "2", "--out", str(tmp_path / "off"), "--no-report")
    assert off.returncode in (0, 1)
    rt = pd.read_parquet(tmp_path / "rt" / "cycles.parquet")
    sim = pd.read_parquet(tmp_path / "off" / "cycles.parquet")
    assert len(rt) == len(sim) == 2
    # stated tolerances: the sensor noise is drawn differently, late commands hold u
    for col, tol in (("pos_mae_mm", 0.15), ("force_mae_n", 0.2), ("pos_max_err_mm", 0.15)):
        rel = (rt[col] - sim[col]).abs() / sim[col]
        assert (rel < tol).all(), (col, rt[col].tolist(), sim[col].tolist())
    assert (rt.static_err_fwd_mm - sim.static_err_fwd_mm).abs().max() < 0.2
    assert (rt.static_err_bwd_mm - sim.static_err_bwd_mm).abs().max() < 0.2
    for col in LINK_COLUMNS:
        assert rt[col].notna().all() and sim[col].isna().all()
    assert (rt[["foreign_frames", "duplicate_frames", "reordered_frames"]] == 0).all().all()
    man = json.loads((tmp_path / "rt" / "manifest.json").read_text())
    assert man["plant"] == f"udp://127.0.0.1:{port}"


def test_lost_link_aborts_with_exit_3_and_keeps_the_data(emulator, tmp_path):
    proc, port = emulator
    out = tmp_path / "rt"
    p = start(
        "run",
        LINK,
        "--cycles",
        "5",
        "--plant",
        f"udp://127.0.0.1:{port}",
        "--out",
        str(out),
        "--quiet",
        "--no-report",
    )
    wait_rows(out / "cycles.csv", 1, p)
    proc.kill()  # the emulator dies mid-cycle
    stdout, _ = p.communicate(timeout=60)
    assert p.returncode == 3 and "LinkLost" in stdout and "--resume" in stdout
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "aborted" and "no sensor frame" in man["reason"]
    assert man["completed_cycles"] >= 1


def test_interrupted_link_run_resumes_on_the_same_bench(emulator, tmp_path):
    """Ctrl-C on a bench run, then the printed resume command, against the same device."""
    _, port = emulator
    out = tmp_path / "rt"
    p = start(
        "run",
        LINK,
        "--plant",
        f"udp://127.0.0.1:{port}",
        "--out",
        str(out),
        "--quiet",
        "--no-report",
    )
    wait_rows(out / "cycles.csv", 1, p)
    p.send_signal(signal.SIGINT)
    stdout, _ = p.communicate(timeout=60)
    assert p.returncode == 3, stdout
    resume = stdout.split("resume with:")[1].split()  # fatigue-bench run --resume DIR
    assert resume[:3] == ["fatigue-bench", "run", "--resume"]
    # the printed command, as given: the run goes on on its own plant, the same device
    r = run(*resume[2:], "--no-report")
    assert r.returncode in (0, 1), r.stdout + r.stderr
    man = json.loads((out / "manifest.json").read_text())
    assert man["completed_cycles"] == 3 and man["status"] in ("completed", "failed-acceptance")
    assert [s["plant"] for s in man["sessions"]] == [f"udp://127.0.0.1:{port}"] * 2
    assert len(pd.read_parquet(out / "cycles.parquet")) == 3
    # a run does not resume on another kind of bench
    r = run("--resume", resume[3], "--plant", "simulated")
    assert r.returncode == 2 and "same kind of bench" in r.stderr + r.stdout


def start_emulator(*args, profile="smoke"):
    """The emulator on a free port; its watchdog at 500 periods unless ``args`` set it
    (the tests that are not about it should not trip it on a stalled virtual CPU)."""
    if "--watchdog-periods" not in args:
        args = ("--watchdog-periods", "500", *args)
    proc = start("emulate", profile, "--listen", "127.0.0.1:0", *args)
    line = proc.stdout.readline()
    assert line.startswith("listening on"), proc.stderr.read()
    return proc, int(line.rsplit(":", 1)[1])


@pytest.mark.parametrize(
    ("fault", "profile_extra", "expected"),
    [
        (["--loss", "0.2"], "", "sensor frames lost"),
        (["--freeze-after-s", "0.8"], "", "following error"),
        ([], "safety: {max_pressure_pa: 4.6e5}\n", "chamber pressure"),
        (["--supply-drop-after-s", "1.0"], "", "the device reports the supply pressure low"),
        # every command answers a frame the device sent 3 periods ago: none counts
        (["--delay-ms", "3", "--watchdog-periods", "20"], "", "the device's watchdog tripped"),
    ],
    ids=["packet-loss-20pc", "frozen-position-sensor", "safety-limit", "supply-drop", "latency"],
)
def test_faults_end_in_exit_3_with_the_data_kept(tmp_path, fault, profile_extra, expected):
    prof = tmp_path / "p.yaml"
    prof.write_text(f"extends: {LINK}\nname: fault\n" + profile_extra)
    proc, port = start_emulator(*fault, profile=str(prof))
    try:
        out = tmp_path / "rt"
        r = run(
            str(prof),
            "--plant",
            f"udp://127.0.0.1:{port}",
            "--out",
            str(out),
            "--quiet",
            "--no-report",
        )
        assert r.returncode == 3, r.stdout + r.stderr
        man = json.loads((out / "manifest.json").read_text())
        assert man["status"] == "aborted" and expected in man["reason"]
        partial = list((out / "traces").glob("cycle-*-partial.parquet"))
        if "homing" in man["reason"]:  # before the first cycle: nothing of a cycle to keep
            assert man["completed_cycles"] == 0 and not partial
        else:  # the cycle cut short is kept as a partial trace, up to the breach
            assert len(partial) == 1
            sample = int(man["reason"].split("sample ")[1].split(":")[0])
            assert len(pd.read_parquet(partial[0])) == sample
        if "SafetyStop" in man["reason"]:  # the device disabled within 3 periods, and said so
            ack = man["reason"].split("acknowledged the emergency stop ")[1].split(" ")[0]
            delay = float(fault[fault.index("--delay-ms") + 1]) if "--delay-ms" in fault else 0
            assert int(ack) <= 3 + 2 * delay, man["reason"]  # plus the way there and back
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def test_duplicated_and_reordered_frames_are_counted_and_the_reference_keeps_time(tmp_path):
    """Every 20th frame twice, every 20th held back behind the next one: the host answers
    each sample once, in order, and the cycle runs on the device's clock."""
    proc, port = start_emulator("--duplicate", "0.05", "--reorder", "0.05")
    try:
        out = tmp_path / "rt"
        r = run(LINK, "--cycles", "1", "--plant", f"udp://127.0.0.1:{port}", "--out",
                str(out), "--no-report")  # fmt: skip
        assert r.returncode in (0, 1), r.stdout + r.stderr
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    row = pd.read_parquet(out / "cycles.parquet").iloc[0]
    n = len(assembly.controller(load_checked(LINK)).refs)  # the cycle's samples
    assert 0.02 * n < row.duplicate_frames < 0.08 * n
    assert 0.02 * n < row.reordered_frames < 0.08 * n
    # a frame held back came late, it was not lost; only one held back across the cycle's
    # last sample comes after the cycle was closed, and counts as lost there
    assert row.lost_frames <= 1
    assert row.pos_mae_mm < 1.6 and abs(row.static_err_fwd_mm) < 0.6
    assert "duplicate" in r.stdout and "reordered" in r.stdout


def test_the_emulator_goes_to_its_safe_state_when_commands_stop():
    proc, port = start_emulator("--watchdog-periods", "5")
    c = RawClient(port)
    try:
        assert c.hello()
        c.answer(0, 0.0, 3)  # disables: served, in the safe state
        # enabled, answering the newest frame each time: on a loaded machine this client
        # may lag, its commands come late (and are not obeyed) and the watchdog latches,
        # which a disable clears
        s = c.enable()
        frames = [s] + [c.sensor() for _ in range(11)]  # never answered
        assert frames[0].status & P.ST_ENABLED and not frames[0].status & P.ST_WATCHDOG
        tripped = [f.seq - frames[0].seq for f in frames if f.status & P.ST_WATCHDOG]
        assert tripped and tripped[0] <= 6  # within a few periods of the last command
        assert not frames[-1].status & P.ST_ENABLED
        assert frames[-1].late - frames[0].late >= 10
        c.bye()
    finally:
        c.close()
        proc.kill()
        proc.communicate(timeout=30)


def test_an_intruder_never_moves_the_bench_while_a_host_runs(tmp_path):
    """A third party on the same machine: HELLOs, and +-4 V commands with every kind of
    session id and sequence number, hundreds per period, all through a host's run."""
    proc, port = start_emulator()
    stop = threading.Event()
    sent = {"n": 0}

    def intrude() -> None:
        c = RawClient(port)
        rng = np.random.default_rng(5)
        c.wait_for_a_host(stop)  # (unkeyed, first come first served: see the keyed test)
        c.sock.setblocking(False)
        while not stop.is_set():
            c.say_hello_and_leave(int(rng.integers(2**63)))
            for seq in range(0, 40_000, 97):
                session = int(rng.integers(0, 2**32)) if seq % 2 else 0
                c.command(seq, P.FL_ENABLE, -4.0 if seq % 3 else 4.0, session=session)
                sent["n"] += 1
            time.sleep(0.001)
        c.close()

    intruder = threading.Thread(target=intrude, daemon=True)
    try:
        out = tmp_path / "rt"
        intruder.start()
        r = run(LINK, "--cycles", "1", "--plant", f"udp://127.0.0.1:{port}", "--out",
                str(out), "--no-report")  # fmt: skip
        stop.set()
        intruder.join(timeout=10)
        assert r.returncode in (0, 1), r.stdout + r.stderr
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    row = pd.read_parquet(out / "cycles.parquet").iloc[0]
    assert sent["n"] > 10_000 and row.ignored_by_device > 1000
    # the cycle is the host's: the paper's figures, no following error, no saturation
    assert row.pos_mae_mm < 1.6 and row.pos_max_err_mm < 5.0 and row.u_sat_frac == 0.0
    trace = pd.read_parquet(next((out / "traces").glob("cycle-*.parquet")))
    assert trace.y_meas_m.between(-0.2275, 0.2275).all()


def test_a_fresh_stop_a_stale_one_and_a_bad_command_against_the_running_emulator():
    proc, port = start_emulator()
    c, intruder = RawClient(port), RawClient(port)
    try:
        assert c.hello()
        c.answer(0, 0.0, 3)
        # (the newest frame answered each time, re-enabled if a lag latched the safe state)
        first = c.enable(2.0)
        moving = [c.drive(2.0) for _ in range(200)]  # 2 V: the carriage moves
        assert sum(bool(f.status & P.ST_ENABLED) for f in moving) > 150
        assert max(f.y_m for f in moving) > first.y_m + 0.005
        c.command(123_456_789, P.FL_ESTOP, 0.0)  # a sample not yet sent: not fresh
        c.command(moving[0].seq, P.FL_ESTOP, 0.0)  # older than the commands taken since
        assert all(f.status & P.ST_ENABLED for f in [c.drive(2.0) for _ in range(20)][5:])
        s = c.latest_sensor()
        c.command(s.seq, P.FL_ESTOP, 0.0)  # the newest sample's: obeyed
        after = [c.sensor() for _ in range(300)]  # (how soon is timing: benchmarks/)
        stopped = [f for f in after if f.status & P.ST_ESTOP and not f.status & P.ST_ENABLED]
        assert stopped and all(f in stopped for f in after[after.index(stopped[0]) :])
        c.answer(0, 0.0, 2)  # a disable resets the latch
        c.enable()
        # bad whenever it comes, once it is fresh: an enabling command is taken only for
        # the present sample, so a loaded machine's late answer is sent again
        after, bad = [], P.ST_FAULT | P.ST_BAD_COMMAND
        for _ in range(500):
            s = c.latest_sensor()
            after.append(s)
            if s.status & bad == bad:
                break
            c.command(s.seq, P.FL_ENABLE, float("nan"))
        after += [c.sensor() for _ in range(10)]
        assert after[-1].status & P.ST_FAULT and after[-1].status & P.ST_BAD_COMMAND
        assert all(np.isfinite([f.y_m, f.p_p_pa, f.p_n_pa]).all() for f in after)
        c.answer(0, 0.0, 2)
        back = c.enable()
        assert back.status & P.ST_ENABLED and not back.status & P.ST_FAULT
        # another client while the session lives: no WELCOME
        assert intruder.hello(tries=5) == 0
        c.bye()
        assert intruder.hello()  # free again
    finally:
        intruder.close()
        c.close()
        proc.kill()
        proc.communicate(timeout=30)


FORGED_Y = 0.123456789  # a position no measured sample equals exactly


def test_forged_sensor_frames_sent_to_the_host_are_never_recorded():
    """An intruder that even knows the session id sends sensor frames at the host's port,
    from another port, throughout a cycle: not one is measured."""
    from fatigue_bench.campaign.inputs import load_checked
    from fatigue_bench.control.record import REC
    from fatigue_bench.link.host import LinkedBench

    proc, port = start_emulator()
    prof = load_checked(LINK)
    ctl = assembly.controller(prof)
    bench = LinkedBench(prof, "127.0.0.1", port)
    stop = threading.Event()
    try:
        bench.connect(ctl)
        bench.home(ctl)
        target, link = bench.sock.getsockname(), P.Link(None)

        def forge() -> None:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                k = 0
                while not stop.is_set():
                    for seq in (k, k + 1, k + 5000):
                        frame = P.Sensor(seq, P.ST_ENABLED, 0, 0, 0, FORGED_Y, 6e5, 1e5, 0.0)
                        s.sendto(link.sensor(bench.session, frame), target)
                    k += 1
                    time.sleep(0.0005)

        t = threading.Thread(target=forge, daemon=True)
        t.start()
        record = np.zeros((ctl.reference.n, REC.size))
        extras = bench.run_cycle(1, ctl, record)
        stop.set()
        t.join(timeout=5)
    finally:
        bench.close()
        proc.kill()
        proc.communicate(timeout=30)
    y = record[:, REC.index.y_meas_m]
    assert not (y == FORGED_Y).any() and y.max() < 0.2275 and extras["lost_frames"] == 0
    assert extras["lost_frames"] == 0 and extras["foreign_frames"] == 0


def test_a_keyed_link_runs_and_a_host_without_the_key_is_not_answered(tmp_path):
    key = tmp_path / "link.key"
    key.write_text("a lab's shared key, 32 bytes long\n")
    env = {**ENV, P.KEY_FILE_ENV: str(key)}
    # the carriage waits mid-stroke, 227 mm from the cycle's start: the run homes it first
    proc = start("emulate", "smoke", "--listen", "127.0.0.1:0", "--start-position-m", "0.0",
                 "--watchdog-periods", "500", env=env)  # fmt: skip
    port = int(proc.stdout.readline().rsplit(":", 1)[1])
    try:
        plant = f"udp://127.0.0.1:{port}"
        r = cli("run", LINK, "--cycles", "1", "--plant", plant, "--out",
                str(tmp_path / "keyed"), "--no-report", env=env)  # fmt: skip
        assert r.returncode in (0, 1), r.stdout + r.stderr
        man = json.loads((tmp_path / "keyed" / "manifest.json").read_text())
        assert man["sessions"][0]["keyed"] is True
        homing = man["sessions"][0]["homing"]
        assert abs(homing["from_m"]) < 1e-3 and homing["to_m"] == -0.227
        assert 1.0 < homing["duration_s"] < 3.0  # 227 mm at half the profile's speed, then rest
        row = pd.read_parquet(tmp_path / "keyed" / "cycles.parquet").iloc[0]
        assert row.pos_mae_mm < 1.6 and row.u_sat_frac == 0.0
        assert abs(row.static_err_fwd_mm) < 0.6 and abs(row.static_err_bwd_mm) < 0.6
        r = run(LINK, "--cycles", "1", "--plant", plant, "--out", str(tmp_path / "no"))
        assert r.returncode == 2 and "no bench answered" in r.stderr
        assert P.KEY_FILE_ENV in r.stderr and not (tmp_path / "no").exists()
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def test_serving_beyond_loopback_is_refused_without_an_opt_in_and_a_key():
    r = cli("emulate", "smoke", "--listen", "0.0.0.0:0", timeout=120)
    assert r.returncode == 2 and "--allow-remote" in r.stderr and "Traceback" not in r.stderr
    r = cli("emulate", "smoke", "--listen", "0.0.0.0:0", "--allow-remote", timeout=120)
    assert r.returncode == 2 and "key" in r.stderr and "--insecure-no-key" in r.stderr


LINK_COLUMNS = (
    "jitter_p50_us",
    "jitter_p99_us",
    "jitter_max_us",
    "lost_frames",
    "late_commands",
    "foreign_frames",
    "duplicate_frames",
    "reordered_frames",
    "ignored_by_device",
)
SEEN = {}


def make_fake_bench(profile, argument):
    """A lab's plug-in, as an entry point would load it: here the simulated bench."""
    from .support.fake_bench import FakeBench

    SEEN["argument"] = argument
    return FakeBench(profile)


def test_a_bench_plug_in_is_found_by_its_entry_point(tmp_path, capsys, monkeypatch):
    from importlib.metadata import EntryPoint

    import fatigue_bench.campaign.backend as backend
    from fatigue_bench.sim.simulated import SimulatedBench

    from .support.fake_bench import FakeBench
    from .test_profiles import run_cli

    ep = EntryPoint("fakedaq", "tests.test_link:make_fake_bench", backend.GROUP)
    monkeypatch.setattr(
        backend, "entry_points", lambda group: [ep] if group == backend.GROUP else []
    )
    from fatigue_bench.campaign.inputs import load_checked

    for bench in (SimulatedBench, FakeBench):
        assert isinstance(bench(load_checked("smoke")), backend.BenchBackend)
    code, text = run_cli(
        [
            "run",
            "smoke",
            "--plant",
            "fakedaq:dev1/ai0",
            "--out",
            str(tmp_path / "run"),
            "--quiet",
            "--no-report",
        ],
        capsys,
    )
    assert code in (0, 1) and SEEN["argument"] == "dev1/ai0"
    man = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert man["plant"] == "fakedaq:dev1/ai0" and man["completed_cycles"] == 3
    code, text = run_cli(
        ["run", "smoke", "--plant", "nosuch", "--out", str(tmp_path / "x")], capsys
    )
    assert code == 2 and "installed bench plug-in" in text and "fakedaq" in text


def test_a_specimen_that_fails_and_learning_work_over_the_link(tmp_path):
    """The runner judges a real bench like the simulated one: the emulated specimen ages
    on the device, the host sees its measured stiffness collapse and ends the test; the
    feed-forward learnt from cycle to cycle reaches the bench."""
    prof = tmp_path / "ageing.yaml"
    prof.write_text(
        "extends: specimen\nname: ageing-link\ncampaign: {cycles: 6}\n"
        "safety: {link_timeout_s: 0.5}\n"
        "control: {learning: {enabled: true}}\n"
        "bench: {structure: {damage: {enabled: true, reference_cycles: 6, exponent: 3,\n"
        "  failure_stiffness_ratio: 0.7}}}\n"
    )
    proc, port = start_emulator(profile=str(prof))
    try:
        out = tmp_path / "rt"
        r = run(str(prof), "--plant", f"udp://127.0.0.1:{port}", "--out", str(out), "--no-report")
        assert r.returncode in (0, 1), r.stdout + r.stderr
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["end"]["how"] == "specimen-failure", summary["end"]
    assert summary["end"]["cycle"] < 6 and "stiffness" in summary["end"]["reason"]
    table = pd.read_parquet(out / "cycles.parquet")
    assert table.stiffness_ratio.iloc[-1] < 0.7 < table.stiffness_ratio.iloc[0]
    from fatigue_bench.campaign.state import HEAD
    from fatigue_bench.control.layout import STATE
    from fatigue_bench.store.journal import COLUMNS, Journal, JournalLayout

    man = json.loads((out / "manifest.json").read_text())
    floats = (man["seal"]["record_bytes"] - 16) // 8 - len(COLUMNS) - HEAD.size  # no bench state
    journal = Journal(out, JournalLayout(floats, 0, HEAD), csv=False)
    last = journal.recover().last
    journal.close()
    u_ff = last.controller[STATE.size :]
    assert np.abs(u_ff).max() > 0.05  # the learnt feed-forward went to the bench


def test_an_idle_emulator_waits_without_spinning_and_stops_on_sigterm():
    """Between sessions the emulator waits for a datagram instead of polling every period
    at real-time priority (a few idle emulators starved a 2-core machine), and SIGTERM
    stops it at once, saying so. CPU time is the measure: a machine's load does not
    inflate it, and a spinning loop takes half a core or more."""
    import psutil

    proc, port = start_emulator()
    try:
        c = RawClient(port)
        assert c.hello()
        c.answer(0, 0.0, 200)
        c.bye()
        c.close()
        emulator = psutil.Process(proc.pid)
        time.sleep(0.5)
        t0, cpu0 = time.monotonic(), sum(emulator.cpu_times()[:2])
        time.sleep(3.0)
        share = (sum(emulator.cpu_times()[:2]) - cpu0) / (time.monotonic() - t0)
        assert share < 0.25, f"the idle emulator used {share:.0%} of a core"
        c = RawClient(port)
        assert c.hello()  # it still serves the next host
        c.answer(0, 0.0, 20)
        c.bye()
        c.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0 and "stopped (SIGTERM)" in out
