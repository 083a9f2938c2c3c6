"""Fixed-step RK4 over one control period, with the stick projection of the Karnopp band.

``advance`` is the only integrator the hot loop calls; the open-loop
``simulate_open_loop`` and, later, the closed-loop cycle kernel call it once
per control period.
"""

from __future__ import annotations

from numba import njit

from .model import applied_force_s, contact_force, rates, stop_force
from .params import P_FS, P_VSTICK

#: A substep in which a contact opens or closes is redone in this many smaller steps,
#: so that the kink of the contact force does not cost RK4 its accuracy.
CONTACT_REFINE = 16
#: While the carriage moves faster than this in a contact (m/s), substeps are cut in
#: IMPACT_REFINE: a bounce on a 5e7 N/m wall rings at ~270 Hz with the default mass.
IMPACT_SPEED = 1e-3
IMPACT_REFINE = 4


@njit(cache=True)
def _contacts_s(y: float, v: float, p) -> int:
    """Bit mask of the active contacts: 1 the structure, 2 an end stop."""
    return (1 if contact_force(y, v, p) > 0.0 else 0) + (2 if stop_force(y, v, p) != 0.0 else 0)


@njit(cache=True)
def _rk4(a0, a1, a2, a3, a4, a5, u, p, h):
    """One classical RK4 step on the six scalar states; returns the new states."""
    k1 = rates(a0, a1, a2, a3, a4, a5, u, p)
    hh = 0.5 * h
    k2 = rates(
        a0 + hh * k1[0],
        a1 + hh * k1[1],
        a2 + hh * k1[2],
        a3 + hh * k1[3],
        a4 + hh * k1[4],
        a5 + hh * k1[5],
        u,
        p,
    )
    k3 = rates(
        a0 + hh * k2[0],
        a1 + hh * k2[1],
        a2 + hh * k2[2],
        a3 + hh * k2[3],
        a4 + hh * k2[4],
        a5 + hh * k2[5],
        u,
        p,
    )
    k4 = rates(
        a0 + h * k3[0],
        a1 + h * k3[1],
        a2 + h * k3[2],
        a3 + h * k3[3],
        a4 + h * k3[4],
        a5 + h * k3[5],
        u,
        p,
    )
    s = h / 6.0
    return (
        a0 + s * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        a1 + s * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        a2 + s * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        a3 + s * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
        a4 + s * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
        a5 + s * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
    )


@njit(cache=True)
def advance(x, u: float, p, dt: float, substeps: int) -> float:
    """Advance the plant state ``x`` by one control period ``dt`` under a held command ``u``.

    Returns the largest contact force on the structure at the substep ends (N),
    so that an impact between two control samples is not missed.

    After each substep, a carriage whose velocity entered the stick band or
    crossed zero while the applied force is below static friction is stuck:
    its velocity is set to exactly zero (Karnopp).
    """
    h = dt / substeps
    peak = 0.0
    a0, a1, a2, a3, a4, a5 = x[0], x[1], x[2], x[3], x[4], x[5]
    for _ in range(substeps):
        v_old = a2
        c_old = _contacts_s(a3, a2, p)
        if c_old != 0 and abs(v_old) > IMPACT_SPEED:
            # bouncing on a stiff contact: resolve the contact oscillation finely
            for _ in range(IMPACT_REFINE):
                a0, a1, a2, a3, a4, a5 = _rk4(a0, a1, a2, a3, a4, a5, u, p, h / IMPACT_REFINE)
                peak = max(peak, contact_force(a3, a2, p))
        else:
            b = _rk4(a0, a1, a2, a3, a4, a5, u, p, h)
            if _contacts_s(b[3], b[2], p) != c_old:
                for _ in range(CONTACT_REFINE):
                    a0, a1, a2, a3, a4, a5 = _rk4(a0, a1, a2, a3, a4, a5, u, p, h / CONTACT_REFINE)
                    peak = max(peak, contact_force(a3, a2, p))
            else:
                a0, a1, a2, a3, a4, a5 = b
        if (abs(a2) < p[P_VSTICK] or v_old * a2 < 0.0) and abs(
            applied_force_s(a0, a1, 0.0, a3, p)
        ) <= p[P_FS]:
            a2 = 0.0
        peak = max(peak, contact_force(a3, a2, p))
    x[0], x[1], x[2], x[3], x[4], x[5] = a0, a1, a2, a3, a4, a5
    return peak
