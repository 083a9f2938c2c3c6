"""Fixed-step RK4 over one control period, with the stick projection of the Karnopp band.

``advance`` is the only integrator the hot loop calls; the open-loop
``simulate_open_loop`` and, later, the closed-loop cycle kernel call it once
per control period.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .model import applied_force, contact_force, derivatives, stop_force
from .params import N_STATE, P_FS, P_VSTICK, X_V, X_Y

#: A substep in which a contact opens or closes is redone in this many smaller steps,
#: so that the kink of the contact force does not cost RK4 its accuracy.
CONTACT_REFINE = 16
#: While the carriage moves faster than this in a contact (m/s), substeps are cut in
#: IMPACT_REFINE: a bounce on a 5e7 N/m wall rings at ~270 Hz with the default mass.
IMPACT_SPEED = 1e-3
IMPACT_REFINE = 4


def workspace() -> np.ndarray:
    """Scratch memory for :func:`advance`, shape (7, N_STATE)."""
    return np.zeros((7, N_STATE))


@njit(cache=True, inline="always")
def _contacts(x, p) -> int:
    """Bit mask of the active contacts: 1 the structure, 2 an end stop."""
    y, v = x[X_Y], x[X_V]
    return (1 if contact_force(y, v, p) > 0.0 else 0) + (2 if stop_force(y, v, p) != 0.0 else 0)


@njit(cache=True)
def rk4_step(x, u: float, p, h: float, w) -> None:
    """One classical RK4 step of length ``h`` (s), in place on ``x``; ``w`` is scratch."""
    k1, k2, k3, k4, xs = w[0], w[1], w[2], w[3], w[4]
    n = x.shape[0]
    derivatives(x, u, p, k1)
    for i in range(n):
        xs[i] = x[i] + 0.5 * h * k1[i]
    derivatives(xs, u, p, k2)
    for i in range(n):
        xs[i] = x[i] + 0.5 * h * k2[i]
    derivatives(xs, u, p, k3)
    for i in range(n):
        xs[i] = x[i] + h * k3[i]
    derivatives(xs, u, p, k4)
    for i in range(n):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def advance(x, u: float, p, dt: float, substeps: int, w) -> float:
    """Advance the plant state ``x`` by one control period ``dt`` under a held command ``u``.

    Returns the largest contact force on the structure at the substep ends (N),
    so that an impact between two control samples is not missed.

    After each substep, a carriage whose velocity entered the stick band or
    crossed zero while the applied force is below static friction is stuck:
    its velocity is set to exactly zero (Karnopp).
    """
    h = dt / substeps
    xs, x_old = w[5], w[6]
    n = x.shape[0]
    peak = 0.0
    for _ in range(substeps):
        v_old = x[X_V]
        c_old = _contacts(x, p)
        if c_old != 0 and abs(v_old) > IMPACT_SPEED:
            # bouncing on a stiff contact: resolve the contact oscillation finely
            for _ in range(IMPACT_REFINE):
                rk4_step(x, u, p, h / IMPACT_REFINE, w)
                peak = max(peak, contact_force(x[X_Y], x[X_V], p))
        else:
            for i in range(n):
                x_old[i] = x[i]
            rk4_step(x, u, p, h, w)
            if _contacts(x, p) != c_old:
                for i in range(n):
                    x[i] = x_old[i]
                for _ in range(CONTACT_REFINE):
                    rk4_step(x, u, p, h / CONTACT_REFINE, w)
                    peak = max(peak, contact_force(x[X_Y], x[X_V], p))
        v_new = x[X_V]
        if abs(v_new) < p[P_VSTICK] or v_old * v_new < 0.0:
            for i in range(n):
                xs[i] = x[i]
            xs[X_V] = 0.0
            if abs(applied_force(xs, p)) <= p[P_FS]:
                x[X_V] = 0.0
        peak = max(peak, contact_force(x[X_Y], x[X_V], p))
    return peak
