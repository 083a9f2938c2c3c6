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
