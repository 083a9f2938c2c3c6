"""The reference device in C (``device/``): its header, its step bit for bit, campaigns
through it in both modes, a keyed link, and a minute of fuzzing under AddressSanitizer
and UBSan. Skipped, with the reason, where the system has no C compiler, no OpenSSL
headers or no sanitizer runtime."""

from __future__ import annotations

import json
import os
import random
import socket
import struct
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.control.layout import CONST, REF, STATE
from fatigue_bench.device import build, vectors
from fatigue_bench.device.header import header
from fatigue_bench.drive.limits import limit_values
from fatigue_bench.link import protocol as P
from fatigue_bench.link.job import Job
from fatigue_bench.plant.params import N_PARAMS
from fatigue_bench.plant.sensors import N_MEAS

from .support.c_device import SANITIZER_WORDS, CDevice, device_binary, served_plant
from .support.cli import cli
from .support.link_client import RawClient

pytestmark = pytest.mark.slow

LINK = str(Path(__file__).parent / "data" / "link-quick.yaml")


def test_the_committed_c_header_is_what_the_python_layouts_give():
    committed = (build.SRC / "fb_layout.h").read_text()
    assert committed == header(), (
        "device/src/fb_layout.h is stale: python -m fatigue_bench.device.header > "
        "device/src/fb_layout.h"
    )


def test_the_c_step_equals_the_python_step_bit_for_bit_on_generated_vectors(tmp_path):
    why = build.unavailable(sanitize=True)
    if why:
        pytest.skip(why)
    exe = build.build("fb_vectors", sanitize=True)
    path = tmp_path / "vectors.bin"
    # two closed-loop cycles of every law and strategy, one of each load cycle's shape, and
    # a soft landing that starts its creep from a carriage at rest past the move's end
    shapes = ("square", "triangle", "blocks", "history", "landing-past", "governed")
    shapes = tuple(str(Path(__file__).parent / "data" / f"{s}.yaml") for s in shapes)
    n = vectors.write(path, vectors.PROFILES + shapes)
    r = subprocess.run([str(exe), str(path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{n} samples in {len(vectors.PROFILES) + len(shapes)} blocks" in r.stdout
    assert "bit-identical" in r.stdout
    # a flipped bit in one command is found (the check can fail)
    data = bytearray(path.read_bytes())
    first_u = 16 + 8 + 8 * (CONST.size + N_PARAMS) + 8 * (STATE.size + N_MEAS + REF.size)
    data[first_u] ^= 1  # the first sample's command, its last bit
    path.write_bytes(bytes(data))
    r = subprocess.run([str(exe), str(path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "block 0 sample 0: command" in r.stdout, r.stdout + r.stderr


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    """The smoke profile's simulated plant, served to one C device after another."""
    with served_plant(tmp_path_factory, LINK) as (path, _):
        yield path


def _clean_stop(dev: CDevice) -> str:
    rc, out, err = dev.stop()
    assert rc == 0, (rc, out, err)
    assert not any(w in err for w in SANITIZER_WORDS), err
    assert "stopped;" in out
    return out


def test_campaigns_through_the_c_device_agree_with_the_simulated_run(plant, tmp_path):
    with CDevice(device_binary(), plant) as dev:
        assert (
            dev.banner[0].startswith("real time:") and "runs the controller step" in dev.banner[1]
        )
        off = cli("run", LINK, "--cycles", "2", "--out", str(tmp_path / "off"), "--no-report")
        assert off.returncode in (0, 1), off.stderr
        sim = pd.read_parquet(tmp_path / "off" / "cycles.parquet")
        for mode, url in (("host", dev.url), ("device", f"{dev.url}?executes=device")):
            out = tmp_path / mode
            r = cli("run", LINK, "--cycles", "2", "--plant", url, "--out", str(out), "--no-report")
            assert r.returncode in (0, 1), r.stdout + r.stderr
            assert "real-time link: p99 jitter" in r.stdout
            rt = pd.read_parquet(out / "cycles.parquet")
            assert len(rt) == 2
            # the link's own tolerances (tests/test_link.py): the sensor noise is drawn apart
            for col, tol in (("pos_mae_mm", 0.15), ("force_mae_n", 0.2), ("pos_max_err_mm", 0.15)):
                rel = (rt[col] - sim[col]).abs() / sim[col]
                assert (rel < tol).all(), (mode, col, rt[col].tolist(), sim[col].tolist())
            assert (rt.static_err_fwd_mm - sim.static_err_fwd_mm).abs().max() < 0.2
            assert (rt.lost_frames == 0).all() and (rt.foreign_frames == 0).all()
            man = json.loads((out / "manifest.json").read_text())
            assert man["plant"] == url
        # device-executed, the host replayed the device's every command from the streamed
        # signals and found it within 1 uV of its own step: the run would have ended otherwise
        _clean_stop(dev)


def test_a_keyed_c_device_serves_the_key_holder_and_nobody_else(plant, tmp_path):
    key = tmp_path / "link.key"
    key.write_text(os.urandom(32).hex() + "\n")
    with CDevice(device_binary(), plant, key_file=key) as dev:
        assert "keyed" in dev.banner[1]
        keyed = {"FATIGUE_BENCH_LINK_KEY_FILE": str(key)}
        r = cli("run", LINK, "--cycles", "1", "--plant", f"{dev.url}?executes=device", "--out",
                str(tmp_path / "k"), "--no-report", env=keyed)  # fmt: skip
        assert r.returncode in (0, 1), r.stdout + r.stderr
        stranger = RawClient(dev.port, key=b"not the key, but as long as one")
        assert stranger.hello(tries=20) == 0 and not stranger.busy
        unkeyed = RawClient(dev.port)
        assert unkeyed.hello(tries=20) == 0
        host = RawClient(dev.port, key=key.read_bytes().strip())
        assert host.hello() != 0
        s = host.enable(0.0)
        assert s.status & P.ST_ENABLED and s.ignored >= 40  # the strangers' 40 HELLOs
        host.bye()
        for client in (stranger, unkeyed, host):
            client.close()
        _clean_stop(dev)


def _answered_until(c: RawClient, flags: int, u: float, status: int, frames: int = 500):
    """The device's newest frames answered with one command until a frame shows ``status``
    (a client that lags on a loaded machine answers too late now and then, and the device
    rightly ignores a stale command); that frame."""
    for _ in range(frames):
        s = c.latest_sensor()
        if s.status & status:
            return s
        c.command(s.seq, flags, u)
    raise AssertionError(f"no frame showed status {status:#x} in {frames} frames")


def test_the_c_device_goes_to_its_safe_state_on_a_stop_a_bad_command_and_silence(plant):
    with CDevice(device_binary(), plant, "--watchdog-periods", "20") as dev:
        c = RawClient(dev.port)
        assert c.hello()
        c.enable(0.5)
        stopped = _answered_until(c, P.FL_ENABLE | P.FL_ESTOP, 0.0, P.ST_ESTOP)
        assert not stopped.status & P.ST_ENABLED
        c.enable(0.0)  # a disable resets the latch, then it enables again
        bad = _answered_until(c, P.FL_ENABLE, float("nan"), P.ST_BAD_COMMAND)
        assert bad.status & P.ST_FAULT and not bad.status & P.ST_ENABLED
        c.enable(0.0)
        time.sleep(0.2)  # no command for 200 periods
        quiet = c.latest_sensor()
        assert quiet.status & P.ST_WATCHDOG and not quiet.status & P.ST_ENABLED
        c.bye()
        c.close()
        _clean_stop(dev)


# --- a minute of fuzzing under the sanitizers ---------------------------------------------
def _mutate(rng: random.Random, frame: bytes, keep_header: bool) -> bytes:
    """``frame`` with a few bits flipped, words overwritten, cut short or lengthened
    (``keep_header``: its header as it was, so that it still reaches what its kind does)."""
    b = bytearray(frame)
    low = P.HEADER_SIZE if keep_header and len(b) > P.HEADER_SIZE else 0
    for _ in range(rng.randint(1, 4)):
        what = rng.random()
        if what < 0.4 and len(b) > low:
            b[rng.randrange(low, len(b))] ^= 1 << rng.randrange(8)
        elif what < 0.7 and len(b) > low:
            at = rng.randrange(low, len(b))
            b[at : at + 4] = struct.pack("<I", rng.choice((0, 1, 0xFFFFFFFF, 0x7FFFFFFF,
                                                           rng.getrandbits(32))))  # fmt: skip
        elif what < 0.85:
            del b[rng.randrange(low, len(b) + 1) :]
        else:
            b += bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 64)))
    return bytes(b[:1500])


def _session_frames(rng: random.Random, link: P.Link, session: int, job: Job, beat: int,
                    seen: int, job_id: int) -> list[bytes]:  # fmt: skip
    """Frames of the session, valid and sealed, with random fields (the device must take
    any of them). Their job ids and heartbeat counters stay about ``job_id`` and ``beat``,
    so that the real jobs (whose ids and heartbeats only grow) still run between them."""
    u32 = lambda: rng.choice((0, 1, 24, 160, 161, P.MAX_JOB_WORDS, 0xFFFFFFFF,  # noqa: E731
                              rng.getrandbits(32)))  # fmt: skip
    near = lambda n: max(0, n + rng.randint(-2, 2))  # noqa: E731
    commit = list(job.commit())
    commit[rng.randrange(len(commit))] = u32()
    words = [rng.choice((0.0, float("nan"), float("inf"), 1e308, rng.random())) for _ in range(160)]
    return [
        link.pack(
            P.JOB_DATA, session, near(job_id), u32(), rng.choice((0, 1, 160, u32())), 0, *words
        ),  # fmt: skip
        link.pack(P.JOB_COMMIT, session, near(job_id), *commit),
        link.pack(
            P.HEARTBEAT,
            session,
            near(beat),
            rng.getrandbits(3),
            near(job_id),
            rng.choice((seen, near(seen), u32())),
            0,
        ),
        link.pack(P.RESEND, session, rng.choice((0, 24, near(seen - seen % 24), u32())), 1),
        link.pack(
            P.COMMAND,
            session,
            rng.choice((seen, near(seen), u32())),
            rng.getrandbits(3),
            rng.choice((0.1, -11.0, float("nan"), 1e300)),
        ),  # fmt: skip
        link.pack(P.HELLO, 0, 0, u32(), u32(), 0, rng.getrandbits(64), rng.getrandbits(64)),
        link.pack(P.BYE, rng.getrandbits(32), 0),
    ]


def _newest_sample(host: RawClient, seen: int) -> int:
    """What the device sent: its telemetry's or its sensor frames' newest sample."""
    try:
        while True:
            data = host.sock.recv(2048)
            if len(data) >= 12 and data[3] == P.TELEMETRY:
                seen = struct.unpack_from("<I", data, 8)[0] + 24
            elif len(data) >= 12 and data[3] == P.SENSOR:
                seen = struct.unpack_from("<I", data, 8)[0]
    except (BlockingIOError, ConnectionRefusedError):
        return seen


def _fuzz(dev: CDevice, seconds: float, key: bytes | None, seed: int) -> int:
    """Random and mutated datagrams at the device for ``seconds``, from a host that holds
    a session (device-executed and host-executed in turn, running a real job now and
    then) and from a stranger; how many were sent."""
    rng = random.Random(seed)
    ctl = assembly.controller(load_checked(LINK))
    job = Job(limit_values(load_checked(LINK).safety), ctl.c, ctl.p_nom, ctl.st,
              ctl.refs[:300], True)  # fmt: skip
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent, t_end, phase = 0, time.time() + seconds, 0
    while time.time() < t_end:
        mode = (P.MODE_DEVICE, P.MODE_HOST)[phase % 2]
        host = RawClient(dev.port, key=key)
        assert host.hello(mode=mode), "the device no longer opens a session"
        host.sock.setblocking(False)
        beat, seen, job_id, t_phase = 1, 0, 10, min(t_end, time.time() + 5.0)
        while time.time() < t_phase:
            assert dev.alive(), dev.stop()
            seen = _newest_sample(host, seen)
            if mode == P.MODE_DEVICE and rng.random() < 0.02:  # a real job, started
                job_id += 5
                for f in job.frames(host.link, host.session, job_id):
                    host.sock.send(f)
                host.sock.send(host.link.pack(P.JOB_COMMIT, host.session, job_id, *job.commit()))
                beat += 10  # beyond every fuzzed counter so far: a disable (the latches
                # reset), then run heartbeats for 30 ms before the fuzzing goes on
                host.sock.send(host.link.pack(P.HEARTBEAT, host.session, beat, 0, 0, seen, 0))
                for _ in range(3):
                    time.sleep(0.01)
                    beat, seen = beat + 1, _newest_sample(host, seen)
                    host.sock.send(host.link.pack(P.HEARTBEAT, host.session, beat, 5, job_id,
                                                  seen, 0))  # fmt: skip
                beat += 10
            elif mode == P.MODE_HOST and rng.random() < 0.3:  # an enabling command, in time
                host.command(seen, P.FL_ENABLE if rng.random() < 0.9 else 0, 0.2)
            for f in _session_frames(rng, host.link, host.session, job, beat, seen, job_id):
                choice = rng.random()
                out = f if choice < 0.3 else _mutate(rng, f, keep_header=choice < 0.7)
                if choice > 0.9:
                    out = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 1500)))
                (stranger.sendto(out, ("127.0.0.1", dev.port)) if rng.random() < 0.2
                 else host.sock.send(out))  # fmt: skip
                sent += 1
            beat += 1
            time.sleep(0.0005)  # several thousand datagrams a second: the machine stays usable
        try:
            host.bye()
        except OSError:
            pass
        host.close()
        phase += 1
    stranger.close()
    return sent


def test_the_c_device_takes_a_minute_of_hostile_datagrams_under_the_sanitizers(plant, tmp_path):
    exe = device_binary(sanitize=True)
    sent = 0
    key = b"a shared key of the fuzzed link!!"
    (tmp_path / "k").write_bytes(key)
    for keyed, seconds in ((False, 40.0), (True, 20.0)):
        with CDevice(exe, plant, key_file=tmp_path / "k" if keyed else None) as dev:
            sent += _fuzz(dev, seconds, key if keyed else None, seed=7 + keyed)
            # it still serves: a new host opens a session and the bench answers it
            c = RawClient(dev.port, key=key if keyed else None)
            assert c.hello() != 0
            assert c.enable(0.0).status & P.ST_ENABLED
            c.bye()
            c.close()
            _clean_stop(dev)
    print(f"{sent} hostile datagrams in 60 s, no crash, no sanitizer report")
    assert sent > 50_000
