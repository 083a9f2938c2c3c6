"""The C reference device (``device/``) in tests: built with the system's ``cc`` under
AddressSanitizer and UBSan, run against the simulated plant served by ``fatigue-bench
emulate --serve-plant``. Where it cannot be built, the tests that need it are skipped
with the reason."""

from __future__ import annotations

import contextlib
import os
import queue
import subprocess
import threading
import time
from pathlib import Path

import pytest

from fatigue_bench.device import build

from .cli import ENV, start

#: the sanitizers stop at the first error and say so on stderr (the tests look there)
SAN_ENV = {
    "ASAN_OPTIONS": "halt_on_error=1:abort_on_error=0:detect_leaks=1:exitcode=99",
    "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1:exitcode=98",
}
SANITIZER_WORDS = ("AddressSanitizer", "LeakSanitizer", "runtime error", "UndefinedBehavior")


def device_binary(sanitize: bool = True, defines: tuple[str, ...] = ()) -> Path:
    """The device built (sanitized by default); the test is skipped where it cannot be."""
    why = build.unavailable(sanitize)
    if why:
        pytest.skip(why)
    return build.build("fbdevice", sanitize, defines)


@contextlib.contextmanager
def served_plant(tmp_path_factory, profile: str):
    """The profile's simulated plant on a socket of its own, served to one device (or
    driver) after another; yields ``(path, process)``, and stops it afterwards."""
    path = tmp_path_factory.mktemp("plant") / "plant.sock"
    proc = start_plant(profile, path)
    try:
        yield path, proc
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


def read_line(proc: subprocess.Popen, timeout: float = 120) -> str:
    """The next line ``proc`` prints, waited for at most ``timeout`` s: a process that
    never says it is ready is killed and the test fails with what it wrote on stderr,
    rather than hanging the suite."""
    got: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: got.put(proc.stdout.readline()), daemon=True).start()
    try:
        return got.get(timeout=timeout)
    except queue.Empty:
        proc.kill()
        _, err = proc.communicate(timeout=30)
        pytest.fail(f"{proc.args[0]} said nothing in {timeout:g} s: {err}")


def start_plant(profile: str, path: Path, *args: str) -> subprocess.Popen:
    """``fatigue-bench emulate PROFILE --serve-plant PATH``, once it serves."""
    proc = start("emulate", profile, "--serve-plant", str(path), *args)
    line = read_line(proc)
    if not line.startswith("serving the plant"):
        proc.kill()
        pytest.fail(line + proc.communicate(timeout=30)[1])
    proc.realtime = read_line(proc).strip()  # what scheduling the plant was granted
    return proc


class CDevice:
    """One run of the C device on a free loopback port. Used as a context manager, it is
    stopped however the test ends: the served plant serves one device at a time, and a
    device left running would keep the next one waiting for it."""

    def __init__(self, exe: Path, plant: Path, *args: str, key_file: Path | None = None):
        env = {**ENV, **SAN_ENV}
        env.pop("FATIGUE_BENCH_LINK_KEY", None)
        env.pop("FATIGUE_BENCH_LINK_KEY_FILE", None)
        if key_file is not None:
            env["FATIGUE_BENCH_LINK_KEY_FILE"] = str(key_file)
        if "--watchdog-periods" not in args:  # a stalled virtual CPU must not trip it
            args = ("--watchdog-periods", "500", *args)
        self.proc = subprocess.Popen(
            [str(exe), "--plant", str(plant), "--listen", "127.0.0.1:0", *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        )  # fmt: skip
        line = read_line(self.proc)
        if not line.startswith("listening on"):
            self.proc.kill()
            pytest.fail(line + self.proc.communicate(timeout=30)[1])
        self.port = int(line.rsplit(":", 1)[1])
        self.banner = [read_line(self.proc).strip() for _ in range(2)]
        self.realtime = "SCHED_FIFO priority" in self.banner[0]

    def __enter__(self) -> CDevice:
        return self

    def __exit__(self, *exc) -> None:
        if self.alive():
            self.stop()

    @property
    def url(self) -> str:
        return f"udp://127.0.0.1:{self.port}"

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 30) -> tuple[int, str, str]:
        """SIGTERM, then its exit code and output (what the sanitizers said included)."""
        if self.alive():
            self.proc.terminate()
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        return self.proc.returncode, out, err


def wait_for(path: Path, timeout: float = 60) -> None:
    t0 = time.time()
    while not os.path.exists(path):
        if time.time() - t0 > timeout:
            pytest.fail(f"{path} never appeared")
        time.sleep(0.05)
