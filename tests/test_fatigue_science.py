"""Fatigue science on the measured load: the cycle's load quantities and loop energy on
analytic signals, the streaming rainflow count against the reference library and the
standard's example, Miner's sum, and a campaign that carries the count across a resume."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import rainflow

from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.campaign.session import new_run, resume_run
from fatigue_bench.campaign.simulated import SimulatedBench
from fatigue_bench.campaign.statistics import load_cycle, loop_energy
from fatigue_bench.fatigue.counting import RainflowCounter, SNCurve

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
    # 1 / N(amplitude) a cycle, as the damage law's truth does before it accelerates
    per_cycle = np.diff(a.miner_damage.to_numpy())
    expected = 1.0 / SNCurve(125.0, 600.0, 3.0).cycles_to_failure(a.load_amplitude_n[1:])
    assert per_cycle == pytest.approx(expected, rel=0.05)
    assert (a.load_r_ratio.abs() < 0.01).all() and (a.loop_energy_mj > 0).all()
