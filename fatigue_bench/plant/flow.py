"""ISO 6358 mass flow through the servo-distributors, with analytic partial derivatives.

All functions are compiled (numba) and take the flat parameter array ``p`` of
:mod:`fatigue_bench.plant.params`.
"""

from __future__ import annotations

import math

from numba import njit

from .params import (
    P_B,
    P_CLIN,
    P_CLOUT,
    P_CMAX,
    P_INV1B,
    P_KFLOW,
    P_LSLOPE,
    P_PATM,
    P_PS,
    P_UMAX,
    P_XLAM,
)


@njit(cache=True, forceinline=True)
def phi(x: float, b: float, xl: float, inv1b: float, lslope: float) -> tuple[float, float]:
    """Normalised flow ``m / (C rho0 p_u sqrt(T0/T))`` and its derivative in ``x = p_d/p_u``.

    Choked for ``x <= b``, the ISO 6358 ellipse up to ``x = xl``, then linear
    to zero at ``x = 1`` (laminar regularisation, continuous at ``xl``).
    ``inv1b = 1/(1-b)`` and ``lslope = phi(xl)/(1-xl)`` are precomputed.
    """
    if x <= b:
        return 1.0, 0.0
    if x <= xl:
        s = (x - b) * inv1b
        r = math.sqrt(max(1.0 - s * s, 1e-300))
        return r, -s * inv1b / r
    if x >= 1.0:
        return 0.0, -lslope
    return lslope * (1.0 - x), -lslope


@njit(cache=True, forceinline=True)
def mass_flow(c: float, p1: float, p2: float, p) -> tuple[float, float, float]:
    """Mass flow (kg/s) from port 1 to port 2 through conductance ``c`` (m3/(s Pa)).

    Negative when ``p2 > p1`` (the ports reverse). Returns ``(m, dm/dp1, dm/dp2)``.
    """
    if c <= 0.0:
        return 0.0, 0.0, 0.0
    k = c * p[P_KFLOW]
    b, xl, inv1b, lslope = p[P_B], p[P_XLAM], p[P_INV1B], p[P_LSLOPE]
    if p1 >= p2:
        x = p2 / p1
        f, df = phi(x, b, xl, inv1b, lslope)
        return k * p1 * f, k * (f - x * df), k * df
    x = p1 / p2
    f, df = phi(x, b, xl, inv1b, lslope)
    return -k * p2 * f, -k * df, -k * (f - x * df)


@njit(cache=True, forceinline=True)
def chamber_flow(u: float, pc: float, p) -> tuple[float, float, float, float]:
    """Mass flow into a chamber at ``pc`` from its valve at opening ``u`` (V).

    Returns ``(q, dq/dpc, m_supply, m_exhaust)``: the last two are each port's flow per
    unit of its conductance (kg/s per m3/(s Pa); 0 for a port of no conductance), so that
    ``C_max / u_max`` times one is the slope of ``q`` in ``u`` on that port's side (the
    flow is affine in the opening on each side of the null). ``u > 0`` opens supply ->
    chamber, ``u < 0`` chamber -> exhaust; leaks act at every opening.
    """
    umax = p[P_UMAX]
    uc = min(max(u, -umax), umax)
    c_in = p[P_CLIN] + p[P_CMAX] * max(uc, 0.0) / umax
    c_out = p[P_CLOUT] + p[P_CMAX] * max(-uc, 0.0) / umax
    m_in, _, dmin_dpc = mass_flow(c_in, p[P_PS], pc, p)
    m_out, dmout_dpc, _ = mass_flow(c_out, pc, p[P_PATM], p)
    unit_in = m_in / c_in if c_in > 0.0 else 0.0
    unit_out = m_out / c_out if c_out > 0.0 else 0.0
    return m_in - m_out, dmin_dpc - dmout_dpc, unit_in, unit_out


@njit(cache=True)
def chamber_flow_du(u: float, pc: float, p, side: float) -> float:
    """One-sided ``dq/du`` at ``u``: ``side = +1`` from above, ``-1`` from below.

    The ideal zero-lap spool has a kink at ``u = 0``: above it the supply port
    opens, below it the exhaust port.
    """
    umax = p[P_UMAX]
    g = p[P_CMAX] / umax
    opening_supply = u > 0.0 or (u == 0.0 and side > 0.0)
    if abs(u) >= umax and u * side > 0:
        return 0.0
    if opening_supply:
        m, _, _ = mass_flow(g, p[P_PS], pc, p)
        return m
    m, _, _ = mass_flow(g, pc, p[P_PATM], p)
    return m
