"""What a step of the plant's integrator must know of a spool that moves within it.

The spool's state is known in closed form at any instant of a step (:mod:`.spool`); the
chamber equations see it only at RK4's stage times. These add, in closed form, what
those stages miss of its motion, and end a step where the spool turns back across one of
the flow's kinks (``docs/bench.md``, "Integration").
"""

from __future__ import annotations

import math

from numba import njit

from .params import P_INVM, P_SN, P_SP, P_UMAX, P_VW, P_VZ
from .spool import spool_after, spool_integrals, spool_turn, valve_transition


@njit(cache=True, forceinline=True)
def spool_missed(st, uc, fm, f1, x1, d1, gains, p, h):
    """What RK4 misses of a spool that moves within its step: ``(d p_P, d p_N, d v, d y)``.

    The spool's lag (200 Hz on the default card) is fast against a control period, and
    RK4 sees its opening at three instants only (Simpson's rule for the flow). But the
    flow is affine in the opening on each side of the null (``chamber_flow``), and the
    spool's repeated integrals are exact (``spool_integrals``). So the part of the
    opening that RK4's quadrature misses is added in closed form, through the step's
    ``gains`` (:func:`spool_gains`), against the weights RK4's stages give the opening
    in each state (worked out on the chain flow -> pressure -> force -> position)."""
    umax = p[P_UMAX]
    x0 = min(max(st[4], -umax), umax)
    j1, j2, j3 = spool_integrals(st[4] - uc, st[5], x1 - uc, d1, h, p)
    h2 = h * h
    miss_p = uc * h + j1 - h / 6.0 * (x0 + 4.0 * fm + f1)
    miss_v = 0.5 * uc * h2 + j2 - h2 / 6.0 * (x0 + 2.0 * fm)
    miss_y = uc * h2 * h / 6.0 + j3 - h2 * h / 12.0 * (x0 + fm)
    return gains[0] * miss_p, gains[1] * miss_p, gains[2] * miss_v, gains[2] * miss_y


@njit(cache=True, forceinline=True)
def spool_gains(st, uc: float, sliding: bool, k1, p):
    """How the spool's opening drives the state at a step's start: the pressure rates'
    gains ``d(dp_P/dt)/dx_v`` and ``d(dp_N/dt)/dx_v`` (Pa/(V s)), and the acceleration's
    (m/(V s3); zero unless ``sliding``), on the side of the null the spool is on or heads to (a
    step ends at the null: the side holds for the step), from the first stage ``k1``."""
    side = st[4] if st[4] != 0.0 else uc  # at the null: the side it heads to
    if side > 0.0:  # P's supply port open, N's exhaust (N's valve sees -x_v)
        g_p, g_n = k1[6], -k1[9]
    else:
        g_p, g_n = k1[7], -k1[8]
    g_a = (p[P_SP] * g_p - p[P_SN] * g_n) * p[P_INVM] if sliding else 0.0
    return g_p, g_n, g_a


@njit(cache=True, forceinline=True)
def spool_doubles_back(st, uc: float, x1: float, h: float, p) -> float:
    """The instant at which a spool that crossed one of the flow's kinks (its null, its
    limits) within a step ``h`` turns back, to be on its first side again by the step's
    end (at ``x1``); ``h`` when it does not. The step must end at the turn: the crossing
    shows no change of sign between the step's ends, and the flow would be taken on the
    wrong side of the kink in between.

    Between two turns the opening is monotonic (one turn a step at most: ``integrator.advance``),
    and it never leaves its error's envelope about the command (for a ringing spool
    ``e^2 + ((de + sigma e) / w_d)^2``, which decays): only a kink that the spool heads for,
    within reach, on the same side at both ends, calls for the turn's instant."""
    umax, w, z = p[P_UMAX], p[P_VW], p[P_VZ]
    x0, de0 = st[4], st[5]
    e0 = x0 - uc
    reach2 = math.inf
    if z < 1.0:
        reach2 = e0 * e0 + (de0 + z * w * e0) ** 2 / (w * w * (1.0 - z * z))
    t, x_turn = math.inf, x0  # the turn, found at the first kink that calls for it
    for level in (0.0, umax, -umax):
        heads = (x0 - level) * (x1 - level) > 0.0 and de0 * (level - x0) > 0.0
        if not heads or (level - uc) ** 2 > reach2:
            continue
        if t == math.inf:
            t = spool_turn(e0, de0, p)
            if t >= h:
                return h
            x_turn = spool_after(e0, de0, uc, valve_transition(t, p))[0]
        if (x_turn - level) * (x0 - level) < 0.0:
            return t
    return h
