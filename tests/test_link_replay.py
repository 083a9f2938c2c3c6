"""A hostile network in real time: keyed device-executed campaigns through an attacker
that replays everything it captured, from the addresses the receivers trust, at random
delays (tests/support/replayer.py). The campaigns complete, and nothing replayed is
obeyed: no replayed stop or disable ends a job, no replayed heartbeat keeps one running
after its host is killed, no replayed HELLO opens a session or locks a host out.
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from fatigue_bench.link import protocol as P
from fatigue_bench.link.job import unpack_telemetry

from .support.cli import ENV, cli, start
from .support.link_client import RawClient
from .support.replayer import TO_DEVICE, TO_HOST, read_log

LINK = str(Path(__file__).parent / "data" / "link-quick.yaml")
KEY = "a lab's shared key, 32 bytes long"
ENV_KEY = {P.KEY_ENV: KEY}
ROOT = Path(__file__).parent.parent


def _emulator(env, *args):
    proc = start("emulate", LINK, "--listen", "127.0.0.1:0", *args, env=env)
    line = proc.stdout.readline()
    assert line.startswith("listening on"), proc.stderr.read()
    return proc, int(line.rsplit(":", 1)[1])


def _replayer(port: int, log: Path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "tests.support.replayer", "--to", str(port), "--log", str(log),
         "--limit", "900"],  # fmt: skip
        cwd=ROOT, stdout=subprocess.PIPE, text=True, env=ENV,
    )  # fmt: skip
    line = proc.stdout.readline()
    assert line.startswith("listening on"), line
    return proc, int(line.rsplit(":", 1)[1])


def _stop(proxy: subprocess.Popen) -> None:
    """End the attack (its log is complete once the attacker has exited)."""
    proxy.terminate()
    assert proxy.wait(timeout=120) == 0


@contextlib.contextmanager
def _attacked(tmp_path: Path, *emulator_args):
    """A keyed emulator behind the replaying attacker: ``(plant, proxy, port, log)``, the
    ``--plant`` that reaches the device through the attacker, the attacker's process, the
    device's own port and the attacker's log."""
    emu, port = _emulator(ENV_KEY, *emulator_args)
    log = tmp_path / "wire.log"
    proxy, via = _replayer(port, log)
    try:
        yield f"udp://127.0.0.1:{via}?executes=device", proxy, port, log
    finally:
        for p in (proxy, emu):
            p.kill()
            p.communicate(timeout=30)


def _sessions(records, key: bytes) -> dict[int, P.Link]:
    """The session links of the handshakes seen on the wire (the test holds the key, so
    it can read what the attacker only replays)."""
    shared, hellos, out = P.Link(key), {}, {}
    for direction, _, _, data in records:
        try:
            f = shared.unpack(data)
        except P.FrameError:
            continue
        if f.kind == P.WELCOME and direction == TO_HOST:
            out[f.session] = shared.for_session(f.payload[3], f.payload[4], f.session)
        elif f.kind == P.HELLO:
            hellos[f.payload[3]] = f
    return out


def test_keyed_device_executed_campaigns_complete_with_everything_replayed(tmp_path):
    env = ENV_KEY
    # every datagram passes through the attacker, a Python process a loaded machine stalls
    # now and then: the watchdog at 500 periods, as for every test not about it, and the
    # device-executed session's own watchdog, the heartbeat's, too (at its 100 periods a
    # stalled proxy tripped it once in a full suite on a loaded machine)
    with _attacked(tmp_path, "--watchdog-periods", "500", "--heartbeat-periods", "500") as (
        plant, proxy, port, log
    ):
        for name in ("first", "second"):  # the second session meets the first's replays too
            r = cli("run", LINK, "--plant", plant, "--cycles", "2", "--out",
                    str(tmp_path / name), "--no-report", env=env)  # fmt: skip
            assert r.returncode == 0, r.stdout + r.stderr
        # the host is gone; the attacker goes on replaying: the device is free for the
        # next host at once, and runs nothing
        time.sleep(1.5)
        c = RawClient(port, key=KEY.encode())
        assert c.hello(mode=P.MODE_HOST), "a replayed HELLO held the device"
        frames = [c.sensor() for _ in range(50)]
        c.bye()
        c.close()
        assert not any(f.status & P.ST_ENABLED for f in frames)
        _stop(proxy)
    records = read_log(log)
    replays = [r for r in records if r[1]]
    to_device = sum(r[0] == TO_DEVICE for r in replays)
    assert to_device > 2000 and len(replays) - to_device > 500, (to_device, len(replays))
    for name in ("first", "second"):
        table = pd.read_parquet(tmp_path / name / "cycles.parquet")
        assert len(table) == 2 and (table.lost_frames == 0).all()
        assert (table.ignored_by_device > 100).all()  # the replays, refused as stale
        assert (table.pos_mae_mm < 1.6).all() and (table.u_sat_frac == 0).all()
        man = json.loads((tmp_path / name / "manifest.json").read_text())
        assert man["status"] == "completed" and man["sessions"][0]["keyed"] is True


def test_replayed_heartbeats_do_not_keep_a_job_running_after_its_host_is_killed(tmp_path):
    """kill -9 of the host in the middle of a cycle while the attacker replays every
    heartbeat it captured: the device stops the job within two heartbeat timeouts of the
    newest sample its host had seen (the heartbeat's freshness, then its watchdog)."""
    env = ENV_KEY
    with _attacked(tmp_path) as (plant, proxy, _, log):
        host = start("run", LINK, "--plant", plant, "--out", str(tmp_path / "rt"),
                     "--no-report", env=env)  # fmt: skip
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and _row_of_the_cycle(log) < 2000:
            time.sleep(0.1)
        assert host.poll() is None, host.communicate()  # well into the first cycle
        host.kill()
        host.communicate(timeout=30)
        time.sleep(4.0)  # the attacker replays what it captured, the device runs on its own
        _stop(proxy)
    records = read_log(log)
    links = _sessions(records, KEY.encode())
    assert len(links) == 1
    ((session, link),) = links.items()
    newest_seen, samples = -1, []
    for direction, replayed, _, data in records:
        try:
            f = link.unpack(data)
        except P.FrameError:
            continue
        if f.kind == P.HEARTBEAT and direction == TO_DEVICE and not replayed:
            newest_seen = max(newest_seen, f.payload[2])  # the host's own heartbeats
        elif f.kind == P.TELEMETRY and direction == TO_HOST and not replayed:
            k0 = f.seq
            for i, s in enumerate(unpack_telemetry(f, data)):
                samples.append((k0 + i, int(s["status"]), int(s["job"])))
    running = [k for k, status, job in samples if status & P.ST_ENABLED and job > 0]
    assert running and newest_seen > 0
    assert max(running) - newest_seen <= 2 * 100 + 2 * P.TELEMETRY_SAMPLES, (
        max(running), newest_seen)  # fmt: skip
    after = [status for k, status, _ in samples if k > max(running)]
    assert after and all(s & P.ST_WATCHDOG and not s & P.ST_ENABLED for s in after)


def _row_of_the_cycle(log: Path) -> int:
    """How far the device has run the first cycle (its job 2; job 1 is the homing), from
    the telemetry on the wire so far; -1 before it starts."""
    records = read_log(log) if log.exists() else []
    links = _sessions(records, KEY.encode())
    if not links:
        return -1
    link, row = next(iter(links.values())), -1
    for direction, replayed, _, data in records[-200:]:
        if direction != TO_HOST or replayed:
            continue
        try:
            f = link.unpack(data)
        except P.FrameError:
            continue
        if f.kind == P.TELEMETRY:
            s = unpack_telemetry(f, data)
            rows = s["row"][s["job"] == 2]
            row = max(row, int(rows.max())) if rows.size else row
    return row
