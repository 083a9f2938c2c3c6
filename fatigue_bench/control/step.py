"""The controller step: observer, hybrid supervisor, position and force laws, bumpless transfer.

``u = controller_step(state, meas, ref, c)`` is compiled and shared: the
simulated campaign calls it inside its compiled loop, the real-time loop calls
it once per period against a real bench. It sees only the sensed signals
``meas`` (position, two pressures, load cell), the reference row ``ref`` of the
current sample and the design constants ``c``; everything it remembers lives in
``state`` (so a run can stop after any cycle and resume bit for bit).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..plant.flow import chamber_flow
from ..plant.model import volumes
from ..plant.params import P_K, P_R, P_SN, P_SP, P_T
from ..plant.sensors import M_F, M_PN, M_PP, M_Y

# --- reference row layout (one row a control period) --------------------------
R_YD, R_VD, R_AD, R_JD, R_FD, R_PPD, R_PND, R_UD, R_KP, R_KN, R_WANT, R_UFF = range(12)
N_REF = 12  # R_UFF: the feed-forward learnt from cycle to cycle (0 without learning)

# --- controller constants ----------------------------------------------------
(
    C_T,
    C_W2,
    C_2ZW,
    C_B,
    C_KY,
    C_KV,
    C_KA,
    C_M,
    C_FV,
    C_SP,
    C_SN,
    C_FPN0,
    C_FEQ7,
    C_UMAX,
    C_TAUB,
    C_STRATEGY,
) = range(16)
C_KPF = 16  # gain of the pressure filter's correction (0..1)
C_AD = 17  # observer A_d, 16 entries row-major
C_BD = C_AD + 16  # observer B_d, 4 entries
C_L = C_BD + 4  # observer gain, 4 entries
C_TRA = C_L + 4  # transfer transient: discrete A (9 entries, row-major)
C_TRK = C_TRA + 9  # transfer transient: its gains [k_y, k_v, k_a] (jerk = -k . e)
C_DECAY = C_TRK + 3  # per-period decay factor of the bumpless offset, exp(-T / tau_b)
C_VAPP = C_DECAY + 1  # contact strategy: approach speed (m/s)
C_FDET = C_VAPP + 1  # contact strategy: force that counts as contact (N)
C_NAPP = C_FDET + 1  # contact strategy: longest approach (samples) before switching anyway
C_LOADCELL = C_NAPP + 1  # 1 if a load cell is fitted (detection on it), else 0
C_FSNOM = C_LOADCELL + 1  # nominal static friction (N), for detection on the observer
N_C = C_FSNOM + 1
assert C_STRATEGY < C_KPF < C_AD

# --- controller state ---------------------------------------------------------
(
    S_YH,
    S_VH,
    S_DH,
    S_UPREV,
    S_MODE,
    S_OFF,
    S_FPREV,
    S_INIT,
    S_ULAW,
    S_PPH,
    S_PNH,
    S_DDH,
    S_EY,
    S_EV,
    S_EA,
    S_APPK,  # contact strategy: samples since the approach began (-1: not approaching)
    S_CONTACT,  # contact strategy: 1 once the contact has been sensed in this force phase
    S_UFB,  # the feedback part of the acting law's command (what learning learns from)
) = range(18)
N_S = 18

MODE_POSITION, MODE_FORCE = 0.0, 1.0
STRATEGY_DESIRED_POSITION, STRATEGY_CONTACT = 0.0, 1.0


def new_state() -> np.ndarray:
    """A controller that has not yet seen a sample."""
    st = np.zeros(N_S)
    st[S_APPK] = -1.0
    return st


@njit(cache=True)
def filter_pressures(st, meas, c, pn) -> None:
    """Model-based pressure filter: predict with the chamber equations of the nominal model
    under the last command, correct with the sensors (a fixed-gain Kalman-like filter)."""
    if st[S_INIT] == 0.0:
        st[S_PPH], st[S_PNH] = meas[M_PP], meas[M_PN]
        return
    dt = c[C_T]
    krt = pn[P_K] * pn[P_R] * pn[P_T]
    vp, vn = volumes(st[S_YH], pn)
    v = st[S_VH]
    u = st[S_UPREV]
    # chamber P
    q, dq = chamber_flow(u, st[S_PPH], pn)
    f = krt / vp * q - pn[P_K] * pn[P_SP] * st[S_PPH] * v / vp
    df = krt / vp * dq - pn[P_K] * pn[P_SP] * v / vp
    pp = st[S_PPH] + dt * f / (1.0 - dt * df)
    # chamber N (its valve sees -u)
    q, dq = chamber_flow(-u, st[S_PNH], pn)
    f = krt / vn * q + pn[P_K] * pn[P_SN] * st[S_PNH] * v / vn
    df = krt / vn * dq + pn[P_K] * pn[P_SN] * v / vn
    pnn = st[S_PNH] + dt * f / (1.0 - dt * df)
    g = c[C_KPF]
    st[S_PPH] = pp + g * (meas[M_PP] - pp)
    st[S_PNH] = pnn + g * (meas[M_PN] - pnn)


@njit(cache=True)
def pneumatic_force_est(st, c) -> float:
    """Net pneumatic force from the filtered pressures (N)."""
    return c[C_SP] * st[S_PPH] - c[C_SN] * st[S_PNH] - c[C_FPN0]


@njit(cache=True)
def force_eq7(pp: float, pn: float, c) -> float:
    """The paper's Eq. 7 force estimate from two pressures (N)."""
    return c[C_SP] * pp - c[C_SN] * pn - c[C_FEQ7]


@njit(cache=True)
def observe(st, meas, c, pn) -> float:
    """Update the pressure, position, velocity and unknown-force estimates.

    Returns the acceleration estimate: pneumatic force minus viscous friction
    minus the estimated unknown force (dry friction, contact), over the mass.
    """
    filter_pressures(st, meas, c, pn)
    fpn = pneumatic_force_est(st, c)
    if st[S_INIT] == 0.0:
        st[S_YH], st[S_VH], st[S_DH], st[S_DDH] = meas[M_Y], 0.0, fpn, 0.0
        st[S_INIT] = 1.0
    else:
        z0 = st[S_YH]
        z1 = st[S_VH]
        z2 = st[S_DH]
        z3 = st[S_DDH]
        f0 = st[S_FPREV]
        a = C_AD
        b0 = c[a] * z0 + c[a + 1] * z1 + c[a + 2] * z2 + c[a + 3] * z3 + c[C_BD] * f0
        b1 = c[a + 4] * z0 + c[a + 5] * z1 + c[a + 6] * z2 + c[a + 7] * z3 + c[C_BD + 1] * f0
        b2 = c[a + 8] * z0 + c[a + 9] * z1 + c[a + 10] * z2 + c[a + 11] * z3 + c[C_BD + 2] * f0
        b3 = c[a + 12] * z0 + c[a + 13] * z1 + c[a + 14] * z2 + c[a + 15] * z3 + c[C_BD + 3] * f0
        e = meas[M_Y] - b0
        st[S_YH] = b0 + c[C_L] * e
        st[S_VH] = b1 + c[C_L + 1] * e
        st[S_DH] = b2 + c[C_L + 2] * e
        st[S_DDH] = b3 + c[C_L + 3] * e
    st[S_FPREV] = fpn
    return (fpn - c[C_FV] * st[S_VH] - st[S_DH]) / c[C_M]


@njit(cache=True)
def position_law(st, a_hat: float, ref, c, creep_y: float = 0.0, creep_v: float = 0.0) -> float:
    """Eq. 13-15 with consistent signs: cancel the model, then place the error dynamics.

    The law tracks ``y_d + e_r`` where ``e_r`` is the transfer transient: zero in
    ordinary tracking, set to the tracking error at a switch into position
    control and decaying on its own (slower) polynomial, so that the new law
    does not demand a command step to catch a reference already under way.
    ``creep_y``, ``creep_v`` extend the reference during a contact approach.
    """
    e_y, e_v, e_a = st[S_EY], st[S_EV], st[S_EA]
    j_tr = -(c[C_TRK] * e_y + c[C_TRK + 1] * e_v + c[C_TRK + 2] * e_a)
    j_c = (
        ref[R_JD]
        + j_tr
        - c[C_KA] * (a_hat - ref[R_AD] - e_a)
        - c[C_KV] * (st[S_VH] - ref[R_VD] - creep_v - e_v)
        - c[C_KY] * (st[S_YH] - ref[R_YD] - creep_y - e_y)
    )
    st[S_UFB] = (j_c - ref[R_JD] - j_tr) / c[C_B]
    return (c[C_W2] * st[S_VH] + c[C_2ZW] * a_hat + j_c) / c[C_B]


@njit(cache=True)
def advance_transient(st, c) -> None:
    """One control period of the transfer transient ``e_r`` (exact discretisation)."""
    e0, e1, e2 = st[S_EY], st[S_EV], st[S_EA]
    a = C_TRA
    st[S_EY] = c[a] * e0 + c[a + 1] * e1 + c[a + 2] * e2
    st[S_EV] = c[a + 3] * e0 + c[a + 4] * e1 + c[a + 5] * e2
    st[S_EA] = c[a + 6] * e0 + c[a + 7] * e1 + c[a + 8] * e2


@njit(cache=True)
def force_law(st, ref) -> float:
    """Eq. 16 around the off-line reference trajectory of state and input (filtered pressures)."""
    fb = -ref[R_KP] * (st[S_PPH] - ref[R_PPD]) - ref[R_KN] * (st[S_PNH] - ref[R_PND])
    st[S_UFB] = fb
    return ref[R_UD] + fb


@njit(cache=True)
def supervise(st, meas, ref, c) -> float:
    """The switching strategy: which law acts at this sample.

    * desired-position (the paper's): the desired position alone decides; the
      decision is precomputed in ``ref[R_WANT]`` from the threshold.
    * contact: where the paper would switch, the position loop goes on and creeps
      towards the structure at the approach speed until the contact is sensed (the
      load cell, or without one the unknown-force estimate beyond static friction),
      then force control takes over; it switches anyway when the force ramp is due.
      Back to position control as in the paper.
    """
    want = ref[R_WANT] > 0.5
    if c[C_STRATEGY] == STRATEGY_DESIRED_POSITION:
        return MODE_FORCE if want else MODE_POSITION
    if not want:
        st[S_APPK] = -1.0
        st[S_CONTACT] = 0.0
        return MODE_POSITION
    if st[S_CONTACT] > 0.5:
        return MODE_FORCE
    st[S_APPK] = 0.0 if st[S_APPK] < 0.0 else st[S_APPK] + 1.0
    if c[C_LOADCELL] > 0.5:
        seen = meas[M_F] > c[C_FDET]
    else:
        seen = st[S_DH] > c[C_FSNOM] + c[C_FDET]
    if seen or st[S_APPK] >= c[C_NAPP]:
        st[S_CONTACT] = 1.0
        return MODE_FORCE
    return MODE_POSITION


@njit(cache=True)
def controller_step(st, meas, ref, c, pn) -> float:
    """One control period: the command ``u`` (V) for the sensed signals ``meas``.

    ``pn`` is the nominal bench model the controller was designed with (the
    simulated plant may differ from it).
    """
    a_hat = observe(st, meas, c, pn)
    mode = supervise(st, meas, ref, c)
    if mode == MODE_POSITION and st[S_MODE] != MODE_POSITION:
        # re-initialise the position reference on the carriage's current state
        st[S_EY] = st[S_YH] - ref[R_YD]
        st[S_EV] = st[S_VH] - ref[R_VD]
        st[S_EA] = a_hat - ref[R_AD]
    if mode == MODE_FORCE:
        u_law = force_law(st, ref)
    else:
        creep_y = creep_v = 0.0
        if st[S_APPK] >= 0.0:  # a contact approach
            creep_v = c[C_VAPP]
            creep_y = c[C_VAPP] * st[S_APPK] * c[C_T]
        u_law = position_law(st, a_hat, ref, c, creep_y, creep_v)
        advance_transient(st, c)
    if mode != st[S_MODE]:
        # bumpless transfer: the new law starts from the last command, the offset decays
        st[S_OFF] = st[S_UPREV] - u_law
        st[S_MODE] = mode
    else:
        st[S_MODE] = mode
        st[S_OFF] *= c[C_DECAY]
    umax = c[C_UMAX]
    u = min(max(u_law + st[S_OFF] + ref[R_UFF], -umax), umax)
    st[S_ULAW] = u_law
    st[S_UPREV] = u
    return u
