"""The real-time path end to end over loopback: emulator and host, against the offline run."""

from __future__ import annotations

import json
import signal
import time

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.link import protocol as P

from .support.cli import cli, start, wait_rows

#: subprocesses, real time or sweeps: not in the fast lane (pytest -m 'not slow')
pytestmark = pytest.mark.slow


def test_frames_round_trip_and_reject_garbage():
    s = P.Sensor(7, 123456, P.ST_ENABLED, 2, 0.1, 4e5, 3.9e5, 12.5)
    assert P.unpack_sensor(P.pack_sensor(s)) == s
    c = P.Command(7, P.FL_ENABLE, -1.25)
    assert P.unpack_command(P.pack_command(c)) == c
    with pytest.raises(P.FrameError):
        P.unpack_sensor(b"\x00" * P.SENSOR_SIZE)
    with pytest.raises(P.FrameError):
        P.unpack_command(P.pack_sensor(s))


def test_device_status_bits_that_end_a_run():
    from fatigue_bench.link.host import device_stop

    assert device_stop(P.ST_ENABLED) == ""
    assert device_stop(0) == ""
    assert "emergency stop" in device_stop(P.ST_ESTOP | P.ST_ENABLED)
    both = device_stop(P.ST_FAULT | P.ST_SUPPLY_LOW)
    assert "fault" in both and "supply pressure low" in both
    assert "watchdog" in device_stop(P.ST_WATCHDOG)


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
    r = run(
        "smoke", "--plant", f"udp://127.0.0.1:{port}", "--out", str(tmp_path / "rt"), "--no-report"
    )
    assert r.returncode in (0, 1), r.stdout + r.stderr
    print(r.stdout)  # the p99 jitter and the late commands, for the log
    assert "real-time link: p99 jitter" in r.stdout
    off = run("smoke", "--out", str(tmp_path / "off"), "--no-report")
    assert off.returncode in (0, 1)
    rt = pd.read_parquet(tmp_path / "rt" / "cycles.parquet")
    sim = pd.read_parquet(tmp_path / "off" / "cycles.parquet")
    assert len(rt) == len(sim) == 3
    # stated tolerances: the sensor noise is drawn differently, late commands hold u
    for col, tol in (("pos_mae_mm", 0.15), ("force_mae_n", 0.2), ("pos_max_err_mm", 0.15)):
        rel = (rt[col] - sim[col]).abs() / sim[col]
        assert (rel < tol).all(), (col, rt[col].tolist(), sim[col].tolist())
    assert (rt.static_err_fwd_mm - sim.static_err_fwd_mm).abs().max() < 0.2
    assert (rt.static_err_bwd_mm - sim.static_err_bwd_mm).abs().max() < 0.2
    for col in ("jitter_p50_us", "jitter_p99_us", "jitter_max_us", "lost_frames", "late_commands"):
        assert rt[col].notna().all() and sim[col].isna().all()
    man = json.loads((tmp_path / "rt" / "manifest.json").read_text())
    assert man["plant"] == f"udp://127.0.0.1:{port}"


def test_lost_link_aborts_with_exit_3_and_keeps_the_data(emulator, tmp_path):
    proc, port = emulator
    out = tmp_path / "rt"
    p = start(
        "run",
        "smoke",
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
        "smoke",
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


def test_a_bench_found_elsewhere_is_homed_before_the_first_cycle(tmp_path):
    """The carriage waits at mid-stroke, 227 mm from the cycle's start: without homing the
    following-error limit (60 mm) would stop the run at its first sample."""
    proc, port = start_emulator("--start-position-m", "0.0")
    try:
        out = tmp_path / "rt"
        r = run("smoke", "--cycles", "1", "--plant", f"udp://127.0.0.1:{port}", "--out", str(out))
        assert r.returncode in (0, 1), r.stdout + r.stderr
        row = pd.read_parquet(out / "cycles.parquet").iloc[0]
        assert row.pos_mae_mm < 1.6 and row.u_sat_frac == 0.0
        assert abs(row.static_err_fwd_mm) < 0.6 and abs(row.static_err_bwd_mm) < 0.6
        homing = json.loads((out / "manifest.json").read_text())["sessions"][0]["homing"]
        assert abs(homing["from_m"]) < 1e-3 and homing["to_m"] == -0.227
        assert 1.0 < homing["duration_s"] < 3.0  # 227 mm at half the profile's speed, then rest
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def start_emulator(*args, profile="smoke"):
    proc = start("emulate", profile, "--listen", "127.0.0.1:0", *args)
    line = proc.stdout.readline()
    assert line.startswith("listening on"), proc.stderr.read()
    return proc, int(line.rsplit(":", 1)[1])


@pytest.mark.parametrize(
    ("fault", "profile_extra", "expected"),
    [
        (["--loss", "0.2"], "", "sensor frames lost"),
        (["--freeze-position-after-s", "0.8"], "", "following error"),
        ([], "safety: {max_pressure_pa: 4.6e5}\n", "chamber pressure"),
        (["--supply-drop-after-s", "1.0"], "", "the device reports the supply pressure low"),
        # every command answers a frame the device sent 3 periods ago: all late, held
        (["--delay-ms", "3"], "", "the device's watchdog tripped"),
    ],
    ids=["packet-loss-20pc", "frozen-position-sensor", "safety-limit", "supply-drop", "latency"],
)
def test_faults_end_in_exit_3_with_the_data_kept(tmp_path, fault, profile_extra, expected):
    prof = tmp_path / "p.yaml"
    prof.write_text("extends: smoke\nname: fault\n" + profile_extra)
    proc, port = start_emulator(*fault, profile=str(prof))
    try:
        out = tmp_path / "rt"
        t0 = time.time()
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
        assert time.time() - t0 < 60
        man = json.loads((out / "manifest.json").read_text())
        assert man["status"] == "aborted" and expected in man["reason"]
        partial = list((out / "traces").glob("cycle-*-partial.parquet"))
        if "homing" in man["reason"]:  # before the first cycle: nothing of a cycle to keep
            assert man["completed_cycles"] == 0 and not partial
        else:  # the cycle cut short is kept as a partial trace, up to the breach
            assert len(partial) == 1
            sample = int(man["reason"].split("sample ")[1].split(":")[0])
            assert len(pd.read_parquet(partial[0])) == sample
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def test_the_emulator_goes_to_its_safe_state_when_commands_stop():
    import socket

    proc, port = start_emulator("--watchdog-periods", "5")
    try:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.settimeout(5.0)
        sock.connect(("127.0.0.1", port))
        sock.send(P.pack_command(P.Command(0, P.FL_HEARTBEAT, 0.0)))
        frames = [P.unpack_sensor(sock.recv(64)) for _ in range(12)]  # never answered
        assert not frames[0].status & P.ST_WATCHDOG
        tripped = [f.seq for f in frames if f.status & P.ST_WATCHDOG]
        assert tripped and tripped[0] <= 6  # within a few periods of the last command
        assert frames[-1].late >= 10
        sock.close()
    finally:
        proc.kill()
        proc.communicate(timeout=30)


SEEN = {}


def make_fake_bench(profile, argument):
    """A lab's plug-in, as an entry point would load it: here the simulated bench."""
    from .support.fake_bench import FakeBench

    SEEN["argument"] = argument
    return FakeBench(profile)


def test_a_bench_plug_in_is_found_by_its_entry_point(tmp_path, capsys, monkeypatch):
    from importlib.metadata import EntryPoint

    import fatigue_bench.campaign.backend as backend
    from fatigue_bench.campaign.simulated import SimulatedBench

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
    from fatigue_bench.campaign.journal import COLUMNS, HEAD, Journal, JournalLayout
    from fatigue_bench.control.layout import STATE

    man = json.loads((out / "manifest.json").read_text())
    floats = (man["seal"]["record_bytes"] - 16) // 8 - len(COLUMNS) - HEAD.size  # no bench state
    journal = Journal(out, JournalLayout(floats, 0), csv=False)
    last = journal.recover().last
    journal.close()
    u_ff = last.controller[STATE.size :]
    assert np.abs(u_ff).max() > 0.05  # the learnt feed-forward went to the bench
