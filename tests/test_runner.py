"""``fatigue-bench run`` end to end: outputs, acceptance, interruption, crash and resume."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.control.record import REC_NAMES
from fatigue_bench.spec.statistics import STATISTICS

from .support.cli import cli, start, wait_rows
from .test_profiles import run_cli

#: subprocesses, real time or sweeps: not in the fast lane (pytest -m 'not slow')
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory) -> Path:
    """An uninterrupted 400-cycle smoke run (the reference for resume)."""
    out = tmp_path_factory.mktemp("ref") / "run"
    r = cli("run", "smoke", "--cycles", "400", "--out", str(out), "--quiet")
    assert r.returncode in (0, 1), r.stderr
    return out


def test_outputs_match_their_schema(reference_run):
    run = reference_run
    table = pq.read_table(run / "cycles.parquet").to_pandas()
    assert list(table.columns) == list(STATISTICS)
    assert table["cycle"].tolist() == list(range(1, 401))
    assert str(table["cycle"].dtype) == "int64"
    assert all(str(table[c].dtype) == "float64" for c in STATISTICS if c != "cycle")
    # the CSV mirror holds the same numbers, exactly
    csv = pd.read_csv(run / "cycles.csv", engine="pyarrow")
    pd.testing.assert_frame_equal(csv, table, check_exact=True)
    man = json.loads((run / "manifest.json").read_text())
    for key in (
        "version",
        "dependencies",
        "seed",
        "started_utc",
        "ended_utc",
        "status",
        "reason",
        "planned_cycles",
        "completed_cycles",
        "sessions",
    ):
        assert key in man
    assert man["status"] in ("completed", "failed-acceptance")
    assert man["completed_cycles"] == 400
    summ = json.loads((run / "summary.json").read_text())
    assert summ["statistics"]["pos_mae_mm"]["count"] == 400
    assert set(summ["acceptance"]) >= {"passed", "failing_cycles", "limits"}
    # traces: first, last, 1-2-5 per decade, and the worst cycle
    names = {p.name for p in (run / "traces").iterdir()}
    for c in (1, 2, 5, 10, 20, 50, 100, 200, 400):
        assert f"cycle-{c:06d}.parquet" in names
    worst = summ["worst"]["cycle"]
    assert f"cycle-{worst:06d}.parquet" in names
    assert worst == int(table.loc[table.force_max_err_n.idxmax(), "cycle"])
    trace = pq.read_table(run / "traces" / "cycle-000001.parquet").to_pandas()
    for col in ("t_s", "y_d_m", "f_d_n", *REC_NAMES):
        assert col in trace
    # one row per control period of the cycle, which the resolved profile defines
    from fatigue_bench.campaign.inputs import load_checked

    ref = assembly.cycle_reference(load_checked(run / "profile.yaml"))
    assert len(trace) == ref.n > 5000
    assert trace["t_s"].to_numpy() == pytest.approx(ref.dt * np.arange(ref.n))
    # the resolved profile is itself a loadable profile
    assert cli("validate", str(run / "profile.yaml")).returncode == 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_then_resume_is_identical(reference_run, tmp_path, sig):
    out = tmp_path / "run"
    proc = start("run", "smoke", "--cycles", "400", "--out", str(out), "--quiet", "--no-report")
    wait_rows(out / "cycles.csv", 30, proc)
    proc.send_signal(sig)
    stdout, _ = proc.communicate(timeout=60)
    assert proc.returncode == 3
    assert "fatigue-bench run --resume" in stdout
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted" and 30 <= man["completed_cycles"] < 400
    assert len(pd.read_parquet(out / "cycles.parquet")) == man["completed_cycles"]
    r = cli("run", "--resume", str(out), "--quiet", "--no-report")  # the table, not the report
    assert r.returncode in (0, 1), r.stderr
    a = pd.read_parquet(reference_run / "cycles.parquet")
    b = pd.read_parquet(out / "cycles.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_a_second_ctrl_c_skips_the_report_and_keeps_the_data(tmp_path):
    """The first Ctrl-C ends the run and draws the report, saying a second one skips it;
    the second leaves every completed cycle and says how to draw the report later.

    The second Ctrl-C races the drawing (a few seconds): on a loaded machine this process
    may see the "drawing" line so late that the report is done before its Ctrl-C lands.
    That is the right outcome too (checked), and the scenario is tried again, up to three
    times, until a Ctrl-C lands in the drawing."""
    for attempt in range(3):
        out = tmp_path / f"run{attempt}"
        said, stdout, code = _two_ctrl_c(out)
        words = "".join("".join(said).split())  # the terminal may wrap the line anywhere
        assert code == 3, "".join(said) + stdout
        assert "fatigue-bench run --resume" in stdout, stdout
        man = json.loads((out / "manifest.json").read_text())
        assert man["status"] == "interrupted"
        assert len(pd.read_parquet(out / "cycles.parquet")) == man["completed_cycles"] >= 30
        if "report: " in stdout:  # drawn before the second Ctrl-C: too late to skip it
            assert (out / "report.html").exists()
            continue
        assert "reportskipped(interrupted);thedataisintact:drawitwith" in words, words + stdout
        assert f"'fatigue-benchreport{out}'" in words
        assert not (out / "report.html").exists()
        return
    pytest.fail("the second Ctrl-C came after the report was drawn, three times")


def _two_ctrl_c(out):
    """A run stopped by Ctrl-C, and Ctrl-C again once it says it draws the report: what
    it wrote to stderr (lines), to stdout, and its exit code."""
    import threading

    proc = start("run", "smoke", "--cycles", "400", "--out", str(out), "--quiet")
    wait_rows(out / "cycles.csv", 30, proc)
    said, drawing = [], threading.Event()

    def read():
        for line in proc.stderr:
            said.append(line)
            drawing.set() if "drawing the report (Ctrl-C again to skip it)" in line else None

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    proc.send_signal(signal.SIGINT)
    assert drawing.wait(120), "".join(said)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=120)
    reader.join(30)
    stdout = proc.stdout.read()
    proc.stdout.close(), proc.stderr.close()
    return said, stdout, proc.returncode


def test_kill_9_loses_at_most_the_cycle_in_progress_and_resumes(reference_run, tmp_path):
    out = tmp_path / "run"
    proc = start("run", "smoke", "--cycles", "400", "--out", str(out), "--quiet")
    wait_rows(out / "cycles.csv", 40, proc)
    proc.kill()
    proc.communicate(timeout=30)
    rows = len((out / "cycles.csv").read_text().splitlines()) - 1
    assert rows >= 40  # at most the cycle in progress lost: the journal is a record ahead
    r = cli("run", "--resume", str(out), "--quiet")
    assert r.returncode in (0, 1), r.stderr
    a = pd.read_parquet(reference_run / "cycles.parquet")
    b = pd.read_parquet(out / "cycles.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_acceptance_failure_exits_1_and_lists_cycles(tmp_path):
    prof = tmp_path / "strict.yaml"
    prof.write_text("extends: smoke\nname: strict\nacceptance:\n  pos_mae_mm: {max: 0.01}\n")
    out = tmp_path / "run"
    r = cli("run", str(prof), "--out", str(out))
    assert r.returncode == 1
    assert "failed acceptance" in r.stdout and "failing cycles: 1, 2, 3" in r.stdout
    summ = json.loads((out / "summary.json").read_text())
    assert summ["acceptance"]["limits"]["pos_mae_mm"]["failing_cycles"] == 3
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed-acceptance"


def test_passing_run_exits_0(tmp_path):
    prof = tmp_path / "loose.yaml"
    prof.write_text("extends: smoke\nname: loose\nacceptance:\n  force_max_err_n: {max: 30}\n")
    r = cli("run", str(prof), "--out", str(tmp_path / "run"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "every cycle passed" in r.stdout


def test_run_folder_is_never_overwritten(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "cycles.csv").write_text("precious\n")
    r = cli("run", "smoke", "--out", str(out))
    assert r.returncode == 2
    assert "never overwritten" in r.stderr and "Traceback" not in r.stderr
    assert "--resume" not in r.stderr  # not a run folder: resuming it is no advice
    assert (out / "cycles.csv").read_text() == "precious\n"


def test_an_earlier_run_folder_is_not_overwritten_either(reference_run):
    before = (reference_run / "cycles.parquet").read_bytes()
    r = cli("run", "smoke", "--out", str(reference_run))
    assert r.returncode == 2 and f"--resume {reference_run}" in r.stderr
    assert (reference_run / "cycles.parquet").read_bytes() == before


def test_default_folders_do_not_collide(tmp_path):
    from fatigue_bench.store.rundir import new_run_dir

    first = new_run_dir(tmp_path, "x")
    first.mkdir()
    second = new_run_dir(tmp_path, "x")
    assert second != first and not second.exists()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["run", "--resume", "/nonexistent/run"], "not a resumable run folder"),
        (["run", "smoke", "--resume", "."], "give no PROFILE"),
        (["run", "smoke", "--set", "references.swich.threshold_m=0.2265"], "Did you mean 'switch'"),
        (["run", "nosuchprofile"], "not a bundled profile"),
        (["run", "smoke", "--set", "threshold"], "is not KEY=VALUE"),
        (["run", "smoke", "--cycles", "0"], "field 'campaign.cycles'"),
        (["run", "smoke", "--cycles", "20000000"], "<= 10000000"),
        (["run", "smoke", "--set", "references.switch.threshold_m=0.3"], "outside the move"),
        (["run", "smoke", "--set", "campaign.cycles=many"], "campaign.cycles"),
        (["run", "--resume", ".", "--set", "campaign.seed=1"], "give no PROFILE, --seed, --set"),
    ],
)
def test_bad_run_options_exit_2(args, expected, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # in the test's process: an exception would raise here
    code, out = run_cli(args, capsys)
    assert code == 2 and expected in out
    assert not (tmp_path / "reports").exists()  # no run folder for a run that never started


def test_set_overrides_a_key_for_the_run(tmp_path):
    out = tmp_path / "run"
    r = cli(
        "run",
        "smoke",
        "--cycles",
        "1",
        "--set",
        "references.switch.threshold_m=0.2265",
        "--set",
        "campaign.seed=7",
        "--out",
        str(out),
        "--no-report",
    )
    assert r.returncode in (0, 1), r.stderr
    # the paper's threshold: the run says up front what its switch does to the force limit
    assert "note: at the threshold (226.50 mm)" in r.stderr
    import yaml

    resolved = yaml.safe_load((out / "profile.yaml").read_text())
    assert resolved["references"]["switch"]["threshold_m"] == 0.2265
    assert resolved["campaign"]["seed"] == 7
    # the switch happens where the set threshold says, earlier than the profile's
    from fatigue_bench.campaign.inputs import load_checked as load_profile

    t = pd.read_parquet(out / "cycles.parquet").t_switch_force_s.iloc[0]
    ref = assembly.cycle_reference(load_profile(out / "profile.yaml"))
    assert t == pytest.approx(ref.k_switch_force * ref.dt, abs=1e-9)
    assert t < assembly.cycle_reference(load_profile("smoke")).k_switch_force * ref.dt


def test_a_stop_signal_during_the_final_table_write_is_the_runners(tmp_path):
    """pyarrow's own handler would cancel a long read or write on SIGTERM (ArrowCancelled)
    and lose the final write; the runner's handler must get the signal instead."""
    import threading

    from fatigue_bench.campaign.state import HEAD
    from fatigue_bench.store.journal import COLUMNS, Journal, JournalLayout

    journal = Journal(tmp_path, JournalLayout(1, 0, HEAD), csv=False)
    journal.start(np.zeros(HEAD.size), np.zeros(1), np.zeros(0))
    rows = 20_000
    for n in range(1, rows + 1):
        journal.append(n, np.r_[n, np.ones(len(COLUMNS) - 1)], np.zeros(HEAD.size), [0.0], [])
    seen = []
    old = signal.signal(signal.SIGTERM, lambda s, f: seen.append(s))
    try:
        for delay in (0.0, 0.002, 0.01, 0.03):
            timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGTERM))
            timer.start()
            assert journal.write_table(tmp_path / "cycles.parquet") == rows
            timer.join()
    finally:
        signal.signal(signal.SIGTERM, old)
        journal.close()
    assert len(seen) == 4
    assert pq.read_table(tmp_path / "cycles.parquet").num_rows == rows


@pytest.mark.parametrize("damage", ["state", "manifest"])
def test_a_damaged_run_folder_is_refused_not_rerun(reference_run, tmp_path, damage):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(reference_run, run)
    if damage == "state":
        (run / "journal.bin").write_bytes(b"garbage\n")
    else:
        (run / "manifest.json").write_text("{bad json")
    csv_before = (run / "cycles.csv").read_bytes()
    r = cli("run", "--resume", str(run), "--cycles", "500", "--quiet")
    assert r.returncode == 2 and "damaged" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert (run / "cycles.csv").read_bytes() == csv_before  # nothing rerun, nothing dropped


def test_on_end_runs_the_labs_command_with_the_runs_end_in_its_environment(tmp_path):
    """Issue 32: --on-end CMD, for a lab's mail or chat script; it cannot change the run's
    exit code."""
    told = tmp_path / "told.txt"
    out = tmp_path / "run"
    r = cli("run", "smoke", "--cycles", "2", "--out", str(out), "--no-report", "--quiet",
            "--on-end", f"env | grep ^FATIGUE_BENCH_ | sort > {told}; exit 7")  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    env = dict(line.split("=", 1) for line in told.read_text().splitlines())
    assert env["FATIGUE_BENCH_STATUS"] == "completed" and env["FATIGUE_BENCH_EXIT_CODE"] == "0"
    assert env["FATIGUE_BENCH_RUN_DIR"] == str(out) and env["FATIGUE_BENCH_CYCLES_DONE"] == "2"
    assert env["FATIGUE_BENCH_SUMMARY"] == f"smoke: every cycle passed - 2/2 cycles in {out}"
    assert "exited 7 (the run's exit code stays 0)" in " ".join(r.stderr.split())
    say = f"echo $FATIGUE_BENCH_FAILED_LIMITS $FATIGUE_BENCH_EXIT_CODE > {told}"
    strict = ["--set", "acceptance.pos_mae_mm.max=0.01"]
    failing = cli("run", "smoke", "--cycles", "1", "--out", str(tmp_path / "f"), "--no-report",
                  "--quiet", *strict, "--on-end", say)  # fmt: skip
    assert failing.returncode == 1 and told.read_text() == "pos_mae_mm 1\n"


def test_a_run_started_by_an_earlier_version_is_refused_as_such_and_an_edit_as_an_edit(
    reference_run,
):
    from fatigue_bench.campaign.inputs import load_checked
    from fatigue_bench.campaign.session import refuse_changes
    from fatigue_bench.profile.errors import InputError
    from fatigue_bench.store.rundir import RunFolder

    folder = RunFolder.open(reference_run)
    profile = load_checked(str(folder.profile_path))
    manifest = folder.read_manifest(sealed=True)
    refuse_changes(reference_run, manifest, profile)  # as it was sealed: goes on
    manifest.seal.profile_sha256 = "0" * 64
    older = manifest.model_copy(deep=True)
    for key in ("machine.id", "machine.load_cell"):  # keys an earlier version did not have
        older.resolved_profile.pop(key)
    with pytest.raises(InputError, match="started by an earlier fatigue-bench, whose profiles "
                                         "had no machine.id, machine.load_cell"):  # fmt: skip
        refuse_changes(reference_run, older, profile)
    edited = manifest.model_copy(deep=True)
    edited.resolved_profile["campaign.seed"] = 99
    with pytest.raises(InputError, match="was changed since the run started"):
        refuse_changes(reference_run, edited, profile)
