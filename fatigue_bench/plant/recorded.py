"""The plant's equations evaluated along recorded signals, sample by sample.

Identification (``fatigue_bench/identify/``) fits the model's parameters to what a bench
measured; it asks the model itself what a parameter set predicts at every recorded state,
so that no equation of the plant is written a second time. Each function loops over the
samples and calls the compiled function of ``model.py`` that holds the equation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .model import chamber_rates, pneumatic_force, sliding_friction
from .params import P_FC, P_FS


@njit(cache=True)
def chamber_rates_along(xv, pp, pn, y, v, p, dpp, dpn) -> None:
    """The chamber equations' pressure rates (Pa/s) at every sample, into ``dpp`` and
    ``dpn``, for the spool openings ``xv`` (V) and the states ``pp, pn, y, v``."""
    for i in range(xv.size):
        r = chamber_rates(xv[i], pp[i], pn[i], y[i], v[i], p)
        dpp[i], dpn[i] = r[0], r[1]


@njit(cache=True)
def pneumatic_force_along(pp, pn, p, out) -> None:
    """The net pneumatic force on the piston (N, towards +y) at every sample."""
    for i in range(pp.size):
        out[i] = pneumatic_force(pp[i], pn[i], p)


@njit(cache=True)
def _sliding_along(v, p, out) -> None:
    for i in range(v.size):
        out[i] = sliding_friction(v[i], p)


def friction_regressors(v: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sliding friction's magnitude is linear in ``(F_c, F_s)`` at a given Stribeck
    velocity: the two columns it multiplies them by at each speed ``v`` (the model's
    Stribeck curve evaluated with one of them at 1, the other at 0)."""
    cols = []
    for fc, fs in ((1.0, 0.0), (0.0, 1.0)):
        q = p.copy()
        q[P_FC], q[P_FS] = fc, fs
        out = np.empty(v.size)
        _sliding_along(np.ascontiguousarray(v), q, out)
        cols.append(out)
    return cols[0], cols[1]
