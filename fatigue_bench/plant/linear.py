"""Linearised models of the bench (paper Eq. 2-5 for position, Eq. 11-12 for force).

The flow partials come from the analytic ISO 6358 derivatives of
:mod:`fatigue_bench.plant.flow`. At ``u = 0`` the ideal spool's characteristic
has a kink (supply port above, exhaust port below); ``G_u`` there is the mean
of the two one-sided slopes, which differ by the ratio of the supply-side to
the exhaust-side flow.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from scipy.optimize import brentq

from .flow import chamber_flow, chamber_flow_du
from .model import eq7_force, volumes
from .params import BenchParams


def zero_flow_pressure(bp: BenchParams, u: float) -> float:
    """Chamber pressure (Pa) at which the valve at opening ``u`` (V) gives no net flow."""
    arr = bp.to_array()
    lo, hi = bp.atmospheric_pressure_pa, bp.supply_pressure_pa
    f = lambda pc: chamber_flow(u, pc, arr)[0]  # noqa: E731
    if f(lo) <= 0.0:
        return lo
    if f(hi) >= 0.0:
        return hi
    return brentq(f, lo, hi, xtol=1e-9, rtol=1e-14)


def flow_partials(bp: BenchParams, u: float, pc: float) -> tuple[float, float]:
    """``(C_p, G_u)`` of one chamber's valve: ``-dq/dp`` (kg/(s Pa)) and ``dq/du`` (kg/(s V))."""
    arr = bp.to_array()
    dq_dp = chamber_flow(u, pc, arr)[1]
    if u == 0.0:
        g = 0.5 * (chamber_flow_du(0.0, pc, arr, 1.0) + chamber_flow_du(0.0, pc, arr, -1.0))
    else:
        g = chamber_flow_du(u, pc, arr, 1.0 if u > 0 else -1.0)
    return -dq_dp, g


def chamber_volumes(bp: BenchParams, y_m: float) -> tuple[float, float]:
    """The chamber volumes at ``y_m`` (m3), as the plant computes them (``model.volumes``)."""
    return volumes.py_func(y_m, bp.to_array())


@dataclass(frozen=True)
class PositionModel:
    """Eq. 2-5 at position ``y_m`` around the zero-flow pressures of command ``u_v``."""

    y_m: float
    u_v: float
    p_p_eq_pa: float
    p_n_eq_pa: float
    c_p_p: float
    c_p_n: float
    g_u_p: float
    g_u_n: float
    tau_p_s: float
    tau_n_s: float
    tau_m_s: float
    omega_cyl_rad_s: float
    omega_ol_rad_s: float
    zeta_ol: float
    b_m_s3_v: float

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def position_model(bp: BenchParams, y_m: float = 0.0, u_v: float = 0.0) -> PositionModel:
    """The third-order position model of the paper at ``y_m`` (Eq. 2-5)."""
    pp = zero_flow_pressure(bp, u_v)
    pn = zero_flow_pressure(bp, -u_v)
    cpp, gup = flow_partials(bp, u_v, pp)
    cpn, gun = flow_partials(bp, -u_v, pn)
    vp, vn = chamber_volumes(bp, y_m)
    krt, k, m = bp.krt, bp.polytropic_index, bp.mass_kg
    tau_p = vp / (krt * cpp)
    tau_n = vn / (krt * cpn)
    tau_m = math.sqrt(tau_p * tau_n)
    w_cyl = math.sqrt(k / m * (bp.area_p_m2**2 * pp / vp + bp.area_n_m2**2 * pn / vn))
    w_ol = math.sqrt(w_cyl**2 + bp.viscous_n_s_m / (tau_m * m))
    zeta = (1 / tau_m + bp.viscous_n_s_m / m) / (2 * w_ol)
    b = krt / m * (bp.area_p_m2 * gup / vp + bp.area_n_m2 * gun / vn)
    return PositionModel(
        y_m, u_v, pp, pn, cpp, cpn, gup, gun, tau_p, tau_n, tau_m, w_cyl, w_ol, zeta, b
    )


@dataclass(frozen=True)
class ForcePoint:
    """A static operating point against the structure (Eq. 6 at rest) and Eq. 11-12 there."""

    force_n: float
    u_v: float
    p_p_pa: float
    p_n_pa: float
    tau_p_s: float
    tau_n_s: float
    g_r_p_pa_v: float  # G_uP / C_pP, Eq. 12
    g_r_n_pa_v: float  # G_uN / C_pN
    b_p_pa_s_v: float  # krT G_uP / V_P: input gain of dp_P/dt
    b_n_pa_s_v: float  # krT G_uN / V_N


def force_of(bp: BenchParams, pp, pn):
    """The paper's Eq. 7: force estimated from the chamber pressures (N; arrays too)."""
    return eq7_force(pp, pn, bp.area_p_m2, bp.area_n_m2, bp.eq7_offset_n)


def force_point(bp: BenchParams, force_n: float, y_m: float | None = None) -> ForcePoint:
    """The steady command and pressures that hold ``force_n`` (Eq. 7) at rest at ``y_m``."""
    y = bp.structure_position_m if y_m is None else y_m

    def residual(u):
        return force_of(bp, zero_flow_pressure(bp, u), zero_flow_pressure(bp, -u)) - force_n

    umax = bp.u_max_v
    lo, hi = -umax, umax
    if residual(lo) > 0 or residual(hi) < 0:
        raise ValueError(f"{force_n} N cannot be held at rest with |u| <= {umax} V")
    u = brentq(residual, lo, hi, xtol=1e-12)
    pp, pn = zero_flow_pressure(bp, u), zero_flow_pressure(bp, -u)
    cpp, gup = flow_partials(bp, u, pp)
    cpn, gun = flow_partials(bp, -u, pn)
    (vp, vn), krt = chamber_volumes(bp, y), bp.krt
    return ForcePoint(
        force_n,
        u,
        pp,
        pn,
        vp / (krt * cpp),
        vn / (krt * cpn),
        gup / cpp,
        gun / cpn,
        krt * gup / vp,
        krt * gun / vn,
    )
