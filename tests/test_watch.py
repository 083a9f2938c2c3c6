"""``fatigue-bench watch``: a run followed from its folder alone."""

from __future__ import annotations

import json
import re
import time

import numpy as np
from rich.console import Console

from fatigue_bench.outputs.watch import read_state, render, sparkline

from .support.cli import cli, start


def test_the_view_of_a_folder_says_progress_breaches_and_trends(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({
        "profile": "p", "status": "running", "planned_cycles": 10,
        "sessions": [{"started_utc": "2026-12-18T07:00:00Z", "from_cycle": 1}]}))  # fmt: skip
    (tmp_path / "profile.yaml").write_text("acceptance:\n  pos_mae_mm: {max: 1.6}\n")
    mae = [0.5, 0.6, 1.9, 0.7]
    rows = ["cycle,pos_mae_mm,load_mae_n,jitter_p99_us"]
    rows += [f"{i + 1},{m},{2 + i},nan" for i, m in enumerate(mae)]
    (tmp_path / "cycles.csv").write_text("\n".join(rows) + "\n")
    s = read_state(tmp_path)
    assert (s.done, s.planned, s.failing, s.running) == (4, 10, 1, True)
    assert s.breaches == [(3, "pos_mae_mm", 1.9, "<= 1.6")]
    console = Console(width=100, record=True)
    console.print(render(s))
    text = console.export_text()
    assert "4/10 cycles" in text and "1 of 4 cycles so far fail a limit" in text
    assert "cycle 3: pos_mae_mm = 1.9 (limit <= 1.6)" in text
    lines = text.splitlines()
    assert lines.index(next(x for x in lines if x.startswith("load_mae_n"))) < lines.index(
        next(x for x in lines if x.startswith("pos_mae_mm"))
    )  # the load first
    assert "link:" not in text  # no link columns on a simulated run
    assert sparkline(np.array([0.0, 1.0, 2.0])) == "▁▅█"


def test_watch_follows_a_run_to_its_end_and_exits_with_its_code(tmp_path):
    out = tmp_path / "run"
    run = start("run", "smoke", "--cycles", "300", "--out", str(out), "--no-report", "--quiet")
    deadline = time.time() + 120
    while not (out / "manifest.json").exists() and time.time() < deadline:
        time.sleep(0.05)
    r = cli("watch", str(out), "--interval", "0.1")
    run.communicate(timeout=300)
    assert r.returncode == run.returncode == 0, r.stdout + r.stderr
    assert "completed - 300/300 cycles in" in r.stdout and "every cycle passes" in r.stdout
    assert cli("watch", str(tmp_path)).returncode == 2  # not a run folder
    never = cli("watch", str(tmp_path / "never"), "--wait", "0.5")
    assert never.returncode == 2 and "waited 0.5 s for it to appear" in never.stderr


def test_watch_waits_while_a_live_run_writes_its_folder_before_the_manifest(tmp_path):
    """A run locks its folder and writes profile.yaml before manifest.json: a watch that
    looks in between waits (it had refused the folder as no run's)."""
    from fatigue_bench.store.files import FolderLock

    folder = tmp_path / "run"
    folder.mkdir()
    lock = FolderLock(folder)
    lock.acquire("fatigue-bench run", "2026-12-23T00:00:00Z")  # this process: alive
    (folder / "profile.yaml").write_text("name: x\n")
    try:
        r = cli("watch", str(folder), "--wait", "1")
    finally:
        lock.release()
    assert r.returncode == 2 and "waited 1 s for it to appear" in r.stderr, r.stderr
    assert r.stdout.startswith(f"waiting for {folder} to appear")


def test_watch_waits_for_the_folder_and_prints_a_line_a_cycle_to_a_pipe(tmp_path):
    """Started before the run, written to a pipe: it waits for the folder, prints progress
    as the cycles come (not only at the end), and its last line ends (issue 32, item 3)."""
    out = tmp_path / "run"
    watch = start("watch", str(out), "--interval", "0.2", "--wait", "600")
    time.sleep(1.0)
    run = start("run", "smoke", "--cycles", "400", "--out", str(out), "--no-report", "--quiet")
    run.communicate(timeout=300)
    text, err = watch.communicate(timeout=120)
    assert watch.returncode == 0, text + err
    assert text.startswith(f"waiting for {out} to appear")
    progress = [line for line in text.splitlines() if "/400 cycles" in line and "time left" in line]
    assert len(progress) >= 2, text
    assert "completed - 400/400 cycles in" in text and text.endswith("\n")


def test_watch_says_a_run_whose_process_died_has_crashed(tmp_path):
    import signal

    from .support.cli import wait_rows

    out = tmp_path / "run"
    run = start("run", "smoke", "--cycles", "5000", "--out", str(out), "--no-report", "--quiet")
    wait_rows(out / "cycles.csv", 3, run)
    run.send_signal(signal.SIGKILL)
    run.communicate(timeout=60)
    r = cli("watch", str(out), "--once")
    assert r.returncode == 3, r.stdout + r.stderr
    assert "crashed" in r.stdout and f"fatigue-bench run --resume {out}" in r.stdout.replace(
        "\n", ""
    )


def test_report_draws_a_partial_report_of_a_run_whose_process_died(tmp_path):
    """The user guide says report draws a partial report of such a run, and says so
    (issue 32, item 4)."""
    import signal

    from .support.cli import wait_rows

    out = tmp_path / "run"
    run = start("run", "smoke", "--cycles", "5000", "--out", str(out), "--no-report", "--quiet")
    wait_rows(out / "cycles.csv", 3, run)
    run.send_signal(signal.SIGKILL)
    run.communicate(timeout=60)
    r = cli("report", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    assert re.search(r"\(\d+ figures in \d+\.\d s\)", r.stdout), r.stdout  # issue 32, item 9
    html = (out / "report.html").read_text()
    md = (out / "summary.md").read_text()
    assert "a partial run" in html and "A partial report" in md
    assert "pos_mae_mm" in md


def test_watch_draws_the_last_cycles_load_in_the_terminal(tmp_path):
    """Issue 32: a live loop, the load against displacement and against time, drawn in the
    terminal from the live trace the run replaces at most once a second."""
    out = tmp_path / "run"
    r = cli("run", "smoke", "--cycles", "3", "--out", str(out), "--no-report", "--quiet")
    assert r.returncode == 0, r.stderr
    assert read_state(out).live is None  # read only to be drawn
    s = read_state(out, live=True)
    assert s.live is not None and set(s.live) >= {"t_s", "y_meas_m", "load_meas_n", "f_ref_n"}
    console = Console(width=110, record=True)
    console.print(render(s, plots=True, width=110))
    text = console.export_text()
    assert re.search(r"cycle [123]: load \(N\) vs position \(mm\), loaded", text), text
    assert re.search(r"cycle [123]: load \(N\) vs time \(s\)", text) and "asked" in text
    assert max(len(line) for line in text.splitlines()) <= 110
    console = Console(width=110, record=True)
    console.print(render(s))  # not asked for (a pipe, --no-plots): no plot
    assert "vs time" not in console.export_text()
    from fatigue_bench.store.record import RunRecord  # noqa: F401  (the report ignores it)
    from fatigue_bench.store.rundir import RunFolder

    assert RunFolder.open(out).read().traced_cycles() == [1, 2, 3]
