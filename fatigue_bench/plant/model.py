"""The nonlinear electropneumatic plant (``docs/bench.md`` section 1) as pure compiled functions.

State ``x : ndarray, shape (6,)``: ``[p_P (Pa), p_N (Pa), v (m/s), y (m), x_v (V), dx_v/dt (V/s)]``
where ``x_v`` is the spool opening in volts (it follows the command through a
second-order lag when the valve dynamics are on, and equals it otherwise).
The N valve receives ``-x_v``.
"""

from __future__ import annotations

import math

from numba import njit

from .flow import chamber_flow
from .params import (
    P_CMAX,
    P_CS,
    P_CSTOP,
    P_FC,
    P_FS,
    P_FV,
    P_INVM,
    P_K,
    P_KRT,
    P_KS,
    P_KSTOP,
    P_L,
    P_PATM,
    P_SN,
    P_SP,
    P_UMAX,
    P_V0N,
    P_V0P,
    P_VDYN,
    P_VS,
    P_VSTICK,
    P_VW,
    P_VZ,
    P_YS,
    X_PN,
    X_PP,
    X_V,
    X_XV,
    X_XVD,
    X_Y,
)


@njit(cache=True, forceinline=True)
def structure_spring(y: float, v: float, p) -> float:
    """The structure's spring and damper, ``k_s (y - y_s) + c_s v`` (N, pushing towards
    -y while positive); it acts only in contact (:func:`contact_force`)."""
    return p[P_KS] * (y - p[P_YS]) + p[P_CS] * v


@njit(cache=True, forceinline=True)
def stop_springs(y: float, v: float, p) -> tuple[float, float]:
    """The end stops' springs and dampers at ``+L/2`` and ``-L/2`` (N, towards +y when
    negative); each acts only beyond its stop (:func:`stop_force`)."""
    half = 0.5 * p[P_L]
    return p[P_KSTOP] * (y - half) + p[P_CSTOP] * v, p[P_KSTOP] * (y + half) + p[P_CSTOP] * v


@njit(cache=True, forceinline=True)
def contact_force(y: float, v: float, p) -> float:
    """Force of the structure on the carriage (N, pushing towards -y); it only pushes."""
    if y <= p[P_YS]:
        return 0.0
    return max(0.0, structure_spring(y, v, p))


@njit(cache=True, forceinline=True)
def stop_force(y: float, v: float, p) -> float:
    """Force of the cylinder's end stops (N, opposing penetration beyond +-L/2)."""
    half = 0.5 * p[P_L]
    upper, lower = stop_springs(y, v, p)
    if y > half:
        return max(0.0, upper)
    if y < -half:
        return min(0.0, lower)
    return 0.0


@njit(cache=True, forceinline=True)
def eq7_force(pp: float, pn: float, s_p: float, s_n: float, offset: float) -> float:
    """The force of two chamber pressures, ``S_P p_P - S_N p_N - offset`` (N, towards +y).

    With ``offset = (S_P - S_N) p_atm`` it is the net pneumatic force on the piston (the
    rod side under atmosphere); with ``offset = (S_P - S_N - S_stop) p_atm`` it is the
    paper's Eq. 7, the force on the structure estimated from the pressures."""
    return s_p * pp - s_n * pn - offset


@njit(cache=True, forceinline=True)
def eq7_pressure_p(force: float, pn: float, s_p: float, s_n: float, offset: float) -> float:
    """The chamber P pressure that makes :func:`eq7_force` equal ``force`` with ``pn``."""
    return (force + s_n * pn + offset) / s_p


@njit(cache=True, forceinline=True)
def pneumatic_force(pp: float, pn: float, p) -> float:
    """Net pneumatic force on the piston (N, towards +y), atmosphere on the rod side."""
    return eq7_force(pp, pn, p[P_SP], p[P_SN], pneumatic_offset(p))


@njit(cache=True, forceinline=True)
def pneumatic_offset(p) -> float:
    """``(S_P - S_N) p_atm``: the atmosphere's push on the rod side (N)."""
    return (p[P_SP] - p[P_SN]) * p[P_PATM]


@njit(cache=True, forceinline=True)
def applied_force_s(pp: float, pn: float, v: float, y: float, p) -> float:
    """Every force on the carriage except dry friction (N, towards +y), from scalars."""
    return pneumatic_force(pp, pn, p) - p[P_FV] * v - contact_force(y, v, p) - stop_force(y, v, p)


@njit(cache=True)
def applied_force(x, p) -> float:
    """Every force on the carriage except dry friction (N, towards +y)."""
    return applied_force_s(x[X_PP], x[X_PN], x[X_V], x[X_Y], p)


@njit(cache=True, forceinline=True)
def dry_friction(v: float, f_app: float, p) -> float:
    """Dry friction (N, opposing motion): Stribeck curve when sliding, Karnopp stick band.

    Inside ``|v| < v_stick`` the friction balances the applied force up to the
    static level ``F_s``, so the carriage stays stuck until that force beats ``F_s``.
    """
    fs = p[P_FS]
    if abs(v) < p[P_VSTICK]:
        return min(max(f_app, -fs), fs)
    mag = sliding_friction(v, p)
    return mag if v > 0.0 else -mag


@njit(cache=True, forceinline=True)
def sliding_friction(v: float, p) -> float:
    """The Stribeck curve: the magnitude of dry friction while sliding at ``v`` (N)."""
    fs, fc = p[P_FS], p[P_FC]
    r = v / p[P_VS]
    r2 = r * r
    return fc + (fs - fc) * math.exp(-r2) if r2 < 50.0 else fc


@njit(cache=True, forceinline=True)
def volumes(y: float, p) -> tuple[float, float]:
    """Chamber volumes (m3), never below half the dead volume (end-stop penetration)."""
    half = 0.5 * p[P_L]
    vp = max(p[P_V0P] + p[P_SP] * (half + y), 0.5 * p[P_V0P])
    vn = max(p[P_V0N] + p[P_SN] * (half - y), 0.5 * p[P_V0N])
    return vp, vn


@njit(cache=True, forceinline=True)
def chamber_rates(u: float, pp: float, pn: float, y: float, v: float, p):
    """The chamber equations (the pressure rates, Pa/s), their partials in the pressures
    and their slopes in the opening, for the valve opening ``u`` (V; chamber N's valve
    sees ``-u``), at position ``y`` and velocity ``v``: ``(dp_P, dp_N, d(dp_P)/dp_P,
    d(dp_N)/dp_N, s_P+, s_P-, s_N+, s_N-)``, where ``s_P+`` is ``d(dp_P)/du`` with chamber
    P's supply port open (``u > 0``), ``s_P-`` with its exhaust port open, and ``s_N+`` and
    ``s_N-`` the same of chamber N in its own opening (``-u``)."""
    vp, vn = volumes(y, p)
    krt, k = p[P_KRT], p[P_K]
    qp, dqp, in_p, out_p = chamber_flow(u, pp, p)
    qn, dqn, in_n, out_n = chamber_flow(-u, pn, p)
    g = krt * p[P_CMAX] / p[P_UMAX]
    return (
        (krt * qp - k * p[P_SP] * pp * v) / vp,
        (krt * qn + k * p[P_SN] * pn * v) / vn,
        (krt * dqp - k * p[P_SP] * v) / vp,
        (krt * dqn + k * p[P_SN] * v) / vn,
        g * in_p / vp,
        g * out_p / vp,
        g * in_n / vn,
        g * out_n / vn,
    )


@njit(cache=True)
def rates(pp, pn, v, y, xv_s, xvd, u, p):
    """The plant's right-hand side as a pure function of scalars.

    Returns ``(dp_P, dp_N, dv, dy, dx_v, ddx_v)`` for the state
    ``(p_P, p_N, v, y, x_v, dx_v/dt)`` under the command ``u`` (V, clipped here).
    """
    umax = p[P_UMAX]
    uc = min(max(u, -umax), umax)
    if p[P_VDYN] > 0.0:
        w, z = p[P_VW], p[P_VZ]
        xv = min(max(xv_s, -umax), umax)
        d_xv = xvd
        d_xvd = w * w * (uc - xv_s) - 2.0 * z * w * xvd
    else:
        xv = uc
        d_xv = 0.0
        d_xvd = 0.0
    d_pp, d_pn = chamber_rates(xv, pp, pn, y, v, p)[:2]
    f_app = applied_force_s(pp, pn, v, y, p)
    d_v = (f_app - dry_friction(v, f_app, p)) * p[P_INVM]
    return d_pp, d_pn, d_v, v, d_xv, d_xvd


@njit(cache=True)
def derivatives(x, u: float, p, dx) -> None:
    """Write ``dx/dt`` of the plant at state ``x`` under command ``u`` (V) into ``dx``.

    The checked array form of :func:`rates`.

    Parameters
    ----------
    x : ndarray, shape (6,)
    u : float, commanded voltage (clipped to +-u_max here)
    p : ndarray, shape (N_PARAMS,)
    dx : ndarray, shape (6,), output
    """
    r = rates(x[X_PP], x[X_PN], x[X_V], x[X_Y], x[X_XV], x[X_XVD], u, p)
    for i in range(6):
        dx[i] = r[i]
