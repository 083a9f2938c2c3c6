"""The compiled per-cycle statistics (``measure/cycle_scalars.py``) against their plain
numpy statement (``tests/support/statistics_reference.py``), on records of every kind:
the paper's rigid wall, a specimen, load control, a sine, and a bench's sensed signals
(no truth: the load cell and the velocity estimate), and on cycles cut short."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import fatigue_bench
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.campaign.loop import CycleLoop
from fatigue_bench.control.record import K
from fatigue_bench.measure.cycle_scalars import SCALARS
from fatigue_bench.measure.statistics import cycle_statistics
from fatigue_bench.sim.simulated import SimulatedBench

from .support import statistics_reference as reference

fatigue_bench.configure_cache()


def records(name: str, cycles: int = 2):
    """The records of the first ``cycles`` cycles of profile ``name``, its reference and
    measuring."""
    prof = load_checked(name)
    loop = CycleLoop(prof, SimulatedBench(prof))
    out = []
    for n in range(1, cycles + 1):
        loop.run_cycle(n)
        out.append(loop.record.copy())
    return out, loop.controller.reference, loop.measuring


def agree(ours: dict, theirs: dict) -> None:
    for name in SCALARS:
        a, b = ours[name], theirs[name]
        if math.isnan(b):
            assert math.isnan(a), name
        else:
            assert a == pytest.approx(b, rel=1e-9, abs=1e-9), name


@pytest.mark.parametrize("name", ["smoke", "specimen", "load-control", "sine"])
def test_the_compiled_statistics_equal_their_numpy_statement(name):
    recs, ref, m = records(name)
    for rec in recs:
        agree(cycle_statistics(rec, ref, m), reference.cycle_statistics(rec, ref, m))
        # a bench's view of the same cycle: no truth, the load cell and the estimates
        sensed = dataclasses.replace(m, truth=False, load_cell=True)
        bench = rec.copy()
        bench[:, K.load_meas_n] = bench[:, K.contact_force_n] + 0.3
        agree(cycle_statistics(bench, ref, sensed), reference.cycle_statistics(bench, ref, sensed))


def test_a_stiffness_too_small_to_see_and_a_flat_force_are_nan_in_both():
    recs, ref, m = records("specimen", 1)
    rec = recs[0].copy()
    # the carriage still within two encoder steps: no deflection to see
    rec[:, K.y_meas_m] = 0.2272 + m.resolution_m * (np.arange(rec.shape[0]) % 3)
    ours, theirs = cycle_statistics(rec, ref, m), reference.cycle_statistics(rec, ref, m)
    assert math.isnan(theirs["stiffness_n_mm"]) and math.isnan(ours["stiffness_n_mm"])
    flat = recs[0].copy()
    flat[:, K.load_meas_n] = 100.0  # the load cell reads one value over the ramp
    ours = cycle_statistics(flat, ref, m)
    assert math.isnan(ours["stiffness_n_mm"])
    with np.errstate(invalid="ignore", divide="ignore"):  # numpy's corrcoef of a constant
        assert math.isnan(reference.cycle_statistics(flat, ref, m)["stiffness_n_mm"])


def test_statistics_of_a_cycle_without_force_control_agree():
    """No switch at all (the carriage never reached the threshold): the force statistics
    are NaN, the ramp falls back to the scheduled one, the switch steps are 0."""
    recs, ref, m = records("smoke", 1)
    rec = recs[0].copy()
    rec[:, K.mode] = 0.0
    rec[:, K.contact_force_n] = rec[:, K.contact_peak_in_period_n] = 0.0
    ours, theirs = cycle_statistics(rec, ref, m), reference.cycle_statistics(rec, ref, m)
    agree(ours, theirs)
    assert math.isnan(ours["force_mae_n"]) and ours["switch_du_v"] == 0.0
    assert ours["impact_speed_mm_s"] == 0.0 and math.isnan(ours["load_r_ratio"])


def test_the_load_statistics_of_an_ellipse():
    """The compiled loop energy and load quantities, from a record of a load that leads
    the position around an ellipse (and their numpy statement on the same)."""
    recs, ref, m = records("smoke", 1)
    rec = recs[0].copy()
    theta = np.linspace(0.0, 2.0 * np.pi, rec.shape[0])
    x0, a, f0, b = 2e-3, 0.4e-3, 300.0, 150.0
    rec[:, K.y_meas_m] = x0 + a * np.sin(theta)
    rec[:, K.contact_force_n] = f0 + b * np.sin(theta + 0.3)
    ours = cycle_statistics(rec, ref, m)
    area = np.pi * a * b * np.sin(0.3) * 1e3  # mJ
    assert ours["loop_energy_mj"] == pytest.approx(area, rel=1e-5)
    assert (ours["load_mean_n"], ours["load_amplitude_n"]) == pytest.approx((f0, b), rel=1e-6)
    assert ours["load_r_ratio"] == pytest.approx((f0 - b) / (f0 + b), rel=1e-5)
    agree(ours, reference.cycle_statistics(rec, ref, m))
