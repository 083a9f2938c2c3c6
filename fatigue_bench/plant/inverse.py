"""The plant run backwards along a motion: the valve opening that follows it exactly.

Along a desired motion ``y(t), v(t), a(t)`` of the carriage in free motion, Newton's law
fixes the net pneumatic force each instant must give (``M a + b v`` and the friction),
and the chamber equations fix how fast the valve can change that force from the
pressures of the moment. One valve opening makes both chambers' flows (chamber N sees
``-u``), and the force's rate grows with it; so at every sample there is one opening
that brings the force to what the next sample needs, found by bisection on the model's
own :func:`~fatigue_bench.plant.model.chamber_rates`, and the pressures move on with it.

That opening is what any controller would need to follow the motion exactly: where it
is beyond the valve's full opening, no design follows the motion on this plant (a
feedback law needs more still, to correct its errors). The flow's conductance is linear
in the opening, so the search extends beyond the full opening at the same slope, and
the figure says by how much a valve would have to open.

Stuck (``|v|`` below the stick velocity), friction takes any value up to static
friction: the force needed is a band. A controller sees its reference ahead, so while
stuck the force ramps within the band to what the breakaway will need (no step in the
force at the start of a move), and at a stop it stays where it is.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .model import chamber_rates, pneumatic_force, sliding_friction
from .params import P_CMAX, P_FS, P_FV, P_M, P_UMAX, P_VSTICK

#: how far beyond the full opening the search extends (times u_max)
REACH = 20.0
SUBSTEPS = 4


@njit(cache=True)
def _force_after(u, pp, pn, y0, v0, y1, v1, dt, q):
    """The pressures and the net pneumatic force after ``dt`` at opening ``u``, the
    carriage moving from ``(y0, v0)`` to ``(y1, v1)`` (linear in between)."""
    h = dt / SUBSTEPS
    for i in range(SUBSTEPS):
        s = (i + 0.5) / SUBSTEPS
        r = chamber_rates(u, pp, pn, y0 + s * (y1 - y0), v0 + s * (v1 - v0), q)
        pp += h * r[0]
        pn += h * r[1]
    return pp, pn, pneumatic_force(pp, pn, q)


@njit(cache=True)
def _needed(v, a, p):
    """The net pneumatic force each sample needs, as a band ``(lo, hi)`` (N), and the
    next sample (from each) at which the carriage slides (-1: none)."""
    m, b, fs, v_stick = p[P_M], p[P_FV], p[P_FS], p[P_VSTICK]
    n = v.size
    lo, hi, nxt = np.empty(n), np.empty(n), np.full(n, -1)
    for k in range(n):
        need = m * a[k] + b * v[k]
        if abs(v[k]) >= v_stick:
            fr = sliding_friction(v[k], p)
            lo[k] = hi[k] = need + (fr if v[k] > 0.0 else -fr)
        else:
            lo[k], hi[k] = need - fs, need + fs
    j = -1
    for k in range(n - 1, -1, -1):
        nxt[k] = j
        if lo[k] == hi[k]:
            j = k
    return lo, hi, nxt


@njit(cache=True)
def opening_along(y, v, a, p, pp0, pn0, dt, u_out, pp_out, pn_out):
    """The opening (V) that follows the motion ``y, v, a`` (one entry a sample ``dt``
    apart) from the pressures ``pp0, pn0``, into ``u_out``; the pressures it makes, into
    ``pp_out, pn_out``. The motion is free: no structure or end stop pushes.

    Stuck, the force ramps evenly to what the next sliding sample needs (the nearest of
    it inside the band), as a controller that sees its reference ahead would preload the
    breakaway; a motion should start with some rest for that ramp."""
    q = p.copy()
    q[P_UMAX] = p[P_UMAX] * REACH
    q[P_CMAX] = p[P_CMAX] * REACH  # the same conductance per volt beyond the full opening
    lo, hi, nxt = _needed(v, a, p)
    pp, pn = pp0, pn0
    f_now = pneumatic_force(pp, pn, p)
    lim = q[P_UMAX]
    for k in range(y.size - 1):
        j = k + 1
        if lo[j] == hi[j]:
            target = lo[j]
        elif nxt[j] > 0:
            pre = min(max(lo[nxt[j]], lo[j]), hi[j])
            target = min(max(f_now + (pre - f_now) / (nxt[j] - k), lo[j]), hi[j])
        else:
            target = min(max(f_now, lo[j]), hi[j])
        vk = v[j]
        u_lo, u_hi = -lim, lim
        if _force_after(u_hi, pp, pn, y[k], v[k], y[j], vk, dt, q)[2] <= target:
            u_lo = u_hi
        elif _force_after(u_lo, pp, pn, y[k], v[k], y[j], vk, dt, q)[2] >= target:
            u_hi = u_lo
        else:
            for _ in range(50):
                mid = 0.5 * (u_lo + u_hi)
                if _force_after(mid, pp, pn, y[k], v[k], y[j], vk, dt, q)[2] > target:
                    u_hi = mid
                else:
                    u_lo = mid
        u = 0.5 * (u_lo + u_hi)
        pp, pn, f_now = _force_after(u, pp, pn, y[k], v[k], y[j], vk, dt, q)
        u_out[k] = u
        pp_out[k], pn_out[k] = pp, pn
    u_out[y.size - 1] = u_out[max(y.size - 2, 0)]
    pp_out[y.size - 1], pn_out[y.size - 1] = pp, pn
