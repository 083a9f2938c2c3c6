"""``fatigue-bench conformance``: the Python emulator and the C device pass every
obligation; a C device broken on purpose in one family of obligations is caught."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from fatigue_bench.conformance.suite import FAMILIES, OBLIGATIONS

from .support.c_device import SANITIZER_WORDS, CDevice, device_binary, served_plant
from .support.cli import cli, start

pytestmark = pytest.mark.slow

LINK = str(Path(__file__).parent / "data" / "link-quick.yaml")
KEY = b"the conformance suite's shared key"
#: whether the simulated plant got real-time priority (it paces the C device's periods)
GRANTED: dict[str, bool] = {}


@pytest.fixture(scope="module")
def key_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("key") / "link.key"
    path.write_bytes(KEY + b"\n")
    return path


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    with served_plant(tmp_path_factory, LINK) as (path, proc):
        GRANTED["plant"] = "SCHED_FIFO" in proc.realtime
        yield path


def conformance(url: str, key_file: Path, *args: str):
    return cli("conformance", url, "--key-file", str(key_file), *args)


def test_there_are_at_least_30_obligations_in_every_family():
    assert len(OBLIGATIONS) >= 30
    assert {o.family for o in OBLIGATIONS} == set(FAMILIES)
    assert len({o.id for o in OBLIGATIONS}) == len(OBLIGATIONS)


def _all_held(r, junit: Path) -> None:
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{len(OBLIGATIONS)} held, 0 broken, 0 not applicable" in r.stdout, r.stdout
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("tests") == str(len(OBLIGATIONS)) and suite.get("failures") == "0"


def test_the_python_emulator_holds_every_obligation(key_file, tmp_path):
    env = {"FATIGUE_BENCH_LINK_KEY_FILE": str(key_file)}
    emu = start("emulate", "smoke", "--listen", "127.0.0.1:0", env=env)
    try:
        port = int(emu.stdout.readline().rsplit(":", 1)[1])
        r = conformance(f"udp://127.0.0.1:{port}", key_file, "--junit", str(tmp_path / "j.xml"))
        print(r.stdout)
        _all_held(r, tmp_path / "j.xml")
    finally:
        emu.terminate()
        emu.communicate(timeout=30)


def test_the_c_device_holds_every_obligation(plant, key_file, tmp_path):
    with CDevice(device_binary(), plant, "--watchdog-periods", "20", key_file=key_file) as dev:
        r = conformance(dev.url, key_file, "--junit", str(tmp_path / "j.xml"))
        print(r.stdout)
        rc, _, err = dev.stop()
    assert rc == 0 and not any(w in err for w in SANITIZER_WORDS), err
    _all_held(r, tmp_path / "j.xml")


@pytest.mark.parametrize(
    ("flag", "obligation"),
    [
        ("FB_BREAK_MAC", "W3"),  # the wire: any MAC holds
        ("FB_BREAK_COOKIE", "H3"),  # the handshake: any cookie opens a session
        ("FB_BREAK_ADDRESS", "S2"),  # the session: frames from any address count
        ("FB_BREAK_WATCHDOG", "C11"),  # commands: no watchdog
        ("FB_BREAK_HEARTBEAT", "J11"),  # jobs: replayed heartbeats keep a job running
    ],
)
def test_a_device_broken_in_one_family_is_caught(plant, key_file, flag, obligation):
    with CDevice(device_binary(sanitize=False, defines=(flag,)), plant,
                 "--watchdog-periods", "20", key_file=key_file) as dev:  # fmt: skip
        r = conformance(dev.url, key_file, "--only", obligation)
    assert r.returncode == 1, r.stdout + r.stderr
    line = next(x for x in r.stdout.splitlines() if x.strip().startswith(obligation + " "))
    assert "BROKEN" in line, r.stdout


def test_a_wrong_url_or_no_device_is_a_clear_error(key_file):
    r = cli("conformance", "tcp://127.0.0.1:9")
    assert r.returncode == 2 and "udp://HOST:PORT" in r.stderr
    r = cli("conformance", "udp://127.0.0.1:9", "--key-file", str(key_file))
    assert r.returncode == 2 and "no device answered" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
