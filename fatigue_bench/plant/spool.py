"""The spool of a servo-distributor in closed form: a linear second-order lag under a
held command, so its state at any instant of a control period, and the instant it
crosses a given opening, need no integration (``docs/bench.md``, "Integration").
"""

from __future__ import annotations

import math

from numba import njit

from .params import P_VW, P_VZ


@njit(cache=True, forceinline=True)
def valve_transition(tau: float, p):
    """The spool's transition over ``tau`` under a held command: ``(a11, a12, a21, a22)``
    with ``e(tau) = a11 e0 + a12 de0`` and ``de(tau) = a21 e0 + a22 de0``, where ``e`` is
    the spool opening minus the command (V) and ``de`` its rate (V/s)."""
    w, z = p[P_VW], p[P_VZ]
    sig = z * w
    ex = math.exp(-sig * tau)
    if z < 1.0:
        wd = w * math.sqrt(1.0 - z * z)
        c = math.cos(wd * tau)
        s = math.sin(wd * tau) / wd
    elif z > 1.0:
        kap = w * math.sqrt(z * z - 1.0)
        c = math.cosh(kap * tau)
        s = math.sinh(kap * tau) / kap
    else:
        c = 1.0
        s = tau
    return ex * (c + sig * s), ex * s, -ex * w * w * s, ex * (c - sig * s)


@njit(cache=True, forceinline=True)
def spool_after(e0, de0, uc, a):
    """The spool opening and rate after a transition ``a`` from the error ``(e0, de0)``."""
    return uc + a[0] * e0 + a[1] * de0, a[2] * e0 + a[3] * de0


@njit(cache=True, forceinline=True)
def spool_integrals(e0, de0, eh, deh, h, p) -> tuple[float, float, float]:
    """The first three repeated integrals over ``[0, h]`` of the spool's error ``e``, from
    its state at both ends: ``(int e, int int e, int int int e)`` (V s, V s2, V s3).

    Exact, from the lag's own equation ``e'' + 2 z w e' + w^2 e = 0`` integrated once,
    twice and three times from 0 (no quadrature: the spool moves within a period)."""
    w2, zw2 = p[P_VW] * p[P_VW], 2.0 * p[P_VZ] * p[P_VW]
    j1 = -((deh - de0) + zw2 * (eh - e0)) / w2
    j2 = -((eh - e0 - de0 * h) + zw2 * (j1 - e0 * h)) / w2
    j3 = -((j1 - e0 * h - 0.5 * de0 * h * h) + zw2 * (j2 - 0.5 * e0 * h * h)) / w2
    return j1, j2, j3


@njit(cache=True, forceinline=True)
def spool_turn(e0: float, de0: float, p) -> float:
    """When the spool next turns back (its rate's next zero, s from now) under a held
    command, from its error ``(e0, de0)``; ``inf`` when it never does. Between two turns
    the opening is monotonic, so a level it crosses twice within a step lies beyond the
    opening at a turn inside the step."""
    w, z = p[P_VW], p[P_VZ]
    sig = z * w
    # de(t) = exp(-sig t) (de0 c(t) - (w^2 e0 + sig de0) s(t)), as in valve_transition
    num, den = de0, w * w * e0 + sig * de0
    if z < 1.0:
        wd = w * math.sqrt(1.0 - z * z)
        t = math.atan2(num * wd, den) / wd
        return t if t > 0.0 else t + math.pi / wd
    if den == 0.0:
        return math.inf
    r = num / den  # tanh(kap t) / kap, or t at critical damping
    if z > 1.0:
        kap = w * math.sqrt(z * z - 1.0)
        return math.atanh(r * kap) / kap if 0.0 < r * kap < 1.0 else math.inf
    return r if r > 0.0 else math.inf


@njit(cache=True)
def spool_crossing(
    e0: float, de0: float, offset: float, h: float, p, tol: float, iterations: int
) -> tuple[float, float]:
    """A bracket ``(t0, t1)`` no wider than ``tol`` of a zero of the spool's
    ``offset + e(t)`` in ``[0, h]`` (``e``: its error from ``(e0, de0)``, in closed form),
    given one sign at 0 and the other at ``h``: Illinois on the spool alone."""
    t0, t1 = 0.0, h
    a = offset + e0
    b = spool_after(e0, de0, offset, valve_transition(h, p))[0]
    side = 0
    for _ in range(iterations):
        if t1 - t0 <= tol:
            break
        tau = t1 - b * (t1 - t0) / (b - a) if a != b else 0.5 * (t0 + t1)
        if not (t0 < tau < t1):
            tau = 0.5 * (t0 + t1)
        g = spool_after(e0, de0, offset, valve_transition(tau, p))[0]
        if g * a > 0.0:  # before the crossing
            t0, a = tau, g
            if side == -1:
                b *= 0.5
            side = -1
        else:
            t1, b = tau, g
            if side == 1:
                a *= 0.5
            side = 1
    return t0, t1
