"""Pause and hold (issue 32): a running campaign held at the end of its cycle and continued,
in the same process and session, on the simulated bench and over the hardware link."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest

from .support.cli import cli, start, wait_rows
from .test_profiles import run_cli

pytestmark = pytest.mark.slow
LINK = str(Path(__file__).parent / "data" / "link-quick.yaml")


def _rows(folder: Path) -> int:
    return len((folder / "cycles.csv").read_text().splitlines()) - 1


def _pauses(folder: Path) -> list[dict]:
    return json.loads((folder / "manifest.json").read_text())["sessions"][-1].get("pauses", [])


def _hold_a_while(folder: Path, run, seconds: float, capsys) -> dict:
    """pause, check nothing runs for ``seconds``, continue; the hold as the manifest says.
    (The commands run in this process: what they say is what a terminal shows.)"""
    code, text = run_cli(["pause", str(folder), "--wait", "120"], capsys)
    assert code == 0 and "held after cycle" in text, text
    held = _rows(folder)
    time.sleep(seconds)
    assert _rows(folder) == held and run.poll() is None  # held: no cycle ran, the run lives
    code, text = run_cli(["watch", str(folder), "--once"], capsys)
    assert "paused for" in text and f"after cycle {held}" in text, text
    code, text = run_cli(["pause", str(folder)], capsys)
    assert code == 2 and "is held already" in text
    code, text = run_cli(["continue", str(folder)], capsys)
    assert code == 0 and "continued" in text, text
    return {"after": held}


def test_a_simulated_run_holds_and_goes_on_in_the_same_session(tmp_path, capsys):
    out = tmp_path / "run"
    run = start("run", "smoke", "--cycles", "100000", "--out", str(out), "--no-report", "--quiet")
    try:
        wait_rows(out / "cycles.csv", 3, run)
        held = _hold_a_while(out, run, 1.5, capsys)
        wait_rows(out / "cycles.csv", held["after"] + 3, run)  # it went on
    finally:
        run.send_signal(signal.SIGINT)
        run.communicate(timeout=120)
    man = json.loads((out / "manifest.json").read_text())
    assert len(man["sessions"]) == 1  # the same session
    (p,) = man["sessions"][0]["pauses"]
    assert p["after_cycle"] == held["after"] and p["mode"] == "under-control"
    assert p["held_s"] >= 1.5 and p["to_utc"] >= p["from_utc"]
    assert not (out / "hold.json").exists()
    done = cli("continue", str(out))
    assert done.returncode == 2 and "no run is going on there" in done.stderr


def test_a_host_executed_link_run_holds_in_the_safe_state_and_a_device_executed_one_under_control(
    tmp_path, capsys
):
    emu = start("emulate", LINK, "--listen", "127.0.0.1:0", "--watchdog-periods", "500")
    try:
        port = int(emu.stdout.readline().rsplit(":", 1)[1])
        at = f"udp://127.0.0.1:{port}"
        for mode, url in (("safe-state", at), ("under-control", f"{at}?executes=device")):
            out = tmp_path / mode
            run = start("run", LINK, "--cycles", "2", "--plant", url, "--out", str(out),
                        "--no-report", "--quiet", "--set", f"campaign.hold={mode}")  # fmt: skip
            deadline = time.time() + 120
            while not (out / "manifest.json").exists() and time.time() < deadline:
                time.sleep(0.05)  # asked before the first cycle ends: held before the last
            _hold_a_while(out, run, 1.0, capsys)
            run.communicate(timeout=180)
            assert run.returncode in (0, 1), run.stderr.read() if run.stderr else ""
            (p,) = _pauses(out)
            assert p["mode"] == mode and p["after_cycle"] in (0, 1) and "refused" not in p
            assert ("homing" in p) == (mode == "safe-state")  # back to the start, then on
            assert json.loads((out / "manifest.json").read_text())["completed_cycles"] == 2
    finally:
        emu.terminate()
        emu.communicate(timeout=30)
