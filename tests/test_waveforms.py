"""Constant-amplitude loads in the force phase: the profile's ways of saying them, the
shapes (the references' and the compiled step's are one), the measured peaks and
valleys, and the peak-valley compensation on the simulated bench."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.campaign.session import new_run
from fatigue_bench.control.load_law import wave_shape
from fatigue_bench.references.waveform import load_cycles, unit_shape
from fatigue_bench.sim.simulated import SimulatedBench

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("shape, edge", [("sine", 0.0), ("triangle", 0.0), ("square", 0.1)])
def test_the_step_and_the_references_draw_the_same_shape(shape, edge):
    phase = np.linspace(0.0, 0.999, 2001)
    ours = unit_shape(shape, phase, edge)
    step = np.array([wave_shape({"sine": 1.0, "triangle": 2.0, "square": 3.0}[shape], x, edge)
                     for x in phase])  # fmt: skip
    np.testing.assert_allclose(step[:, 0], ours, atol=1e-12)
    assert ours[0] == 1.0 and abs(unit_shape(shape, np.array([0.5]), edge)[0]) < 1e-12
    # the slope the step gives is the shape's own (away from the corners)
    smooth = np.abs(np.diff(ours, 2)) < 1e-6
    np.testing.assert_allclose(step[1:-1, 1][smooth], np.gradient(ours, phase)[1:-1][smooth],
                               rtol=1e-3, atol=1e-3)  # fmt: skip


def test_load_cycles_meet_each_commanded_peak_and_valley_and_stay_continuous():
    peaks, valleys = np.array([250.0, 252.0, 249.0]), np.array([25.0, 24.0])
    t = np.linspace(0.0, 2.0, 20001)
    f = load_cycles(t, "sine", 1.0, peaks, valleys)
    assert f[0] == 250.0 and f[10000] == pytest.approx(252.0) and f[-1] == pytest.approx(249.0)
    assert f[5000] == pytest.approx(25.0) and f[15000] == pytest.approx(24.0)
    assert np.max(np.abs(np.diff(f))) < 0.1  # no step anywhere


@pytest.mark.parametrize(
    "waveform, said",
    [
        ("{frequency_hz: 1, cycles: 2}", "give the valley one way"),
        ("{frequency_hz: 1, cycles: 2, min_n: 25, r_ratio: 0.1}", "given: min_n, r_ratio"),
        ("{shape: square, frequency_hz: 1, cycles: 2, r_ratio: 0.1}", "needs edge_s"),
        ("{shape: square, frequency_hz: 2, cycles: 2, r_ratio: 0.1, edge_s: 0.3}",
         "longer than half a load cycle"),
        ("{frequency_hz: 1, cycles: 2, mean_n: 100, amplitude_n: 100}",
         "mean_n + amplitude_n = 200 N, is the plateau"),
        ("{frequency_hz: 1, cycles: 2, min_n: 300}", "must lie from 0 N"),
    ],
)
def test_a_waveform_said_wrong_is_refused_with_what_would_do(tmp_path, capsys, waveform, said):
    from .test_profiles import run_cli

    prof = tmp_path / "w.yaml"
    prof.write_text(f"extends: specimen\nname: w\nreferences:\n  force:\n"
                    f"    waveform: {waveform}\n")  # fmt: skip
    code, out = run_cli(["validate", str(prof)], capsys)  # an exception would raise here
    # at the waveform's line, or at the force section's for a valley against the plateau
    assert code == 2 and said in out and (f"{prof}:5:" in out or f"{prof}:4:" in out), out


def _run(tmp_path, profile, cycles: int, **changes):
    prof = apply_checked(load_checked(profile), {"campaign.cycles": cycles, **changes}, "--set")
    out = new_run(prof, SimulatedBench, out=tmp_path / prof.name).run(lambda: False)
    return prof, pd.read_parquet(out.folder / "cycles.parquet"), out


def test_a_sine_test_meets_its_peaks_and_valleys(tmp_path):
    prof, table, out = _run(tmp_path, "sine", 2)
    assert out.status == "completed", out.reason
    assert (table.peak_err_pct < 1.5).all() and (table.valley_err_pct < 1.5).all()
    ref = assembly.controller(prof).reference
    assert ref.cycles.n == 10 and ref.cycles.frequency_hz == 1.0
    # the record gives the load cycles' own peak, valley and R, not the whole cycle's
    import json

    record = json.loads((out.folder / "summary.json").read_text())["test_record"]
    assert record["load_cycles"] == 20 and record["load_frequency_hz"] == 1.0
    assert record["load_peak_n"] == pytest.approx(250.0, abs=2.5)
    assert record["load_valley_n"] == pytest.approx(25.0, abs=2.5)
    assert record["r_ratio"] == pytest.approx(0.1, abs=0.01)
    assert record["load_tolerance"] == "peak_err_pct <= 1.5 %"
    assert "10 sine load cycles at 1 Hz between 250 and 25 N" in record["waveform"]


def _biases(compensated: bool) -> tuple[np.ndarray, np.ndarray]:
    """The mean miss of the peaks and of the valleys (N) in each of three cycles of a 4 Hz
    sine, and the compensation's corrections after each."""
    from fatigue_bench.control.layout import S
    from fatigue_bench.control.record import REC
    from fatigue_bench.measure.statistics import measured_load_cycles

    prof = apply_checked(load_checked("sine"), {
        "references.force.waveform.frequency_hz": 4.0,
        "references.force.waveform.compensation.enabled": compensated}, "--set")  # fmt: skip
    ctl, bench, m = assembly.controller(prof), SimulatedBench(prof), assembly.measuring(prof, True)
    misses, corrections = [], []
    for cycle in (1, 2, 3):
        rec = np.zeros((ctl.reference.n, REC.size))
        bench.run_cycle(cycle, ctl, rec)
        peaks, valleys = measured_load_cycles(rec, ctl.reference, m)
        misses.append((np.mean(peaks[1:]) - 250.0, np.mean(valleys) - 25.0))
        corrections.append((ctl.st[S.w_dpeak], ctl.st[S.w_dvalley]))
    return np.array(misses), np.array(corrections)


def test_peak_valley_compensation_takes_the_loops_lag_off_the_peaks_and_valleys():
    plain, none = _biases(False)
    assert (none == 0.0).all() and np.abs(plain[1:, 0]).min() > 1.5  # at 4 Hz: 2-3 N over
    comp, corrections = _biases(True)
    assert np.abs(comp[1:]).max() < 0.5  # within 0.2 % of the 225 N range
    # the corrections are the controller's state (carried from cycle to cycle), bounded
    assert (corrections[:, 0] < -0.5).all() and np.abs(corrections).max() <= 0.2 * 225.0


@pytest.mark.parametrize("name", ["square", "triangle"])
def test_square_and_triangle_loads_run_and_are_measured(tmp_path, name):
    prof, table, out = _run(tmp_path, str(DATA / f"{name}.yaml"), 1)
    assert np.isfinite(table.peak_err_pct).all() and np.isfinite(table.valley_err_pct).all()
    assert (table.peak_err_pct < 10).all() and (table.valley_err_pct < 10).all()


def test_a_profile_without_a_waveform_has_no_peak_errors(tmp_path):
    _, table, _ = _run(tmp_path, "specimen", 1)
    assert table.peak_err_pct.isna().all() and table.valley_err_pct.isna().all()


def test_validate_says_when_the_load_cycles_cannot_be_compensated(capsys):
    from .test_profiles import run_cli

    code, out = run_cli(["validate", "sine", "--set",
                         "references.switch.strategy=desired-position"], capsys)  # fmt: skip
    assert code == 0 and "run as planned, uncompensated" in out
    assert "10 sine load cycles at 1 Hz down to 25 N" in out
    code, out = run_cli(["validate", "sine"], capsys)
    assert code == 0 and "uncompensated" not in out


def test_a_block_programme_draws_each_block_at_its_levels_and_changes_them_continuously():
    from fatigue_bench.references.cycle import load_cycles_of

    prof = load_checked(str(DATA / "blocks.yaml"))
    target = load_cycles_of(prof.references.force)
    assert target.n == 12 and target.block.tolist() == [0, 0, 0, 1, 1, 1] * 2
    assert target.index_in_block().tolist() == [0, 1, 2] * 4
    # load cycle i ends at its block's peak; peak 0 is the plateau, the first block's
    assert target.peaks.tolist() == [250.0] * 4 + [150.0] * 3 + [250.0] * 3 + [150.0] * 3
    assert target.valleys.tolist() == [25.0] * 3 + [15.0] * 3 + [25.0] * 3 + [15.0] * 3
    t = np.linspace(0.0, target.duration_s, 60001)
    f = load_cycles(t, "sine", 2.0, target.peaks, target.valleys)
    assert np.max(np.abs(np.diff(f))) < 0.15  # continuous (the 2 Hz sine moves 0.141 N a step)
    k = lambda s: int(round(s / target.duration_s * 60000))  # noqa: E731
    assert f[k(1.75)] == pytest.approx(15.0) and f[k(2.0)] == pytest.approx(150.0)
    assert f[k(3.5)] == pytest.approx(250.0) and f[k(3.25)] == pytest.approx(25.0)


def _step_drawn_as_referenced(c, st, target) -> tuple[np.ndarray, np.ndarray]:
    """The step's load phase over the load cycles (samples in, N above the baseline),
    checked equal to the references' drawing of ``target`` (a 2 Hz sine)."""
    from fatigue_bench.control.layout import C
    from fatigue_bench.control.load_law import load_phase_reference

    js = c[C.pf_up] + c[C.pf_hold] + np.arange(0, int(target.n * c[C.pf_period]) + 1)
    ours = np.array([load_phase_reference(st, c, j)[0] for j in js]) - c[C.pf_base]
    theirs = load_cycles(np.arange(js.size) * c[C.dt], "sine", 2.0, target.peaks,
                         target.valleys)  # fmt: skip
    np.testing.assert_allclose(ours, theirs, atol=1e-9)
    return js, ours


def test_the_compiled_load_phase_follows_the_programme_and_corrects_each_block_apart():
    """The step's load phase (``load_phase_reference``) is the references' programme, and
    the compensation moves the peak and valley of the block whose window closed only."""
    from fatigue_bench.control.layout import BLOCKS, C, S
    from fatigue_bench.control.load_law import block_of, load_phase_reference
    from fatigue_bench.control.step import new_state
    from fatigue_bench.references.cycle import load_cycles_of

    prof = load_checked(str(DATA / "blocks.yaml"))
    ctl = assembly.controller(prof)
    c, st = ctl.c, new_state()
    assert [block_of(c, float(i)) for i in range(13)] == [0, 0, 0, 1, 1, 1] * 2 + [0]
    st[S.f_start] = c[C.pf_base]
    js, ours = _step_drawn_as_referenced(c, st, load_cycles_of(prof.references.force))
    # a correction of block 1's peak moves its peaks and nothing of block 0
    st[S.w_dpeak + 1] = 3.0
    moved = np.array([load_phase_reference(st, c, j)[0] for j in js]) - c[C.pf_base] - ours
    period = int(c[C.pf_period])
    # (peak i ends load cycle i - 1: peaks 4-6 and 10-12 are block 1's)
    for i, by in ((3, 0.0), (4, 3.0), (6, 3.0), (7, 0.0), (9, 0.0), (10, 3.0), (12, 3.0)):
        assert moved[i * period] == pytest.approx(by), i
    assert moved[int(7.5 * period)] == 0.0 and moved[int(4.5 * period)] == 0.0  # valleys
    assert BLOCKS == 8 and st.size == len(new_state())


def test_a_block_programme_meets_each_blocks_peaks_once_settled(tmp_path):
    prof, table, out = _run(tmp_path, "blocks", 2)
    assert out.status == "completed", out.reason
    assert (table.peak_settled_err_pct < 1.0).all() and (table.valley_settled_err_pct < 1.5).all()
    # the settled misses leave out each block's first four: never larger than all of them
    assert (table.peak_settled_err_pct <= table.peak_err_pct).all()
    import json

    record = json.loads((out.folder / "summary.json").read_text())["test_record"]
    assert record["load_cycles"] == 40
    assert "a programme of 2 blocks (5 at 250-25 N, 5 at 150-15 N), run 2 times" in (
        record["waveform"])


@pytest.mark.parametrize(
    "waveform, said",
    [
        ("{frequency_hz: 1, cycles: 2, r_ratio: 0.1, blocks: [{cycles: 2, max_n: 250, "
         "r_ratio: 0.1}]}", "take out cycles, r_ratio"),
        ("{frequency_hz: 1, blocks: [{cycles: 2, max_n: 200, r_ratio: 0.1}]}",
         "starts at its first block's peak (200 N)"),
        ("{frequency_hz: 1, blocks: [{cycles: 2, max_n: 250}]}", "give the valley one way"),
        ("{frequency_hz: 1, blocks: [{cycles: 2, r_ratio: 0.1}]}", "give the block's peak"),
        ("{frequency_hz: 1, blocks: [{cycles: 2, max_n: 250, min_n: 260}]}", "below its peak"),
        ("{frequency_hz: 1, cycles: 2, r_ratio: 0.1, repeat: 2}", "repeat is a block"),
        ("{frequency_hz: 1, blocks: [" + ", ".join(["{cycles: 1, max_n: 250, r_ratio: 0}"] * 9)
         + "]}", "at most 8 items"),
    ],
)
def test_a_block_programme_said_wrong_is_refused(tmp_path, capsys, waveform, said):
    from .test_profiles import run_cli

    prof = tmp_path / "b.yaml"
    prof.write_text(f"extends: specimen\nname: b\nreferences:\n  force:\n"
                    f"    waveform: {waveform}\n")  # fmt: skip
    code, out = run_cli(["validate", str(prof)], capsys)
    assert code == 2 and said in out and str(prof) in out, out


def test_a_history_loop_alternates_from_a_valley_and_drops_what_does_not_reverse():
    from fatigue_bench.profile.history_file import history_loop

    # 100 -> 150 does not reverse (150 continues the rise to 200); the repeat merges
    got = history_loop(np.array([200.0, 50.0, 100.0, 150.0, 150.0, 180.0, 20.0, 120.0]))
    # around the loop 120 lies between 20 and 200: only 50, 180, 20, 200 reverse
    assert got.tolist() == [50.0, 180.0, 20.0, 200.0]  # from a valley
    assert history_loop(np.array([10.0, 20.0, 30.0])).tolist() == [10.0, 30.0]  # via the wrap
    assert history_loop(np.array([10.0, 10.0, 10.0])).size == 0  # nothing reverses


def test_a_time_series_is_read_to_its_reversals_and_a_bad_file_is_refused_at_its_line(
        tmp_path, capsys):  # fmt: skip
    from fatigue_bench.profile.history_file import read_history

    from .test_profiles import run_cli

    t = np.arange(0.0, 4.0, 0.001)
    load = 130.0 + 100.0 * np.sin(2 * np.pi * t) * np.where(t < 2.0, 1.0, 0.5)
    series = tmp_path / "series.csv"
    rows = "".join(f"{a:.3f},{b:.4f}\n" for a, b in zip(t, load, strict=True))
    series.write_text("t_s,load_n\n" + rows)
    points = read_history(series, str(series), "time-series", 200)
    # two sine cycles between 30 and 230 N, two between 80 and 180 N: eight reversals
    assert points.size == 8 and points[0] < points[1]
    assert sorted(set(np.round(points).tolist())) == [30.0, 80.0, 180.0, 230.0]
    for body, said, line in [
        ("load_n\n20\n-5\n200\n", "below 0 N", 3),
        ("load_n\n20\nlots\n200\n", "is not 1 finite number", 3),
        ("load\n20\n200\n", "missing column(s) load_n", 1),
        ("load_n\n20\n20\n", "no load reversal", 1),
    ]:
        (tmp_path / "h.csv").write_text(body)
        prof = tmp_path / "p.yaml"
        prof.write_text("extends: sine\nreferences:\n  force:\n    waveform:\n      cycles: null\n"
                        "      r_ratio: null\n      history: {file: h.csv}\n")  # fmt: skip
        code, out = run_cli(["validate", str(prof)], capsys)
        assert code == 2 and said in out and f"h.csv:{line}:" in out, out
    prof.write_text(prof.read_text().replace("h.csv", "gone.csv"))
    code, out = run_cli(["validate", str(prof)], capsys)
    assert code == 2 and "does not exist" in out and f"{prof}:7:" in out, out


def test_each_approach_runs_the_historys_next_turning_points_in_the_step_as_drawn(tmp_path):
    from fatigue_bench.control.step import new_state

    prof = load_checked(str(DATA / "history.yaml"))
    h = prof.references.force.waveform.history
    assert len(h.points_n) == 12 and h.points_n[0] == 20.0 and len(h.sha256) == 64
    assert h.segment(1) == [30.0, 250.0, 80.0, 120.0, 20.0, 240.0, 60.0, 180.0]  # wraps
    assert h.segment(2) == [10.0, 200.0, 100.0, 150.0, 30.0, 250.0, 80.0, 120.0]
    assert h.approaches() == 2
    ctl = assembly.controller(prof)
    for n in (1, 2, 3):
        ctl.prepare(n)
        target = ctl.reference.cycles
        seg = h.segment(n - 1)
        assert target.valleys.tolist() == seg[0::2] and target.peaks.tolist() == [250.0, *seg[1::2]]
        _step_drawn_as_referenced(ctl.c, new_state(), target)


def test_a_history_runs_meets_its_turning_points_and_its_damage_and_keeps_them(tmp_path):
    import shutil

    src = tmp_path / "src"
    src.mkdir()
    for f in ("history.yaml", "history.csv"):
        shutil.copy(DATA / f, src / f)
    # at 1 Hz (at 2 Hz the 10 -> 200 N swing saturates the valve for a few samples)
    prof, table, out = _run(tmp_path, str(src / "history.yaml"), 3,
                            **{"references.force.waveform.frequency_hz": 1.0})  # fmt: skip
    assert out.status == "completed", out.reason
    assert (table.peak_err_pct < 2.0).all() and (table.valley_err_pct < 2.0).all()
    assert np.isfinite(table.history_damage_err_pct).all()
    assert (table.history_damage_err_pct.abs() < 10.0).all()

    # the run folder holds the history itself: it loads with the file gone
    (src / "history.csv").unlink()
    again = load_checked(str(out.folder / "profile.yaml"))
    assert again.references.force.waveform.history.points_n == (
        prof.references.force.waveform.history.points_n)


def test_a_history_said_wrong_is_refused(tmp_path, capsys):
    from .test_profiles import run_cli

    prof = tmp_path / "h.yaml"
    for history, said in [
        ("{points_n: [20, 200], per_approach: 3}", "must be even"),
        ("{points_n: [20, 200, 100]}", "alternate around the loop"),
        ("{per_approach: 4}", "give the history"),
        ("{points_n: [20, 300]}", "at least the history's largest load, 300 N"),
    ]:
        prof.write_text("extends: sine\nreferences:\n  force:\n    waveform:\n      cycles: null\n"
                        f"      r_ratio: null\n      history: {history}\n")  # fmt: skip
        code, out = run_cli(["validate", str(prof)], capsys)
        assert code == 2 and said in out and str(prof) in out, out
    prof.write_text("extends: sine\nreferences:\n  force:\n    waveform:\n      cycles: 2\n"
                    "      history: {points_n: [20, 200]}\n")  # fmt: skip
    code, out = run_cli(["validate", str(prof)], capsys)
    assert code == 2 and "take out cycles, r_ratio" in out, out


def test_a_historys_compensation_learns_the_share_of_each_swing_the_load_falls_short_by():
    """On the bundled history at 1 Hz the load loop's lag shortens the swings by 0.8 N on
    average; the compensation learns a share of the swing to add to each peak's and
    valley's command (one for the peaks, one for the valleys), and the shortfall goes."""
    from fatigue_bench.control.layout import S
    from fatigue_bench.control.record import REC
    from fatigue_bench.measure.statistics import measured_load_cycles

    def run(compensated: bool) -> tuple[float, np.ndarray]:
        prof = apply_checked(load_checked("history"), {
            "references.force.waveform.compensation.enabled": compensated}, "--set")  # fmt: skip
        ctl, bench = assembly.controller(prof), SimulatedBench(prof)
        m0 = assembly.measuring(prof, True)
        short = []
        for cycle in range(1, 21):
            ctl.prepare(cycle)
            m = replace(m0, targets=ctl.reference.cycles)
            rec = np.zeros((ctl.reference.n, REC.size))
            bench.run_cycle(cycle, ctl, rec)
            peaks, valleys = measured_load_cycles(rec, ctl.reference, m)
            if cycle > 10:  # how far each turning point fell short along its swing (N)
                short += list(np.r_[m.targets.peaks[1:] - peaks[1:], valleys - m.targets.valleys])
        return float(np.mean(short)), ctl.st[[S.w_gain_peak, S.w_gain_valley]]

    plain, none = run(False)
    comp, gains = run(True)
    assert (none == 0.0).all() and plain > 0.5
    assert (gains > 0.0).all() and (gains < 0.05).all()  # a share of the swing
    assert abs(comp) < 0.2 * plain
