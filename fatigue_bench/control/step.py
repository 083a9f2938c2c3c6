"""The controller step: observer, hybrid supervisor, position and force laws, bumpless transfer.

``u = controller_step(st, meas, ref, c, p_nom)`` is compiled and shared: the simulated
campaign calls it inside its compiled loop, the real-time link once per period against
a real bench. It sees only the sensed signals ``meas`` (position, two pressures, load
cell), the reference row ``ref`` of the current sample, the design constants ``c`` and
the nominal bench model ``p_nom``; everything it remembers lives in ``st`` (so a run can
stop after any cycle and resume bit for bit). The layouts of ``ref``, ``c`` and ``st``
are declared in :mod:`fatigue_bench.control.layout`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..plant.model import chamber_rates, eq7_force
from ..plant.sensors import M_PN, M_PP, M_Y
from .layout import LAW_LOAD_CELL, MODE_FORCE, MODE_POSITION, STATE, C, R, S
from .load_law import compensate, load_law, load_phase_reference
from .strategies import supervise


def new_state() -> np.ndarray:
    """A controller that has not yet seen a sample."""
    st = np.zeros(STATE.size)
    st[S.approach_k] = -1.0
    st[S.load_k] = -1.0
    st[S.w_half] = -1.0
    return st


@njit(cache=True, forceinline=True)
def _row4(c, at: int, z0: float, z1: float, z2: float, z3: float) -> float:
    """Row ``at`` of a 4x4 row-major matrix stored in ``c``, times ``z``."""
    return c[at] * z0 + c[at + 1] * z1 + c[at + 2] * z2 + c[at + 3] * z3


@njit(cache=True, forceinline=True)
def _row3(c, at: int, z0: float, z1: float, z2: float) -> float:
    return c[at] * z0 + c[at + 1] * z1 + c[at + 2] * z2


@njit(cache=True, forceinline=True)
def filter_pressures(st, meas, c, p_nom) -> None:
    """Model-based pressure filter: predict with the chamber equations of the nominal model
    under the last command, correct with the sensors (a fixed-gain Kalman-like filter)."""
    if st[S.started] == 0.0:
        st[S.p_p_hat], st[S.p_n_hat] = meas[M_PP], meas[M_PN]
        return
    dt = c[C.dt]
    fp, fn, jp, jn = chamber_rates(
        st[S.u_prev], st[S.p_p_hat], st[S.p_n_hat], st[S.y_hat], st[S.v_hat], p_nom
    )[:4]
    # one linearly implicit Euler step of each chamber
    pp = st[S.p_p_hat] + dt * fp / (1.0 - dt * jp)
    pnn = st[S.p_n_hat] + dt * fn / (1.0 - dt * jn)
    # creeping on to the structure, the model carries the estimate: the net force that
    # drives a creep is a newton or two, below the transducers' noise on it
    approaching = st[S.approach_k] >= 0.0 and st[S.contact_seen] < 0.5
    g = c[C.k_pf_app] if approaching else c[C.k_pf]
    st[S.p_p_hat] = pp + g * (meas[M_PP] - pp)
    st[S.p_n_hat] = pnn + g * (meas[M_PN] - pnn)


@njit(cache=True, forceinline=True)
def pneumatic_force_est(st, c) -> float:
    """Net pneumatic force from the filtered pressures (N)."""
    return eq7_force(st[S.p_p_hat], st[S.p_n_hat], c[C.s_p], c[C.s_n], c[C.f_pn0])


@njit(cache=True, forceinline=True)
def force_eq7(pp: float, pn: float, c) -> float:
    """The paper's Eq. 7 force estimate from two pressures (N)."""
    return eq7_force(pp, pn, c[C.s_p], c[C.s_n], c[C.f_eq7])


@njit(cache=True, forceinline=True)
def observe(st, meas, c, p_nom) -> float:
    """Update the pressure, position, velocity and unknown-force estimates.

    Returns the acceleration estimate: pneumatic force minus viscous friction
    minus the estimated unknown force (dry friction, contact), over the mass.
    """
    filter_pressures(st, meas, c, p_nom)
    fpn = pneumatic_force_est(st, c)
    if st[S.started] == 0.0:
        st[S.y_hat], st[S.v_hat], st[S.d_hat], st[S.dd_hat] = meas[M_Y], 0.0, fpn, 0.0
        st[S.started] = 1.0
    else:
        z0, z1, z2, z3 = st[S.y_hat], st[S.v_hat], st[S.d_hat], st[S.dd_hat]
        f0 = st[S.f_prev]
        a, b = C.obs_a, C.obs_b
        b0 = _row4(c, a, z0, z1, z2, z3) + c[b] * f0
        b1 = _row4(c, a + 4, z0, z1, z2, z3) + c[b + 1] * f0
        b2 = _row4(c, a + 8, z0, z1, z2, z3) + c[b + 2] * f0
        b3 = _row4(c, a + 12, z0, z1, z2, z3) + c[b + 3] * f0
        e = meas[M_Y] - b0
        st[S.y_hat] = b0 + c[C.obs_l] * e
        st[S.v_hat] = b1 + c[C.obs_l + 1] * e
        st[S.d_hat] = b2 + c[C.obs_l + 2] * e
        st[S.dd_hat] = b3 + c[C.obs_l + 3] * e
    st[S.f_prev] = fpn
    return (fpn - c[C.f_v] * st[S.v_hat] - st[S.d_hat]) / c[C.mass]


@njit(cache=True, forceinline=True)
def position_law(st, a_hat: float, ref, c, dy: float, dv: float) -> tuple[float, float]:
    """Eq. 13-15 with consistent signs: cancel the model, then place the error dynamics.

    Returns the command and its feedback part ``(u_law, u_fb)``. The law tracks
    ``y_d + dy + e_r``: ``dy``, ``dv`` come from the switching strategy (an approach),
    ``e_r`` is the transfer transient: zero in ordinary tracking, set to the tracking
    error at a switch into position control and decaying on its own (slower)
    polynomial, so that the new law does not demand a command step to catch a
    reference already under way.
    """
    e_y, e_v, e_a = st[S.e_y], st[S.e_v], st[S.e_a]
    j_tr = -_row3(c, C.tr_k, e_y, e_v, e_a)
    err = st[S.y_hat] - ref[R.y_d] - dy - e_y
    resting = ref[R.v_d] == 0.0 and ref[R.a_d] == 0.0 and dy == 0.0 and dv == 0.0
    j_hold = 0.0
    if resting and abs(err) < c[C.in_pos]:
        # in position: no push towards a breakaway that would slip past, and the net push
        # taken to zero, where static friction holds the carriage with all its margin
        # against the chambers' drift at rest (the leaks, the command's noise)
        err = 0.0
        j_hold = c[C.k_hold] * st[S.f_prev]
    j_c = (
        ref[R.j_d]
        + j_tr
        - c[C.k_a] * (a_hat - ref[R.a_d] - e_a)
        - c[C.k_v] * (st[S.v_hat] - ref[R.v_d] - dv - e_v)
        - c[C.k_y] * err
        - j_hold
    )
    u_fb = (j_c - ref[R.j_d] - j_tr) / c[C.b]
    return (c[C.w2] * st[S.v_hat] + c[C.two_zw] * a_hat + j_c) / c[C.b], u_fb


@njit(cache=True, forceinline=True)
def advance_transient(st, c) -> None:
    """One control period of the transfer transient ``e_r`` (exact discretisation)."""
    e0, e1, e2 = st[S.e_y], st[S.e_v], st[S.e_a]
    a = C.tr_a
    st[S.e_y] = _row3(c, a, e0, e1, e2)
    st[S.e_v] = _row3(c, a + 3, e0, e1, e2)
    st[S.e_a] = _row3(c, a + 6, e0, e1, e2)


@njit(cache=True, forceinline=True)
def govern(st, c, u_law: float, u_rest: float) -> float:
    """Keep the position law's command within the valve: where it would pass ``u_gov``,
    the reference the law tracks (``y_d + e_r``) takes the jerk the valve cannot give
    (the transient's input over this period), so the law goes on tracking a reference
    the carriage can follow, and the error against ``y_d`` is what the valve costs."""
    u = u_law + u_rest
    lim = c[C.u_gov]
    if abs(u) <= lim:
        return u_law
    du = (lim if u > 0.0 else -lim) - u
    dj = c[C.b] * du
    st[S.e_y] += c[C.tr_b] * dj
    st[S.e_v] += c[C.tr_b + 1] * dj
    st[S.e_a] += c[C.tr_b + 2] * dj
    return u_law + du


@njit(cache=True, forceinline=True)
def force_law(st, ref) -> tuple[float, float]:
    """Eq. 16 around the off-line reference trajectory of state and input (filtered
    pressures); returns ``(u_law, u_fb)``."""
    fb = -ref[R.k_p] * (st[S.p_p_hat] - ref[R.p_pd]) - ref[R.k_n] * (st[S.p_n_hat] - ref[R.p_nd])
    return ref[R.u_d] + fb, fb


@njit(cache=True)
def controller_step(st, meas, ref, c, p_nom) -> float:
    """One control period: the command ``u`` (V) for the sensed signals ``meas``.

    ``p_nom`` is the nominal bench model the controller was designed with (the
    simulated plant may differ from it).
    """
    a_hat = observe(st, meas, c, p_nom)
    mode, dy, dv = supervise(st, meas, ref, c)
    if mode == MODE_POSITION and st[S.mode] != MODE_POSITION:
        # re-initialise the position reference on the carriage's current state
        st[S.e_y] = st[S.y_hat] - ref[R.y_d]
        st[S.e_v] = st[S.v_hat] - ref[R.v_d]
        st[S.e_a] = a_hat - ref[R.a_d]
    st[S.f_ref] = ref[R.f_d]
    if mode == MODE_FORCE and c[C.law] == LAW_LOAD_CELL:
        if st[S.load_k] >= 0.0:  # a load phase that began at the sensed contact
            compensate(st, meas, c, st[S.load_k])
            f_d, fdot = load_phase_reference(st, c, st[S.load_k])
            _, fdot_lead = load_phase_reference(st, c, st[S.load_k] + c[C.l_lead])
        else:
            f_d, fdot, fdot_lead = ref[R.f_d], ref[R.fdot_d], ref[R.fdot_lead]
        st[S.f_ref] = f_d
        u_law, u_fb = load_law(st, meas, f_d, fdot, fdot_lead, c)
    elif mode == MODE_FORCE:
        u_law, u_fb = force_law(st, ref)
    else:
        st[S.load_int] = st[S.f_handover] = st[S.f_friction] = st[S.fdot_prev] = 0.0
        u_law, u_fb = position_law(st, a_hat, ref, c, dy, dv)
        advance_transient(st, c)
    st[S.u_feedback] = u_fb
    if mode != st[S.mode]:
        # bumpless transfer: the new law starts from the last command, the offset decays
        st[S.u_offset] = st[S.u_prev] - u_law
        st[S.mode] = mode
    else:
        st[S.u_offset] *= c[C.decay]
    if mode == MODE_POSITION and c[C.u_gov] > 0.0:
        u_law = govern(st, c, u_law, st[S.u_offset] + ref[R.u_ff])
    umax = c[C.u_max]
    u = min(max(u_law + st[S.u_offset] + ref[R.u_ff], -umax), umax)
    st[S.u_law] = u_law
    st[S.u_prev] = u
    return u
