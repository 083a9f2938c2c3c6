"""Learning primed on the design model before the bench moves."""

from __future__ import annotations

import numpy as np

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.control.layout import R
from fatigue_bench.sim.priming import design_model, prime
from fatigue_bench.sim.simulated import SimulatedBench

from .support.simulate import simulate


def test_the_design_model_is_the_card_without_noise_and_without_a_plant():
    prof = apply_checked(load_checked("brun2000-plus"), {"plant.mass_kg": 19.0}, "--set")
    model = design_model(prof)
    assert model.plant is None and model.true_bench() == model.bench
    s = model.bench.sensors
    assert s.position_noise_m == s.pressure_noise_pa == s.load_cell_noise_n == 0.0
    assert s.position_resolution_m == prof.bench.sensors.position_resolution_m
    assert model.bench.mass_kg == prof.bench.mass_kg  # the card's, not the plant's 19 kg
    assert model.control.learning.prime_cycles == 0


def test_priming_starts_the_first_cycle_from_what_the_model_taught():
    """brun2000-plus primed on 10 cycles of its card: the first cycle on the bench is no
    longer the run's worst (unprimed, its position MAE is 0.24 mm and its forward static
    error 0.053 mm, past the 0.05 mm goal); a profile without priming is untouched."""
    prof = load_checked("brun2000-plus")
    assert prof.control.learning.prime_cycles == 10
    primed = assembly.controller(prof)
    prime(prof, primed)
    assert np.abs(primed.refs[:, R.u_ff]).max() > 0.1
    plain = assembly.controller(prof)
    first, _ = simulate(prof, 1, loop=_loop(prof, primed))
    unprimed, _ = simulate(prof, 1, loop=_loop(prof, plain))
    assert unprimed.pos_mae_mm.iloc[0] > 0.2 and first.pos_mae_mm.iloc[0] < 0.1
    static = max(abs(first.static_err_fwd_mm.iloc[0]), abs(first.static_err_bwd_mm.iloc[0]))
    assert static < 0.05
    off = apply_checked(prof, {"control.learning.prime_cycles": 0}, "--set")
    ctl = assembly.controller(off)
    prime(off, ctl)
    assert not ctl.refs[:, R.u_ff].any()


def _loop(prof, ctl):
    from fatigue_bench.campaign.loop import CycleLoop

    return CycleLoop(prof, SimulatedBench(prof), ctl)
