"""The closed loop with a tight scipy integration of the plant between the samples.

The same compiled controller step, sensors, noise and record as the kernel, sampled every
period; the plant integrated under the held command by LSODA (by default) or Radau, with
dry friction as a hybrid system (``reference_plant``). What the kernel's statistics are
checked against, and the baseline of ``benchmarks/campaign_speed.py`` (Radau there).

LSODA is the default because a closed loop restarts the integrator every period, and
Radau's restart and per-step overhead in Python dominate: on the first cycle of the
load-controlled specimen at rtol 1e-10, LSODA takes 9.8 s against Radau's 89 s, and
every statistic of the two agrees to five digits (position errors, load errors, impact
speed, contact peak); on the paper's benchmark at rtol 1e-8, 5.5 s against 25 s, within
the test's tolerances of each other.
"""

from __future__ import annotations

import numpy as np

from fatigue_bench.control.controller import Controller
from fatigue_bench.control.record import REC, K, record_sample, record_truth
from fatigue_bench.control.step import controller_step
from fatigue_bench.plant.model import contact_force
from fatigue_bench.plant.params import X_V, X_Y
from fatigue_bench.plant.sensors import N_MEAS, measure, noise_stream
from fatigue_bench.sim.simulated import SimulatedBench

from .reference_plant import _hybrid_segment


def reference_cycle(
    bench: SimulatedBench,
    controller: Controller,
    cycle: int,
    rtol: float = 1e-8,
    method: str = "LSODA",
) -> np.ndarray:
    """One cycle of the same closed loop with solve_ivp between the samples; its record.

    The absolute tolerances scale with ``rtol`` (1e-10 m on the position at 1e-8)."""
    ref, prof = controller.reference, bench.profile
    p, s = bench._p, bench._s
    c, p_nom, refs, st = controller.c, controller.p_nom, controller.refs, controller.st
    noise = noise_stream(prof.campaign.seed, cycle, ref.n)
    rec = np.zeros((ref.n, REC.size))
    meas = np.zeros(N_MEAS)
    dx = np.zeros_like(bench.x)
    x, dt = bench.x, ref.dt
    atol = np.array([1e-3, 1e-3, 1e-9, 1e-10, 1e-7, 1e-4]) * (rtol / 1e-8)
    sub = dt * np.arange(1, 11) / 10
    for k in range(ref.n):
        measure(x, p, s, noise[k], meas)
        u = controller_step(st, meas, refs[k], c, p_nom)
        record_truth(rec[k], x, p)
        record_sample(rec[k], meas, u, st, c)
        x, states = _hybrid_segment(
            x, u, p, k * dt, (k + 1) * dt, k * dt + sub, rtol, atol, dx, method
        )
        rec[k, K.contact_peak_in_period_n] = max(
            rec[k, K.contact_force_n], max(contact_force(z[X_Y], z[X_V], p) for z in states)
        )
    bench.x = x
    return rec
