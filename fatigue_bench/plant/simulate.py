"""Open-loop simulation of the bench under a voltage sequence (the ``simulate`` command)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .integrator import advance
from .linear import force_point, zero_flow_pressure
from .model import contact_force
from .params import N_STATE, X_PN, X_PP, X_V, X_XV, X_Y, BenchParams
from .sensors import N_MEAS, SensorParams, measure, noise_stream

if TYPE_CHECKING:
    import pandas as pd

COLUMNS = [
    "t_s",
    "u_v",
    "y_m",
    "v_m_s",
    "p_p_pa",
    "p_n_pa",
    "contact_force_n",
    "spool_v",
    "y_meas_m",
    "p_p_meas_pa",
    "p_n_meas_pa",
    "load_meas_n",
]


def rest_state(bp: BenchParams, y0_m: float) -> np.ndarray:
    """At rest at ``y0_m`` with both chambers at their ``u = 0`` zero-flow pressure."""
    x = np.zeros(N_STATE)
    x[X_PP] = zero_flow_pressure(bp, 0.0)
    x[X_PN] = zero_flow_pressure(bp, 0.0)
    x[X_Y] = y0_m
    return x


def held_state(bp: BenchParams, y0_m: float) -> np.ndarray:
    """At rest at ``y0_m`` under the steady command that makes no net pneumatic force.

    This is how a bench under control waits before a campaign starts (the
    ``u = 0`` pressures push (S_P - S_N)(p_eq - p_atm), more than static friction).
    """
    pt = force_point(bp, bp.stop_area_m2 * bp.atmospheric_pressure_pa, y0_m)
    x = np.zeros(N_STATE)
    x[X_PP], x[X_PN], x[X_Y] = pt.p_p_pa, pt.p_n_pa, y0_m
    x[X_XV] = pt.u_v
    return x


@njit(cache=True)
def _open_loop(x, u_seq, p, s, noise, dt, substeps, out) -> None:
    meas = np.zeros(N_MEAS)
    for k in range(u_seq.shape[0]):
        measure(x, p, s, noise[k], meas)
        out[k, 0] = k * dt
        out[k, 1] = u_seq[k]
        out[k, 2] = x[X_Y]
        out[k, 3] = x[X_V]
        out[k, 4] = x[X_PP]
        out[k, 5] = x[X_PN]
        out[k, 6] = contact_force(x[X_Y], x[X_V], p)
        out[k, 7] = x[X_XV]
        out[k, 8:12] = meas
        advance(x, u_seq[k], p, dt, substeps)


def hold_input(t_in: np.ndarray, u_in: np.ndarray, dt: float) -> np.ndarray:
    """Zero-order hold of samples ``(t_in, u_in)`` on the grid ``0, dt, ... <= t_in[-1]``."""
    n = int(np.floor(t_in[-1] / dt + 1e-9)) + 1
    grid = np.arange(n) * dt
    idx = np.clip(np.searchsorted(t_in, grid + 1e-12, side="right") - 1, 0, len(u_in) - 1)
    return u_in[idx]


def simulate_open_loop(
    bp: BenchParams,
    sensors: SensorParams,
    u_seq: np.ndarray,
    dt: float,
    substeps: int,
    y0_m: float,
    seed: int = 0,
    x0: np.ndarray | None = None,
) -> pd.DataFrame:
    """Response to the held command ``u_seq`` (one value per period ``dt``), one row a sample."""
    x = rest_state(bp, y0_m) if x0 is None else np.array(x0, dtype=float)
    u_seq = np.ascontiguousarray(u_seq, dtype=float)
    out = np.empty((len(u_seq), len(COLUMNS)))
    noise = noise_stream(seed, 0, len(u_seq))
    _open_loop(x, u_seq, bp.to_array(), sensors.to_array(), noise, dt, substeps, out)
    import pandas as pd  # here: a run's bench imports this module before its first cycle

    return pd.DataFrame(out, columns=COLUMNS)


__all__ = ["COLUMNS", "hold_input", "rest_state", "simulate_open_loop"]
