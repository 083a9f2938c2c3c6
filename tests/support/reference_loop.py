"""The closed loop with a tight scipy integration of the plant between the samples.

The same compiled controller step, sensors and noise as the kernel, sampled every
period; the plant integrated by Radau under the held command, with dry friction as a
hybrid system (``reference_plant``). What the kernel's statistics are checked against,
and the baseline of ``benchmarks/campaign_speed.py``.
"""

from __future__ import annotations

import numpy as np

from fatigue_bench.campaign import kernel as K
from fatigue_bench.campaign.engine import SimulatedBench
from fatigue_bench.control import step as S
from fatigue_bench.plant.model import contact_force
from fatigue_bench.plant.params import X_PN, X_PP, X_V, X_XV, X_Y
from fatigue_bench.plant.sensors import M_F, M_PN, M_PP, M_Y, N_MEAS, measure, noise_stream

from .reference_plant import _hybrid_segment


def reference_cycle(bench: SimulatedBench, cycle: int) -> np.ndarray:
    """One cycle of the same closed loop with solve_ivp between the samples."""
    ref, prof = bench.reference, bench.profile
    p, s, c, pn, refs = bench._p, bench._s, bench._c, bench._pn, bench._refs
    noise = noise_stream(prof.campaign.seed, cycle, ref.n)
    rec = np.zeros((ref.n, K.N_REC))
    meas = np.zeros(N_MEAS)
    dx = np.zeros_like(bench.x)
    x, st, dt = bench.x, bench.st, ref.dt
    atol = np.array([1e-3, 1e-3, 1e-9, 1e-10, 1e-7, 1e-4])
    sub = dt * np.arange(1, 11) / 10
    for k in range(ref.n):
        measure(x, p, s, noise[k], meas)
        u = S.controller_step(st, meas, refs[k], c, pn)
        r = rec[k]
        r[K.REC_Y], r[K.REC_V], r[K.REC_PP], r[K.REC_PN] = x[X_Y], x[X_V], x[X_PP], x[X_PN]
        r[K.REC_FC] = contact_force(x[X_Y], x[X_V], p)
        r[K.REC_YM], r[K.REC_PPM], r[K.REC_PNM], r[K.REC_LOAD] = (
            meas[M_Y],
            meas[M_PP],
            meas[M_PN],
            meas[M_F],
        )
        r[K.REC_U], r[K.REC_MODE] = u, st[S.S_MODE]
        r[K.REC_FEST] = S.force_eq7(meas[M_PP], meas[M_PN], c)
        r[K.REC_VH], r[K.REC_DH], r[K.REC_SPOOL] = st[S.S_VH], st[S.S_DH], x[X_XV]
        x, states = _hybrid_segment(x, u, p, k * dt, (k + 1) * dt, k * dt + sub, 1e-8, atol, dx)
        r[K.REC_FCPK] = max(r[K.REC_FC], max(contact_force(z[X_Y], z[X_V], p) for z in states))
    bench.x, bench.next_cycle = x, cycle + 1
    return rec
