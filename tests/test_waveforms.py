"""Constant-amplitude loads in the force phase: the profile's ways of saying them, the
shapes (the references' and the compiled step's are one), the measured peaks and
valleys, and the peak-valley compensation on the simulated bench."""

from __future__ import annotations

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
    target = load_cycles_of(prof.references.force)
    j0 = c[C.pf_up] + c[C.pf_hold]
    js = j0 + np.arange(0, int(12 * c[C.pf_period]) + 1)
    ours = np.array([load_phase_reference(st, c, j)[0] for j in js]) - c[C.pf_base]
    theirs = load_cycles(np.arange(js.size) * c[C.dt], "sine", 2.0, target.peaks,
                         target.valleys)  # fmt: skip
    np.testing.assert_allclose(ours, theirs, atol=1e-9)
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
