"""Fatigue science on the measured load: the cycle's load quantities and loop energy on
analytic signals, the streaming rainflow count against the reference library and the
standard's example, Miner's sum, and a campaign that carries the count across a resume."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import rainflow
import yaml

from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.campaign.session import new_run, resume_run
from fatigue_bench.fatigue.counting import RainflowCounter, SNCurve
from fatigue_bench.fatigue.sn_fit import fit_e739, fit_mle
from fatigue_bench.sim.simulated import SimulatedBench

from .support.cli import cli
from .support.statistics_reference import load_cycle, loop_energy
from .test_profiles import run_cli

ROOT = Path(__file__).resolve().parents[1]

#: ASTM E1049-85 (2017), Fig. 6: the rainflow example history and its count (X.4)
ASTM_HISTORY = [-2, 1, -3, 5, -1, 3, -4, 4, -2]
ASTM_COUNT = {3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5}


def counted(counter: RainflowCounter, pieces) -> dict[float, float]:
    """Range -> cycles: the closed cycles of every piece, then the residue's halves."""
    out: dict[float, float] = {}
    for piece in pieces:
        for a, b in counter.add(np.asarray(piece, dtype=float)):
            out[round(abs(b - a), 9)] = out.get(round(abs(b - a), 9), 0.0) + 1.0
    for r in counter.residue_ranges():
        out[round(r, 9)] = out.get(round(r, 9), 0.0) + 0.5
    return out


def integer_counter(low: int = -100, high: int = 100) -> RainflowCounter:
    """Classes one unit wide with integer midpoints: whole-number loads keep their value."""
    return RainflowCounter(low - 0.5, high + 0.5, classes=high - low + 1)


def test_the_standards_example_is_counted_as_the_standard_says():
    assert counted(integer_counter(), [ASTM_HISTORY]) == ASTM_COUNT
    assert dict(rainflow.count_cycles(ASTM_HISTORY)) == ASTM_COUNT  # the reference agrees
    # piece by piece, cut anywhere, the count is the same
    assert counted(integer_counter(), [ASTM_HISTORY[:4], ASTM_HISTORY[4:7], ASTM_HISTORY[7:]]) \
        == ASTM_COUNT  # fmt: skip


def test_a_long_history_counted_in_pieces_equals_the_reference_library():
    rng = np.random.default_rng(7)
    history = np.round(np.cumsum(rng.normal(0, 6, 30_000))).clip(-400, 400)
    reference = dict(rainflow.count_cycles(history))
    pieces = np.array_split(history, 97)  # cycles of uneven length, cut mid-ramp
    counter = integer_counter(-400, 400)
    ours = counted(counter, pieces)
    assert ours == pytest.approx(reference)
    assert counter.residue.size < 40  # the memory carried is the residue, not the history


def test_load_quantities_and_loop_energy_of_an_ellipse():
    theta = np.linspace(0.0, 2.0 * np.pi, 20_001)
    x0, a, f0, b = 2e-3, 0.4e-3, 300.0, 150.0  # m, m, N, N
    position = x0 + a * np.sin(theta)
    load = f0 + b * np.sin(theta + 0.3)  # the load leads: the loop encloses an area
    mean, amplitude, r = load_cycle(load)
    assert (mean, amplitude) == pytest.approx((f0, b), rel=1e-6)
    assert r == pytest.approx((f0 - b) / (f0 + b), rel=1e-6)
    # the ellipse x = a sin t, F = b sin(t + phi) encloses pi a b sin(phi)
    assert loop_energy(position, load) == pytest.approx(np.pi * a * b * np.sin(0.3), rel=1e-6)
    assert loop_energy(position[::-1], load[::-1]) < 0  # traversed the other way
    assert loop_energy(position, f0 + b * np.sin(theta)) == pytest.approx(0.0, abs=1e-9)
    assert np.isnan(load_cycle(np.zeros(10))[2])  # no load: no R ratio


def test_the_load_classes_have_no_load_at_a_midpoint_and_keep_round_ranges():
    from fatigue_bench.fatigue.counting import classified

    # the campaign's classes (-150 .. 1500 N in at most 1000): 2 N wide, centred on 0 N
    assert classified([0.0, 250.0, 25.0, -0.9, 1499.0], -150.0, 1500.0, 1000).tolist() == \
        [0.0, 250.0, 24.0, 0.0, 1500.0]  # fmt: skip
    counter = RainflowCounter(-150.0, 1500.0)
    closed = [counter.add(np.array([0.0, 250.0, 0.0])) for _ in range(4)]
    ranges = np.abs(np.diff(np.concatenate(closed), axis=1)).ravel()
    assert ranges.size == 3 and (ranges == 250.0).all()  # a 0 to 250 N load ranges 250 N
    assert counter.residue_ranges().tolist() == [250.0, 250.0]


def test_miner_sum_of_constant_amplitude_cycles():
    curve = SNCurve(reference_amplitude=125.0, reference_cycles=600.0, exponent=3.0)
    assert curve.damage(np.full(600, 250.0)) == pytest.approx(1.0)  # range 250 = amplitude 125
    assert curve.damage(np.full(75, 500.0)) == pytest.approx(1.0)  # twice the load, 1/8 life
    assert curve.damage(np.array([250.0]), 0.5) == pytest.approx(1 / 1200)
    assert curve.damage(np.zeros(0)) == 0.0


def _specimen(cycles: int):
    return apply_checked(
        load_checked("ageing-specimen"),
        {"campaign.cycles": cycles, "campaign.trace_every": 1000},
        "--set",
    )


def test_the_count_and_miner_damage_carry_over_a_resume_bit_for_bit(tmp_path):
    prof = _specimen(6)
    assert prof.specimen.sn_curve is not None
    whole = new_run(prof, SimulatedBench, out=tmp_path / "whole").run(lambda: False)
    done = {"n": 0}
    stopped = new_run(prof, SimulatedBench, out=tmp_path / "cut")
    stopped.run(lambda: done["n"] >= 3, lambda p: done.update(n=p.done))
    resume_run(tmp_path / "cut", load_checked, lambda _p: SimulatedBench).run()
    a = pd.read_parquet(whole.folder / "cycles.parquet")
    b = pd.read_parquet(tmp_path / "cut" / "cycles.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    # one loading per cycle, from no load to the plateau: Miner's sum grows by about
    # 1 / N(amplitude) a cycle against the stated curve (the life to the criterion)
    per_cycle = np.diff(a.miner_damage.to_numpy())
    expected = 1.0 / SNCurve(125.0, 140.6, 3.0).cycles_to_failure(a.load_amplitude_n[1:])
    assert per_cycle == pytest.approx(expected, rel=0.05)
    assert (a.load_r_ratio.abs() < 0.01).all() and (a.loop_energy_mj > 0).all()


def _synthetic(seed: int = 11, per_level: int = 40, runout: float = 2e6):
    """Lives drawn from a known line, log10 N = 12 - 3 log10 S, sigma 0.15, with the
    longest ones stopped as run-outs."""
    rng = np.random.default_rng(seed)
    s = np.repeat([60.0, 80.0, 100.0, 130.0, 160.0], per_level)
    n = 10 ** (12.0 - 3.0 * np.log10(s) + rng.normal(0.0, 0.15, s.size))
    failed = n < runout
    return s, np.minimum(n, runout), failed


def test_e739_recovers_a_known_line_and_its_band_holds_it():
    s, n, _ = _synthetic(runout=np.inf)
    fit = fit_e739(s, n)
    assert fit.exponent == pytest.approx(3.0, rel=0.03)
    assert fit.sigma == pytest.approx(0.15, rel=0.15)
    lo, hi = fit.band(s)
    truth = 10 ** (12.0 - 3.0 * np.log10(s))
    assert np.all((lo < truth) & (truth < hi))
    assert np.isnan(fit.band(np.array([30.0, 400.0]))[0]).all()  # never extrapolated


def test_run_outs_bias_e739_and_the_likelihood_fit_accounts_for_them():
    s, n, failed = _synthetic()
    assert 40 < (~failed).sum() < 80  # the lowest level all run-outs, the next about half
    e739 = fit_e739(s[failed], n[failed])
    mle = fit_mle(s, n, failed)
    assert (mle.failures, mle.runouts) == (failed.sum(), (~failed).sum())
    assert abs(mle.exponent - 3.0) < abs(e739.exponent - 3.0)  # E739 flattens the line
    assert abs(mle.exponent - 3.0) < 2.5 * np.sqrt(mle.cov[1, 1])  # within its own error
    assert mle.exponent == pytest.approx(3.0, rel=0.10)
    lo, hi = mle.band(s)
    truth = 10 ** (12.0 - 3.0 * np.log10(s))
    assert np.all((lo < truth) & (truth < hi))
    assert mle.sigma == pytest.approx(0.15, rel=0.2)


def test_lognormal_dispersion_draws_around_its_median_and_bad_ones_are_refused():
    from fatigue_bench.profile.errors import InputError
    from fatigue_bench.sweep.values import Dispersion, as_dispersion, parse_dispersion

    how = parse_dispersion("lognormal(0.3)")
    assert how == Dispersion("lognormal", 0.3) and how.text() == "lognormal(0.3)"
    rng = np.random.default_rng(0)
    draws = np.array([how.draw(600.0, rng) for _ in range(20_000)])
    assert np.median(draws) == pytest.approx(600.0, rel=0.02)
    assert np.std(np.log(draws)) == pytest.approx(0.3, rel=0.03)
    assert parse_dispersion("+-5%") == Dispersion("uniform", 0.05)
    assert as_dispersion(0.05) == Dispersion("uniform", 0.05)  # sweeps written before
    assert as_dispersion(["lognormal", 0.3]) == how  # as sweep.json stores it
    for bad in ("lognormal(0)", "lognormal(x)", "normal(0.3)", "5%"):
        with pytest.raises(InputError):
            parse_dispersion(bad)


def _sn_run(tmp_path, plateau: float, **changes):
    prof = apply_checked(
        load_checked("sn-specimen"),
        {"references.force.plateau_n": plateau, **changes},
        "--set",
    )
    return new_run(prof, SimulatedBench, out=tmp_path / f"p{plateau:g}").run(lambda: False)


def test_the_test_record_is_stated_in_the_manifest_the_summary_and_the_report(tmp_path):
    import json

    from fatigue_bench.outputs.report import build_report

    out = _sn_run(tmp_path, 400.0)
    summary = json.loads((out.folder / "summary.json").read_text())
    manifest = json.loads((out.folder / "manifest.json").read_text())
    record = summary["test_record"]
    assert manifest["test_record"] == record
    assert record["termination"] == "failure" and "stiffness down to" in record["criterion_fired"]
    assert record["cycles_completed"] == out.completed < 100  # 400 N: about 34 cycles
    assert record["load_amplitude_n"] == pytest.approx(200.0, rel=0.01)
    assert record["r_ratio"] == pytest.approx(0.0, abs=0.01)
    assert record["stress_amplitude_mpa"] == pytest.approx(record["load_amplitude_n"] / 2.5)
    assert record["frequency_hz"] == pytest.approx(1 / 6.0, rel=0.02)  # a 6 s cycle
    assert record["specimen_id"] == "SN" and record["runout_cycles"] == 500
    # E466's fields: the largest and smallest load and stress, how far the load strayed,
    # the dates, the machine and the geometry as stated (or said not to be)
    assert record["load_max_n"] == pytest.approx(400.0, rel=0.02)
    assert record["load_min_n"] == pytest.approx(0.0, abs=5.0)
    assert record["stress_max_mpa"] == pytest.approx(record["load_max_n"] / 2.5)
    assert record["load_tolerance"] == "load_max_err_n <= 17.5 N"
    assert 0.0 <= record["cycles_beyond_tolerance_pct"] <= 100.0
    assert record["load_error_worst_n"] > 0.0
    assert record["started_utc"] <= record["ended_utc"] and record["resumes"] == 0
    assert record["interruptions"] == 0 and record["pauses"] == 0
    assert record["machine_id"] == "not stated" and record["temperature_c"] == "not stated"
    assert record["width_mm"] == 2.5 and record["kt"] == 1.0
    assert record["failure_mode"].startswith("stiffness down to")
    assert "load cell" in record["control_mode"] and "400 N" in record["waveform"]
    paths = build_report(out.folder)
    page = paths["report"].read_text()
    assert page.index("Test record") < page.index("class='verdict")  # the record opens it
    assert "Criterion that ended it" in page and "campaign-loops" in paths.keys().__str__()
    assert "campaign-fatigue" in paths
    md = paths["summary"].read_text()
    assert "### Test record" in md and "| Termination | failure |" in md


def test_a_run_out_ends_the_test_at_its_count(tmp_path):
    import json

    out = _sn_run(tmp_path, 150.0, **{"specimen.runout_cycles": 3})
    summary = json.loads((out.folder / "summary.json").read_text())
    assert summary["end"] == {"how": "run-out", "cycle": 3,
                              "reason": "run-out: 3 cycles without failure"}  # fmt: skip
    assert summary["test_record"]["termination"] == "run-out" and out.completed == 3


def test_a_specimen_without_a_run_out_count_ends_completed_not_run_out(tmp_path):
    import json

    out = _sn_run(tmp_path, 150.0, **{"specimen.runout_cycles": None, "campaign.cycles": 2})
    summary = json.loads((out.folder / "summary.json").read_text())
    assert summary["end"]["how"] == "completed"
    assert "no run-out count stated: specimen.runout_cycles" in summary["end"]["reason"]
    assert summary["test_record"]["termination"] == "completed"
    assert summary["test_record"]["runout_cycles"] == "not stated"


def test_an_sn_study_fits_the_table_of_its_specimens(tmp_path):
    from fatigue_bench.fatigue.sn_study import sn_study
    from fatigue_bench.outputs.sn_report import fit_table_text, sn_figure
    from fatigue_bench.plant.specimen import cycles_to_failure

    s, n, failed = _synthetic(seed=5, per_level=6)
    table = pd.DataFrame({
        "end": np.where(failed, "specimen-failure", "run-out"), "end_cycle": n,
        "load_amplitude_n_mean": s, "stress_amplitude_mpa_mean": s / 2.0,
        "load_r_ratio_mean": 0.0,
    })  # fmt: skip
    base = {"bench": {"structure": {"kind": "specimen", "damage": {
        "enabled": True, "exponent": 3.0, "reference_force_n": 250.0,
        "reference_cycles": 600.0, "failure_stiffness_ratio": 0.5}}},
        "specimen": {"area_mm2": 2.0}}  # fmt: skip
    study = sn_study(table, base)
    assert study.unit == "MPa" and len(study.fits) == 2
    c, m = study.truth
    # the law's median life at a 50 MPa amplitude: a 100 N amplitude, a 200 N peak (R = 0)
    assert c * 50.0**-m == pytest.approx(cycles_to_failure(200.0, 250.0, 600.0, 3.0, 0.5))
    text = fit_table_text(study)
    assert "ASTM E739" in text and "maximum likelihood" in text and "simulated truth" in text
    assert sn_figure(study, tmp_path / "sn.png").stat().st_size > 10_000
    assert sn_study(table.assign(end="aborted"), base) is None  # no specimen tested: no study
    assert len(sn_study(table.assign(end="completed"), base).life) == len(table)  # censored


@pytest.mark.slow
def test_a_small_sn_study_runs_reports_its_curve_and_prints_its_fits(tmp_path, capsys):
    from .test_profiles import run_cli

    study = tmp_path / "sn.yaml"
    study.write_text(
        "profile: sn-specimen\ncycles: 60\n"
        "vary: {references.force.plateau_n: [350, 450]}\n"
        "disperse: {bench.structure.damage.reference_cycles: 'lognormal(0.2)'}\n"
        "samples: 3\nseed: 3\nmetric: load_mae_n_mean\n"
    )
    out = tmp_path / "sweep"
    code, text = run_cli(["sweep", "--study", str(study), "--out", str(out), "--quiet"], capsys)
    assert code in (0, 1), text
    assert "S-N curve, log10 N = A - m log10 S (S: amplitude in MPa)" in text
    assert "maximum likelihood (run-outs censored)" in text
    page = (out / "report.html").read_text()
    assert "<h2>S-N curve</h2>" in page and (out / "figures" / "sn-curve.png").is_file()
    table = pd.read_parquet(out / "variants.parquet")
    # 60 cycles, short of the profile's 500-cycle run-out: a survivor is censored there
    assert set(table["end"]) <= {"specimen-failure", "completed"}
    assert (table.loc[table["end"] == "completed", "end_cycle"] == 60).all()
    code, again = run_cli(["report", str(out)], capsys)  # the fits again, from the folder
    assert code == 0 and "ASTM E739" in again and "the damage law (simulated truth)" in again


def test_the_bundled_sn_studys_top_level_meets_its_limits_to_the_specimens_failure(tmp_path):
    """Issue 32, item 8: the bundled S-N study must not exit 1 by design. Its highest
    plateau, on the study's specimen, runs to the specimen's failure within its limits
    (at 350 N the valve saturated in the last cycles before each failure)."""
    study = yaml.safe_load((ROOT / "studies" / "sn-curve.yaml").read_text())
    top = max(study["vary"]["references.force.plateau_n"])
    out = tmp_path / "top"
    r = cli("run", study["profile"], "--set", f"references.force.plateau_n={top}",
            "--out", str(out), "--no-report", "--quiet")  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    assert "specimen failed" in r.stdout


@pytest.mark.parametrize(
    "curve, said",
    [
        ("{amplitude: 125, cycles: 600, exponent: 3, r_ratio: 0}",
         "'amplitude' has no unit and could be read two ways: write amplitude_n"),
        ("{amplitude_mpa: 50, cycles: 600, exponent: 3, r_ratio: 0}",
         "amplitude_mpa is a stress: it needs specimen.area_mm2"),
        ("{amplitude_n: 125, amplitude_mpa: 50, cycles: 600, exponent: 3, r_ratio: 0}",
         "give exactly one of amplitude_n (N) and amplitude_mpa (MPa)"),
        ("{amplitude_n: 125, cycles: 600, exponent: 3}", "r_ratio"),
    ],
)
def test_an_sn_curve_that_could_be_read_two_ways_is_refused_at_its_line(tmp_path, capsys, curve,
                                                                        said):  # fmt: skip
    prof = tmp_path / "curve.yaml"
    prof.write_text(f"extends: specimen\nname: curve\nspecimen:\n  sn_curve: {curve}\n")
    code, out = run_cli(["validate", str(prof)], capsys)  # an exception would raise here
    assert code == 2 and f"{prof}:4:" in out and said in out, out


def test_mean_stress_corrections_take_a_cycle_to_the_curves_r():
    from fatigue_bench.fatigue.counting import equivalent_amplitude as eq

    # S_a = 100 at S_m = 100, S_u = 400: Goodman 100 / 0.75, Gerber 100 / (1 - 1/16),
    # SWT sqrt(200 x 100), Walker (gamma 0.5: SWT's) and at gamma 1 the amplitude itself
    assert eq(100.0, 100.0, "goodman", 400.0) == pytest.approx(133.3333333)
    assert eq(100.0, 100.0, "gerber", 400.0) == pytest.approx(106.6666667)
    assert eq(100.0, 100.0, "swt") == pytest.approx(np.sqrt(200.0 * 100.0))
    assert eq(100.0, 100.0, "walker", gamma=0.5) == pytest.approx(eq(100.0, 100.0, "swt"))
    assert eq(100.0, 100.0, "walker", gamma=1.0) == pytest.approx(100.0)
    assert eq(100.0, 0.0, "goodman", 400.0) == 100.0  # fully reversed: as it is
    assert eq(100.0, 400.0, "goodman", 400.0) == np.inf  # a mean at the ultimate breaks it
    assert eq(100.0, -150.0, "swt") == 0.0  # never in tension: no damage by SWT
    # a cycle at the curve's own R counts as the curve says, whatever the correction
    for how, uts in (("goodman", 1500.0), ("gerber", 1500.0), ("swt", 0.0)):
        curve = SNCurve(125.0, 140.6, 3.0, 0.0, how, uts)
        assert curve.damage_of(np.array([[0.0, 250.0]])) == pytest.approx(1 / 140.6)
    # at R = 0.1 (25 to 250 N) SWT finds less damage than from no load, more than reversed
    swt = SNCurve(125.0, 140.6, 3.0, 0.0, "swt")
    d_r01 = swt.damage_of(np.array([[25.0, 250.0]]))
    assert swt.damage_of(np.array([[-112.5, 112.5]])) < d_r01 < 1 / 140.6


@pytest.mark.parametrize(
    "curve, said",
    [
        ("{amplitude_n: 125, cycles: 600, exponent: 3, r_ratio: 0, mean_stress: goodman}",
         "it needs specimen.ultimate_strength_mpa and specimen.area_mm2"),
        ("{amplitude_n: 125, cycles: 600, exponent: 3, r_ratio: 0, mean_stress: walker}",
         "walker_gamma goes with mean_stress: walker"),
    ],
)
def test_a_correction_without_what_it_needs_is_refused(tmp_path, capsys, curve, said):
    prof = tmp_path / "c.yaml"
    prof.write_text(f"extends: specimen\nname: c\nspecimen:\n  sn_curve: {curve}\n")
    code, out = run_cli(["validate", str(prof)], capsys)
    assert code == 2 and said in out, out


def test_an_sn_study_with_a_correction_fits_the_corrected_amplitudes_and_says_so():
    from fatigue_bench.fatigue.sn_study import sn_study

    s, n, failed = _synthetic(seed=5, per_level=6)
    table = pd.DataFrame({
        "end": np.where(failed, "specimen-failure", "run-out"), "end_cycle": n,
        "load_amplitude_n_mean": s, "stress_amplitude_mpa_mean": np.nan,
        "load_mean_n_mean": s * 11 / 9, "load_r_ratio_mean": 0.1,
    })  # fmt: skip
    base = {"bench": {"structure": {"kind": "specimen"}},
            "specimen": {"sn_curve": {"mean_stress": "swt"}}}  # fmt: skip
    study = sn_study(table, base)
    assert study.correction == "swt (amplitudes taken to R = -1)"
    # R = 0.1: S_max = 2 S_a / 0.9, so SWT's amplitude is S_a sqrt(2 / 0.9), for every one
    np.testing.assert_allclose(study.amplitude, s * np.sqrt(2 / 0.9))
    assert study.fits[0].exponent == pytest.approx(
        sn_study(table, {"bench": {"structure": {"kind": "specimen"}}}).fits[0].exponent)
    assert study.record()["mean_stress_correction"].startswith("swt")


def test_a_cycles_classified_turning_points_compiled_equal_numpys():
    """The one-pass reduction each cycle's load gets before it is counted, against the
    numpy steps it replaces: noise, plateaus, runs, loads beyond the classes."""
    from fatigue_bench.fatigue.counting import class_bounds, class_width, classified, turning_points
    from fatigue_bench.fatigue.turning import classified_turning_points

    rng = np.random.default_rng(5)
    low, high = -150.0, 1500.0
    width = class_width(low, high, 1000)
    t = np.linspace(0.0, 6.0, 6000)
    histories = [
        rng.normal(0.0, 400.0, 3000),
        np.clip(250.0 * np.sin(t * 4.0), 0.0, None) + rng.normal(0.0, 0.6, t.size),
        np.repeat(rng.uniform(-300.0, 1800.0, 50), 20),  # plateaus, beyond the classes too
        np.zeros(10),
        np.array([3.0]),
        np.array([]),
    ]
    for h in histories:
        ours = classified_turning_points(h, width, *class_bounds(low, high, width))
        theirs = turning_points(classified(h, low, high, 1000))
        assert ours.tolist() == theirs.tolist()
