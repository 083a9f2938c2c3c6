"""A tight scipy reference of the open-loop plant, for comparison with the fixed-step kernel.

Each constant-voltage segment is integrated separately (the command is held), with
Radau at rtol 1e-9 unless told otherwise (``method``: a ``solve_ivp`` method for stiff
problems; the closed loop uses LSODA, see ``reference_loop``). Dry friction is handled as
a hybrid system with events: sliding until the velocity crosses zero, stuck (v = 0,
y fixed) until the applied force beats static friction. This is independent of the
kernel's Karnopp projection.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from fatigue_bench.plant.model import applied_force, derivatives
from fatigue_bench.plant.params import P_FS, P_VSTICK, X_V

# The kernel's Karnopp band is not used here: sliding friction is the Stribeck curve down
# to v = 0 exactly, where an event hands over to the stuck state. (Integrated with the band,
# a sliding carriage would freeze at the band's edge and creep on at v_stick.)
NO_BAND = 1e-12
RELEASE_SPEED = 1e-9  # the velocity a breakaway starts from, in the applied force's direction


def reference_response(x0, u_seq, p, dt, rtol=1e-9, atol=None, method="Radau"):
    """States at every sample time ``k dt``, shape (len(u_seq), 6)."""
    atol = np.array([1e-3, 1e-3, 1e-9, 1e-10, 1e-7, 1e-4]) if atol is None else atol
    x = np.array(x0, dtype=float)
    out = np.empty((len(u_seq), x.size))
    out[0] = x
    dx = np.zeros_like(x)
    k = 0
    n = len(u_seq)
    while k < n - 1:
        j = k
        while j + 1 < n - 1 and u_seq[j + 1] == u_seq[k]:
            j += 1
        t0, t1 = k * dt, (j + 1) * dt
        u = float(u_seq[k])
        times = np.arange(k + 1, j + 2) * dt
        x, states = _hybrid_segment(x, u, p, t0, t1, times, rtol, atol, dx, method)
        out[k + 1 : j + 2] = states
        k = j + 1
    return out


def _stuck(x, p):
    xs = x.copy()
    xs[X_V] = 0.0
    return abs(applied_force(xs, p)) <= p[P_FS]


def _hybrid_segment(x, u, p, t0, t1, times, rtol, atol, dx, method="Radau"):
    p = p.copy()
    p[P_VSTICK] = NO_BAND
    states = np.empty((len(times), x.size))
    filled = 0
    t = t0
    stuck = x[X_V] == 0.0 and _stuck(x, p)
    fs = p[P_FS]
    while t < t1 - 1e-15:
        if stuck:

            def rhs(_t, z):
                derivatives(z, u, p, dx)
                out = dx.copy()
                out[2] = 0.0
                out[3] = 0.0
                return out

            def breakaway(_t, z):
                zz = z.copy()
                zz[X_V] = 0.0
                return abs(applied_force(zz, p)) - fs * (1 + 1e-9)

            breakaway.terminal = True
            events = [breakaway]
        else:

            def rhs(_t, z):
                derivatives(z, u, p, dx)
                return dx.copy()

            def halt(_t, z):
                return z[X_V]

            halt.terminal = True
            events = [halt] if x[X_V] != 0.0 else []
        want = times[(times > t + 1e-15) & (times <= t1 + 1e-15)]
        sol = solve_ivp(
            rhs,
            (t, t1),
            x,
            method=method,
            rtol=rtol,
            atol=atol,
            events=events,
            dense_output=True,
            max_step=1e-3,
        )
        t_end = sol.t[-1]
        sel = want[want <= t_end + 1e-15]
        if sel.size:
            states[filled : filled + sel.size] = sol.sol(sel).T
            filled += sel.size
        x = sol.y[:, -1].copy()
        t = t_end
        if sol.status == 1:  # an event fired
            if stuck:
                stuck = False
                # leave the stick band with the sign of the applied force
                zz = x.copy()
                zz[X_V] = 0.0
                x[X_V] = np.sign(applied_force(zz, p)) * RELEASE_SPEED
            else:
                x[X_V] = 0.0
                stuck = _stuck(x, p)
                if not stuck:
                    zz = x.copy()
                    x[X_V] = np.sign(applied_force(zz, p)) * RELEASE_SPEED
    return x, states
