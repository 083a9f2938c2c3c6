"""One control period of the plant: a hybrid integrator that follows the dynamics.

``advance`` is the only integrator the hot loop calls; the open-loop
``simulate_open_loop``, the closed-loop cycle kernel and the link's emulator call it once
per control period. Within the period the command is held, and:

- **The valve lag is exact.** The spool is a linear second-order lag driven by a
  constant command: its state at any time of the period is the closed-form solution
  (a 2x2 transition matrix, :mod:`.spool`), evaluated at the Runge-Kutta stage times.
  What those three instants miss of a spool that moves within the step is added in
  closed form, and a step ends where the spool turns back across its null or a limit
  (:mod:`.spool_step`): the closed loop's command changes every period, so its spool
  rings within every period.
- **Stiction is a constraint.** The carriage is either stuck (``v = 0`` exactly, ``y``
  fixed, the friction force whatever balances the applied force) or sliding in one
  direction (the Stribeck friction against that direction, for every stage of a step).
  A sliding carriage whose velocity reaches zero, and a stuck one whose applied force
  reaches static friction, end the step there: the event is located, and the mode is
  chosen anew from the forces at that instant.
- **Contacts are modes.** A contact's spring and damper act in a step only if they
  pushed at its start; a step that reaches a contact's edge, the point where it stops
  pushing, or the spool's null or limits (the flow's kinks) ends there. A spool event is
  timed on the spool's closed form alone (one trial step checks it), the others by
  Illinois on trial steps.
- **The steps follow the state.** Free motion takes ``substeps`` RK4 steps a period; a
  carriage sliding in a contact (the structure, an end stop) takes steps of
  ``CONTACT_H_OMEGA`` over the contact's rate while it rings, ``QUIET_H_OMEGA`` once it
  only creeps (``RING_SPEED``); the pressure equations bound the step by their own time
  constant (``PRESSURE_H_LAMBDA``).

The mechanics of a mode and its events are those of the independent reference in the
tests (solve_ivp with located stick and breakaway events).

The helpers are inlined by LLVM (``forceinline``), not by numba (``inline="always"``):
numba's inlining re-types every call site, and made the first compile of ``advance``
31 s; LLVM's costs about 1 s and runs as fast.
"""

from __future__ import annotations

import math

from numba import njit

from .model import (
    applied_force_s,
    chamber_rates,
    contact_force,
    pneumatic_force,
    sliding_friction,
    stop_force,
    stop_springs,
    structure_spring,
)
from .params import (
    P_CS,
    P_CSTOP,
    P_FS,
    P_FV,
    P_INVM,
    P_KS,
    P_KSTOP,
    P_L,
    P_UMAX,
    P_VDYN,
    P_VW,
    P_VZ,
    P_YS,
)
from .spool import spool_after, spool_crossing, valve_transition
from .spool_step import spool_doubles_back, spool_gains, spool_missed

#: Step of a carriage sliding in a contact, as a fraction of the contact's period over 2 pi:
#: RK4 at h omega = 0.2 keeps a bounce's amplitude to 1e-6 a step.
CONTACT_H_OMEGA = 0.2
#: A carriage sliding in a contact slower than this (m/s, the speed amplitude of its
#: ringing about the quasi-static state: 0.6 N of force on the default structure) creeps
#: with the forces; its steps only keep RK4 stable and close on the contact's mode:
#: h omega = QUIET_H_OMEGA (|R| = 0.994 a step there).
RING_SPEED = 2e-5
QUIET_H_OMEGA = 1.0
#: The step never exceeds this many time constants of the pressure equations (RK4 is
#: stable to 2.78 on the real axis; the laminar flow near supply in a dead volume is the
#: fastest of them).
PRESSURE_H_LAMBDA = 1.5
#: A bound on the steps of one period, against a chatter of events that would not let
#: time move on (never reached in the bundled profiles): a period that reaches it is an
#: error (the run stops, its completed cycles kept), never a period cut short.
MAX_STEPS = 100_000
#: Events are located to this width of their time bracket (s).
TAU_TOL = 1e-10
EVENT_ITERATIONS = 100

STUCK = 0.0
N_EVENTS = 10
#: the first of the spool's events (its null, then its limits), the last three
SPOOL_EVENTS = 7


@njit(cache=True, forceinline=True)
def _rhs(pp, pn, v, y, xv, mode, touch, p):
    """``(dp_P, dp_N, dv, dy)`` with the spool at ``xv``, in a friction mode (``0`` stuck,
    ``+1`` / ``-1`` sliding forwards / backwards) and a contact mode ``touch``
    (:func:`_touching`), then the chamber equations' partials and slopes (``chamber_rates``):
    each mode's forces are smooth, so that no RK4 stage feels a contact the step has not
    reached, or one it has left."""
    d_pp, d_pn, jp, jn, s_pi, s_po, s_ni, s_no = chamber_rates(xv, pp, pn, y, v, p)
    if mode == STUCK:
        return d_pp, d_pn, 0.0, 0.0, jp, jn, s_pi, s_po, s_ni, s_no
    f_app = pneumatic_force(pp, pn, p) - p[P_FV] * v
    if touch & 1:
        f_app -= structure_spring(y, v, p)
    if touch & 6:
        upper, lower = stop_springs(y, v, p)
        f_app -= upper if touch & 2 else lower
    dv = (f_app - mode * sliding_friction(v, p)) * p[P_INVM]
    return d_pp, d_pn, dv, v, jp, jn, s_pi, s_po, s_ni, s_no


@njit(cache=True, forceinline=True)
def _touching(y: float, v: float, p) -> int:
    """The contacts that push at a state: 1 the structure, 2 the upper end stop, 4 the
    lower one (as :func:`~fatigue_bench.plant.model.contact_force` and ``stop_force``)."""
    stop = stop_force(y, v, p)
    return (
        (1 if contact_force(y, v, p) > 0.0 else 0)
        + (2 if stop > 0.0 else 0)
        + (4 if stop < 0.0 else 0)
    )


@njit(cache=True, forceinline=True)
def _rk4(pp, pn, v, y, xvm, xv1, mode, touch, p, h, k1):
    """One RK4 step of the pressures and the mechanics from the first stage ``k1``, with
    the spool at the step's middle and end given (``xvm``, ``xv1``)."""
    hh = 0.5 * h
    k2 = _rhs(pp + hh * k1[0], pn + hh * k1[1], v + hh * k1[2], y + hh * k1[3], xvm, mode, touch, p)
    k3 = _rhs(pp + hh * k2[0], pn + hh * k2[1], v + hh * k2[2], y + hh * k2[3], xvm, mode, touch, p)
    k4 = _rhs(pp + h * k3[0], pn + h * k3[1], v + h * k3[2], y + h * k3[3], xv1, mode, touch, p)
    s = h / 6.0
    return (
        pp + s * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        pn + s * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        v + s * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        y + s * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
    )


@njit(cache=True, forceinline=True)
def _trial(st, uc, mode, touch, p, h, k1, gains, vdyn, a_free, h_free):
    """The state ``(p_P, p_N, v, y, x_v, dx_v)`` after a step ``h`` from ``st``
    (``a_free``: the spool's transition over half the free step ``h_free``)."""
    umax = p[P_UMAX]
    if vdyn:
        a = a_free if h == h_free else valve_transition(0.5 * h, p)
        e0, de0 = st[4] - uc, st[5]
        xm, dm = spool_after(e0, de0, uc, a)
        x1, d1 = spool_after(xm - uc, dm, uc, a)
        fm = min(max(xm, -umax), umax)
        f1 = min(max(x1, -umax), umax)
    else:
        x1, d1 = st[4], st[5]
        xm = fm = f1 = uc
    r = _rk4(st[0], st[1], st[2], st[3], fm, f1, mode, touch, p, h, k1)
    if not vdyn or abs(xm) >= umax:  # the flow does not follow the spool in this step
        return r[0], r[1], r[2], r[3], x1, d1
    c = spool_missed(st, uc, fm, f1, x1, d1, gains, p, h)
    return r[0] + c[0], r[1] + c[1], r[2] + c[2], r[3] + c[3], x1, d1


@njit(cache=True, forceinline=True)
def _event_values(s, mode, p):
    """The event functions at state ``s``: the velocity in the sliding direction (or the
    margin of static friction over the applied force, stuck), and the carriage's distance
    beyond the structure and beyond each end stop, the force of each contact's spring
    and damper (a contact pushes only while it is positive), and the spool opening at its
    null and at its limits (the flow's kinks in time)."""
    half = 0.5 * p[P_L]
    if mode == STUCK:
        g0 = p[P_FS] - abs(applied_force_s(s[0], s[1], 0.0, s[3], p))
    else:
        g0 = mode * s[2]
    y, v, xv, umax = s[3], s[2], s[4], p[P_UMAX]
    upper, lower = stop_springs(y, v, p)
    return (
        g0,
        y - p[P_YS],
        y - half,
        y + half,
        # where a contact's spring and damper stop pushing: a contact only pushes
        structure_spring(y, v, p),
        upper,
        lower,
        # the spool through its null (supply and exhaust ports swap) and its limits
        xv,
        xv - umax,
        xv + umax,
    )


@njit(cache=True, forceinline=True)
def _crossed(a, b, i: int) -> bool:
    """Whether event ``i`` fired between the event values ``a`` and ``b``: strictly to the
    other side (a contact force is zero at the contact's edge, so landing on the edge is
    not yet inside)."""
    if i == 0:
        return a[0] >= 0.0 and b[0] < 0.0
    return a[i] * b[i] < 0.0 or (a[i] == 0.0 and b[i] != 0.0)


@njit(cache=True, forceinline=True)
def _first_crossed(g_start, g, g_lo, lo: float, hi: float) -> int:
    """Of the events that fired between ``g_start`` and ``g`` (at ``hi``), the one whose
    linear estimate from ``g_lo`` (at ``lo``) fired first; -1 when none did."""
    first, when = -1, hi
    for i in range(N_EVENTS):
        if _crossed(g_start, g, i):
            est = lo + (hi - lo) * g_lo[i] / (g_lo[i] - g[i]) if g_lo[i] != g[i] else hi
            if first < 0 or est < when:
                first, when = i, est
    return first


@njit(cache=True, forceinline=True)
def _n_crossed(a, b) -> int:
    """How many events fired between the event values ``a`` and ``b``."""
    n = 0
    for i in range(N_EVENTS):
        if _crossed(a, b, i):
            n += 1
    return n


@njit(cache=True, forceinline=True)
def _locate(st, uc, mode, touch, p, h, k1, gains, vdyn, a_free, h_free, g_start, end, g_end):
    """The earliest event of a step ``h`` from ``st`` that ended at ``end`` (event values
    ``g_end``) with an event fired: the step ``tau`` just past it (to ``TAU_TOL``), the
    state there and its event values.

    Illinois on the event that fires first, the bracket kept by "has any event fired",
    so that a step through a kink (where RK4 is no guide) cannot skip an earlier event."""
    lo, hi = 0.0, h
    g_lo, g_hi, best = g_start, g_end, end
    i = _first_crossed(g_start, g_hi, g_lo, lo, hi)
    a, b = g_lo[i], g_hi[i]
    side = 0
    if vdyn and i >= SPOOL_EVENTS:
        # the spool's kink: its motion is known in closed form, so the crossing is timed
        # on it alone; one trial step checks that nothing else fired before it
        level = (0.0, p[P_UMAX], -p[P_UMAX])[i - SPOOL_EVENTS]
        t0, t1 = spool_crossing(st[4] - uc, st[5], uc - level, h, p, TAU_TOL, EVENT_ITERATIONS)
        trial = _trial(st, uc, mode, touch, p, t1, k1, gains, vdyn, a_free, h_free)
        g = _event_values(trial, mode, p)
        if _crossed(g_start, g, i) and _n_crossed(g_start, g) == 1:
            return t1, trial, g
        j = _first_crossed(g_start, g, g_lo, lo, t1)
        if j >= 0:  # another event came first
            hi, g_hi, best, i = t1, g, trial, j
            b = g[i]
        else:  # rounding left the step's end short of the kink: past it from there
            lo, g_lo = t1, g
        a = g_lo[i]
    for _ in range(EVENT_ITERATIONS):
        if hi - lo <= TAU_TOL:
            break
        tau = hi - b * (hi - lo) / (b - a) if a != b else 0.5 * (lo + hi)
        if not (lo < tau < hi):
            tau = 0.5 * (lo + hi)
        trial = _trial(st, uc, mode, touch, p, tau, k1, gains, vdyn, a_free, h_free)
        g = _event_values(trial, mode, p)
        j = _first_crossed(g_start, g, g_lo, lo, tau)
        if j >= 0:
            hi, g_hi, best = tau, g, trial
            if j != i:  # an earlier event: follow it instead
                i, side = j, 0
                a = g_lo[i]
            elif side == 1:
                a *= 0.5
            b = g[i]
            side = 1
        else:
            lo, g_lo = tau, g
            a = g[i]
            if side == -1:
                b *= 0.5
            side = -1
    return hi, best, g_hi


@njit(cache=True, forceinline=True)
def _contact_omega(k: float, c: float, p) -> float:
    """A contact's fastest rate (rad/s): its natural frequency plus its damping rate."""
    return max(math.sqrt(k * p[P_INVM]) + c * p[P_INVM], 1e-9)


@njit(cache=True, forceinline=True)
def _mode_of(pp, pn, v, y, p) -> float:
    """The friction mode at a state: sliding with the velocity, or, at rest, stuck
    unless the applied force beats static friction (then sliding its way)."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    f = applied_force_s(pp, pn, 0.0, y, p)
    if abs(f) <= p[P_FS]:
        return STUCK
    return 1.0 if f > 0.0 else -1.0


@njit(cache=True, forceinline=True)
def _step(v: float, k1, mode: float, touch: int, h: float, w_structure: float, w_stop: float):
    """The step from a state of velocity ``v`` and first stage ``k1``, at most ``h``: the
    pressure equations bound it by their time constant, and a carriage sliding in a
    contact by the contact's rate (its ringing resolved, or only RK4 kept stable on it)."""
    stiff = max(-k1[4], -k1[5], 0.0)
    if stiff * h > PRESSURE_H_LAMBDA:
        h = PRESSURE_H_LAMBDA / stiff
    if mode != STUCK and touch:
        w = w_structure if touch & 1 else w_stop
        ring = math.sqrt(v * v + (k1[2] / w) ** 2)
        h_c = (CONTACT_H_OMEGA if ring > RING_SPEED else QUIET_H_OMEGA) / w
        if h > h_c:
            h = h_c
    return h


@njit(cache=True, forceinline=True)
def advance(x, u: float, p, dt: float, substeps: int) -> float:
    """Advance the plant state ``x`` by one control period ``dt`` under a held command ``u``.

    ``substeps`` RK4 steps a period in free motion; contacts, stick and slip choose their
    own (module docstring). Returns the largest contact force on the structure at the
    step ends (N), so that an impact between two control samples is not missed.
    """
    umax = p[P_UMAX]
    uc = min(max(u, -umax), umax)
    vdyn = p[P_VDYN] > 0.0
    h_free = dt / substeps
    if vdyn and p[P_VZ] < 1.0:  # at most one turn of a ringing spool a step (spool_turn)
        h_free = min(h_free, math.pi / (p[P_VW] * math.sqrt(1.0 - p[P_VZ] * p[P_VZ])))
    a_free = valve_transition(0.5 * h_free, p)
    w_structure = _contact_omega(p[P_KS], p[P_CS], p)
    w_stop = _contact_omega(p[P_KSTOP], p[P_CSTOP], p)
    st = (x[0], x[1], x[2], x[3], x[4], x[5])
    peak = contact_force(st[3], st[2], p)
    t = 0.0
    for _ in range(MAX_STEPS):
        if dt - t <= TAU_TOL:
            break
        mode = _mode_of(st[0], st[1], st[2], st[3], p)
        if mode == STUCK:
            st = (st[0], st[1], 0.0, st[3], st[4], st[5])
        f_xv = min(max(st[4], -umax), umax) if vdyn else uc
        touch = _touching(st[3], st[2], p)
        k1 = _rhs(st[0], st[1], st[2], st[3], f_xv, mode, touch, p)
        gains = spool_gains(st, uc, mode != STUCK, k1, p) if vdyn else (0.0, 0.0, 0.0)
        h = _step(st[2], k1, mode, touch, min(h_free, dt - t), w_structure, w_stop)
        end = _trial(st, uc, mode, touch, p, h, k1, gains, vdyn, a_free, h_free)
        if vdyn:
            t_turn = spool_doubles_back(st, uc, end[4], h, p)
            if t_turn < h:
                h = t_turn
                end = _trial(st, uc, mode, touch, p, h, k1, gains, vdyn, a_free, h_free)
        g0 = _event_values(st, mode, p)
        g1 = _event_values(end, mode, p)
        if _first_crossed(g0, g1, g0, 0.0, h) >= 0:
            h, end, g1 = _locate(
                st, uc, mode, touch, p, h, k1, gains, vdyn, a_free, h_free, g0, end, g1
            )
            if mode != STUCK and _crossed(g0, g1, 0):
                # the velocity reached zero: the next step chooses stuck or reversing
                end = (end[0], end[1], 0.0, end[3], end[4], end[5])
        st = end
        t += h
        peak = max(peak, contact_force(st[3], st[2], p))
    if dt - t > TAU_TOL:  # never a period cut short in silence
        raise RuntimeError(
            "the plant's integrator did not finish a control period in MAX_STEPS steps"
        )
    x[0], x[1], x[2], x[3], x[4], x[5] = st
    return peak
