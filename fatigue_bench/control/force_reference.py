"""The reference trajectory of state and input for force tracking (paper Eq. 6-8).

Off line, from the desired force and the model: the carriage rests against the
structure (a specimen deflects by ``F / k_s``), ``F(p_Pd, p_Nd) = F_d`` (Eq. 7) at
every instant, and the chamber equations hold with the input ``u_d``. The one
internal degree of freedom (how the force is shared between the two chambers)
starts at the steady operating point of the first force and follows the zero
dynamics, which are stable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..plant.linear import force_point
from ..plant.model import chamber_rates, eq7_pressure_p
from ..plant.params import P_KS, P_PATM, P_SN, P_SP, P_SSTOP, P_UMAX, P_YS, BenchParams
from ..references.cycle import CycleReference


@njit(cache=True)
def _zero_dynamics(pn, f, df, base, p):
    """``(dp_N/dt, u_d, p_P)`` on the constraint ``F(p_P, p_N) = f`` with ``dF/dt = df``."""
    sp, sn = p[P_SP], p[P_SN]
    pp = eq7_pressure_p(f, pn, sp, sn, (sp - sn - p[P_SSTOP]) * p[P_PATM])
    y = p[P_YS] + (f - base) / p[P_KS]
    v = df / p[P_KS]
    lo, hi = -p[P_UMAX], p[P_UMAX]
    # S_P dp_P/dt - S_N dp_N/dt increases with u: bisect for the force rate
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        dpp, dpn = chamber_rates(mid, pp, pn, y, v, p)[:2]
        if sp * dpp - sn * dpn < df:
            lo = mid
        else:
            hi = mid
    u = 0.5 * (lo + hi)
    dpn = chamber_rates(u, pp, pn, y, v, p)[1]
    return dpn, u, pp


@njit(cache=True)
def _integrate(f_d, dt, pn0, base, p, p_pd, p_nd, u_d):
    n = f_d.shape[0]
    pn = pn0
    for k in range(n):
        df = (f_d[k + 1] - f_d[k]) / dt if k + 1 < n else 0.0
        f0 = f_d[k]
        k1, u, pp = _zero_dynamics(pn, f0, df, base, p)
        p_pd[k], p_nd[k], u_d[k] = pp, pn, u
        if k + 1 == n:
            break
        k2, _, _ = _zero_dynamics(pn + 0.5 * dt * k1, f0 + 0.5 * dt * df, df, base, p)
        k3, _, _ = _zero_dynamics(pn + 0.5 * dt * k2, f0 + 0.5 * dt * df, df, base, p)
        k4, _, _ = _zero_dynamics(pn + dt * k3, f0 + dt * df, df, base, p)
        pn += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def force_state_trajectory(
    bp: BenchParams, f_d: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(p_Pd, p_Nd, u_d)`` along the desired force ``f_d`` sampled every ``dt``."""
    f_d = np.ascontiguousarray(f_d, dtype=float)
    base = bp.stop_area_m2 * bp.atmospheric_pressure_pa
    start = force_point(
        bp, float(f_d[0]), bp.structure_position_m + (f_d[0] - base) / bp.structure_stiffness_n_m
    )
    out = [np.empty_like(f_d) for _ in range(3)]
    _integrate(f_d, dt, start.p_n_pa, base, bp.to_array(), *out)
    return out[0], out[1], out[2]


@dataclass(frozen=True)
class ForceStateReference:
    """``(p_Pd, p_Nd, u_d)`` over a whole cycle (arrays of shape (n,)): NaN before the
    switch to force control, the trajectory over the force phase, held after it."""

    p_pd: np.ndarray
    p_nd: np.ndarray
    u_d: np.ndarray


def force_state_reference(bp: BenchParams, ref: CycleReference) -> ForceStateReference:
    """The reference of state and input for the force phase of the cycle ``ref``."""
    k_sw, k_fend = ref.k_switch_force, ref.k_force_end
    parts = force_state_trajectory(bp, ref.f_d[k_sw : k_fend + 1], ref.dt)
    full = [np.full(ref.n, np.nan) for _ in range(3)]
    for arr, part in zip(full, parts, strict=True):
        arr[k_sw : k_fend + 1] = part
        arr[k_fend + 1 :] = part[-1]
    return ForceStateReference(*full)
