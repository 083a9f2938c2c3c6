"""Sweeps: a 2 x 2 grid on the local pool and on a dask LocalCluster, failures, resume."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pandas as pd
import pytest

from .support.cli import cli, start, wait_rows
from .test_profiles import run_cli

#: subprocesses, real time or sweeps: not in the fast lane (pytest -m 'not slow')
pytestmark = pytest.mark.slow

GRID = [
    "--vary",
    "references.switch.threshold_m=0.2265,0.2268",
    "--vary",
    "control.force.bandwidth_hz=20:30:10",
]


def sweep(args, capsys):
    return run_cli(["sweep", "smoke", "--cycles", "3", *args], capsys)


@pytest.fixture(scope="module")
def local_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("sw") / "local"
    from fatigue_bench.cli.app import main

    with pytest.raises(SystemExit) as exc:
        main(["sweep", "smoke", "--cycles", "3", *GRID, "--out", str(out), "--workers", "2"])
    assert exc.value.code == 1  # the 0.2265 variants fail the paper's 14 N on the smoke run
    return out, pd.read_parquet(out / "variants.parquet")


def test_grid_on_the_local_pool(local_table):
    out, table = local_table
    assert len(table) == 4 and (table.status.isin(["completed", "failed-acceptance"])).all()
    assert sorted(table["references.switch.threshold_m"].unique()) == [0.2265, 0.2268]
    assert sorted(table["control.force.bandwidth_hz"].unique()) == [20.0, 30.0]
    for vid in table.id:  # every variant is an ordinary run folder
        man = json.loads((out / "variants" / vid / "manifest.json").read_text())
        assert man["completed_cycles"] == 3
    assert (out / "report.html").is_file() and (out / "variants.csv").is_file()
    assert any((out / "figures").glob("sweep-*.png"))


def test_local_cluster_gives_the_identical_table(local_table, tmp_path, capsys):
    from distributed import LocalCluster

    _, table = local_table
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        code, text = sweep(
            [*GRID, "--out", str(tmp_path / "cl"), "--scheduler", cluster.scheduler_address], capsys
        )
    assert code == 1, text
    other = pd.read_parquet(tmp_path / "cl" / "variants.parquet")
    pd.testing.assert_frame_equal(table, other, check_exact=True)
    for vid, status in zip(other.id, other.status, strict=True):  # a line per variant
        assert f"{vid} {status}" in text
    assert "4/4 variants" in text


def test_a_failed_variant_does_not_stop_the_others(tmp_path, capsys):
    code, text = sweep(
        ["--vary", "references.switch.threshold_m=0.2265,0.3", "--out", str(tmp_path / "sw")],
        capsys,
    )
    assert code == 2  # a variant is invalid
    table = pd.read_parquet(tmp_path / "sw" / "variants.parquet").set_index(
        "references.switch.threshold_m"
    )
    assert table.loc[0.3, "status"] == "invalid" and "outside the move" in table.loc[0.3, "reason"]
    assert table.loc[0.2265, "status"] in ("completed", "failed-acceptance")
    assert "v0002: invalid" in text
    assert "v0002 invalid" in text and "outside the move" in text  # said as it happened


def test_quiet_sweep_prints_the_outcome_only(tmp_path, capsys):
    code, text = sweep(
        ["--vary", "references.switch.threshold_m=0.2265,0.2268", "--out", str(tmp_path / "q")]
        + ["--quiet"],
        capsys,
    )
    assert code == 1, text  # 0.2265 fails acceptance
    assert "2 of 2 variants ran" in text and "v0001 " not in text and "variants in" not in text


def test_a_bad_metric_is_refused_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "m"
    code, text = sweep(
        ["--vary", "references.switch.threshold_m=0.2265", "--metric", "force_max", "--out"]
        + [str(out)],
        capsys,
    )
    assert code == 2 and "force_max_err_n_max" in text and "Traceback" not in text
    assert not out.exists()


def test_resume_skips_completed_variants(tmp_path, capsys):
    out = tmp_path / "sw"
    code, _ = sweep(
        ["--vary", "references.switch.threshold_m=0.2265,0.2268", "--out", str(out)], capsys
    )
    first = json.loads((out / "variants" / "v0001" / "manifest.json").read_text())
    import shutil

    shutil.rmtree(out / "variants" / "v0002")
    code, text = run_cli(["sweep", "--resume", str(out)], capsys)
    assert code == 1, text
    again = json.loads((out / "variants" / "v0001" / "manifest.json").read_text())
    assert again["sessions"] == first["sessions"]  # skipped, not re-run
    assert len(pd.read_parquet(out / "variants.parquet")) == 2


def test_a_variant_that_lost_its_summary_is_finished_again_and_an_edited_one_is_named(
    tmp_path, capsys
):
    """The issue's probes: a completed variant whose summary.json was deleted is written
    again from its journal (by the sweep's resume and by the run's own), and a completed
    variant whose profile.yaml was edited since it ran is not taken as it stands."""
    out = tmp_path / "sw"
    vary = ["--vary", "control.force.bandwidth_hz=20,30,40", "--out", str(out)]
    code, text = sweep(vary, capsys)
    assert code == 0, text
    v = out / "variants"
    table = pd.read_parquet(out / "variants.parquet").set_index("id")
    (v / "v0002" / "summary.json").unlink()
    (v / "v0003" / "summary.json").unlink()
    prof = v / "v0001" / "profile.yaml"
    prof.write_text(prof.read_text().replace("bandwidth_hz: 20.0", "bandwidth_hz: 25.0"))
    code, text = run_cli(["run", "--resume", str(v / "v0003")], capsys)
    assert code == 0 and (v / "v0003" / "summary.json").is_file(), text
    code, text = run_cli(["sweep", "--resume", str(out)], capsys)
    again = pd.read_parquet(out / "variants.parquet").set_index("id")
    assert (v / "v0002" / "summary.json").is_file()
    for vid in ("v0002", "v0003"):
        assert again.loc[vid, "status"] == "completed"
        assert again.loc[vid, "pos_mae_mm_mean"] == table.loc[vid, "pos_mae_mm_mean"]
    row = again.loc["v0001"]
    assert row.status == "invalid" and "control.force.bandwidth_hz: 20.0 -> 25.0" in row.reason
    assert code == 2 and "v0001: invalid" in text, text
    man = json.loads((v / "v0002" / "manifest.json").read_text())
    assert "summary.json missing: written again from the journal" in str(man["sessions"][-1])


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--vary", "references.swich.threshold_m=0.2265"], "Did you mean 'switch'"),
        (["--vary", "threshold"], "is not KEY=VALUE"),
        (["--vary", "bench.mass_kg=1:0:1"], "STOP >= START"),
        (["--disperse", "bench.mass_kg=5%"], "+-X%"),
        (["--scheduler", "udp://nowhere"], "valid: processes"),
    ],
)
def test_bad_sweep_options_exit_2(args, expected, tmp_path, capsys):
    code, text = sweep([*args, "--out", str(tmp_path / "x")], capsys)
    assert code == 2 and expected in text and "Traceback" not in text


def test_dispersion_is_seeded(tmp_path):
    from fatigue_bench.profile import load_profile
    from fatigue_bench.sweep.runs import build_variants

    base = load_profile("smoke")
    a = build_variants(base, {}, {"bench.mass_kg": 0.05}, 4, 1)
    b = build_variants(base, {}, {"bench.mass_kg": 0.05}, 4, 1)
    assert a == b and len(a) == 4
    masses = [v["params"]["bench.mass_kg"] for v in a]
    assert all(17 * 0.95 <= m <= 17 * 1.05 for m in masses) and len(set(masses)) == 4


def _outliving(procs, timeout: float = 30.0) -> list:
    """The processes still running (not gone, not a zombie) after up to ``timeout`` s."""
    import psutil

    def running(p) -> bool:
        try:
            return p.status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    t0 = time.time()
    while (alive := [p for p in procs if running(p)]) and time.time() - t0 < timeout:
        time.sleep(0.05)
    return [(p.pid, p.status(), " ".join(p.cmdline()[:4])) for p in alive]


LONG = ["sweep", "smoke", "--vary", "references.switch.threshold_m=0.2265,0.2268"]
LONG += ["--cycles", "400", "--workers", "2", "--quiet"]


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory) -> Path:
    """The uninterrupted sweep that every interrupted one, resumed, must equal."""
    out = tmp_path_factory.mktemp("ref") / "sw"
    r = cli(*LONG, "--out", str(out))
    assert r.returncode == 1, r.stderr  # 0.2265 fails acceptance
    return out


@pytest.mark.parametrize(
    "sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["SIGINT", "SIGTERM", "SIGKILL"]
)
def test_a_signal_stops_the_workers_and_resume_is_identical(long_reference, tmp_path, sig):
    """The signal goes to the sweep's own process only (as from kill, or a job scheduler)."""
    import psutil

    ref = long_reference
    out = tmp_path / "sw"
    proc = start(*LONG, "--out", str(out))
    wait_rows(out / "variants" / "v0001" / "cycles.csv", 20, proc)
    pool = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    assert not _outliving(pool), "sweep workers outlived the sweep"
    man = json.loads((out / "variants" / "v0001" / "manifest.json").read_text())
    assert man["status"] == "interrupted" and 20 <= man["completed_cycles"] < 400
    if sig == signal.SIGKILL:  # the workers saw their sweep die and stopped, cycles kept
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == 3, stderr
        assert f"fatigue-bench sweep --resume {out}" in stderr and "Traceback" not in stderr
        table = pd.read_parquet(out / "variants.parquet")
        assert (table.status == "interrupted").all()  # the workers stopped: nothing ran on
    r = cli("sweep", "--resume", str(out), "--quiet")
    assert r.returncode == 1, r.stderr
    for vid in ("v0001", "v0002"):
        a = pd.read_parquet(ref / "variants" / vid / "cycles.parquet")
        b = pd.read_parquet(out / "variants" / vid / "cycles.parquet")
        pd.testing.assert_frame_equal(a, b, check_exact=True)
    table = pd.read_parquet(ref / "variants.parquet")
    pd.testing.assert_frame_equal(
        table, pd.read_parquet(out / "variants.parquet"), check_exact=True
    )


@pytest.mark.parametrize(
    "text, where, expected",
    [  # the file starts with "profile: smoke" on line 1
        ("cycles: abc\n", ":2:1: field 'cycles'", "valid integer"),
        ("cycles: 2\nvary: 5\n", ":3:1: field 'vary'", "valid dictionary"),
        ("samples: x\n", ":2:1: field 'samples'", "valid integer"),
        ("seed: -1\n", ":2:1: field 'seed'", "greater than or equal to 0"),
        ("cycles: 2\nbogus: 1\n", ":3:1: field 'bogus'", "valid keys: profile, cycles"),
        (
            "vary:\n  references.switch.threshold_m: '0.2266:x:1'\n",
            ":3:3: field 'vary.references.switch.threshold_m'",
            "START:STOP:STEP of three numbers",
        ),
        ("disperse:\n  bench.mass_kg: '5%'\n", ":3:3: field 'disperse.bench.mass_kg'", "+-X%"),
        (
            "vary:\n  design: [card, guessed]\n",
            ":3:3: field 'vary.design'",
            "design 'guessed' is not one of card, identified",
        ),
        (
            "vary:\n  references.swich.threshold_m: [0.2266]\n",
            ": field 'references.swich.threshold_m'",
            "Did you mean 'switch'",
        ),
    ],
)
def test_a_wrong_study_file_names_file_line_and_field(text, where, expected, tmp_path, capsys):
    study = tmp_path / "study.yaml"
    study.write_text("profile: smoke\n" + text)
    out = tmp_path / "out"
    code, msg = run_cli(["sweep", "--study", str(study), "--out", str(out)], capsys)
    assert code == 2 and "Traceback" not in msg, msg
    assert f"{study}{where}" in msg and expected in msg, msg
    assert not out.exists()


def test_a_plain_plateau_sweep_of_a_specimen_is_ranked_by_the_load_and_is_no_sn_study(
    tmp_path, capsys
):
    """Issue 32, item 8: a load-controlled profile judges the load, not the chambers'
    force, and a sweep that tests no specimen to failure or run-out prints no S-N fit."""
    from fatigue_bench.campaign.inputs import load_checked
    from fatigue_bench.sweep.plan import default_metric

    assert default_metric(load_checked("brun2000")) == "force_max_err_n_max"
    assert default_metric(load_checked("specimen")) == "load_max_err_n_max"
    out = tmp_path / "plateau"
    vary = ["--vary", "references.force.plateau_n=200,250"]
    code, text = run_cli(["sweep", "specimen", "--cycles", "2", *vary, "--out", str(out)], capsys)
    assert code in (0, 1), text
    assert "S-N" not in text and "E739" not in text, text
    assert json.loads((out / "sweep.json").read_text())["metric"] == "load_max_err_n_max"


def _started(tag: int) -> tuple[int, float]:
    time.sleep(0.01)
    return tag, time.time()


def test_the_costliest_variants_start_first_on_the_local_pool():
    """On one worker the variants start in the order of their expected cost, the costliest
    first: dask's local scheduler breaks ties between ready tasks by key, and a variant's
    key is its rank (a dask that ordered otherwise would fail here, not idle a worker)."""
    from fatigue_bench.sweep.workers import on_processes

    costs = [3.0, 500.0, 41.0, 500.0, 7.0, 120.0]
    rows = on_processes(_started, [(i,) for i in range(6)], costs, 1, lambda row: None)
    assert [tag for tag, _ in rows] == list(range(6))  # each row in its variant's place
    started = [tag for tag, _ in sorted(rows, key=lambda r: r[1])]
    assert started == [1, 3, 5, 2, 4, 0]  # ties: the one listed first


def test_a_variants_expected_cycles_follow_its_specimens_life():
    from fatigue_bench.campaign.inputs import load_checked
    from fatigue_bench.plant.specimen import cycles_to_failure
    from fatigue_bench.profile.loader import plain
    from fatigue_bench.sweep.workers import expected_cycles

    base = plain(load_checked("sn-specimen"))
    law = base["bench"]["structure"]["damage"]
    at_300 = cycles_to_failure(300.0, law["reference_force_n"], law["reference_cycles"],
                               law["exponent"], 1.0 - law["failure_stiffness_ratio"])  # fmt: skip
    top = expected_cycles(base, 500, {"references.force.plateau_n": 300.0})
    assert top == pytest.approx(at_300 + 1.0) and top < 100
    longer = {"references.force.plateau_n": 300.0, "bench.structure.damage.reference_cycles":
              10 * law["reference_cycles"]}  # fmt: skip
    assert expected_cycles(base, 500, longer) > top
    assert expected_cycles(base, 500, {"references.force.plateau_n": 150.0}) == 500.0
    assert expected_cycles(plain(load_checked("brun2000")), 40, {}) == 40.0
