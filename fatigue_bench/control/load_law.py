"""Load control: the force loop closed on the load cell, around the pressure force loop.

The paper's force law (Eq. 16) makes the pressure-estimated force of Eq. 7 follow the
reference; what the specimen feels is that force less the cylinder's friction and the
carriage's inertia. Here an outer loop on the measured load sets the force the inner loop
follows:

    F_cmd = F_d + F_fr(v_d) tanh(dF_d/dt / fdot_0) - D (v - v_d) + K_p e + I,
    dI/dt = K_i e,   e = F_d - F_load,   v_d = (dF_d/dt) / k_s

(the friction the reference's motion will meet, on the nominal Stribeck curve at the
velocity v_d the structure asks for, fed forward; damping D on the velocity error, which
keeps the negative slope of the Stribeck curve from making the carriage stick and slip;
a PI on the load error for the rest, its integral bounded and held while the command
saturates), and the
inner loop makes the Eq. 7 force follow ``F_cmd`` with the pole of Eq. 11-12:

    u = u_0(F_cmd) + dF_d/dt / b_F(F_cmd) - K_F(F_cmd) (F_eq7 - F_cmd)

with ``u_0`` the command that holds a force at rest, ``b_F`` the force's input gain and
``K_F`` the force-error gain, tabulated along the force (``control/load_design.py``; the
derivation is in docs/load-control.md).
"""

from __future__ import annotations

import math

from numba import njit

from ..plant.model import eq7_force
from ..plant.sensors import M_F
from ..references import waveform
from .layout import FORCE_TABLE, C, S


@njit(cache=True, forceinline=True)
def _table(c, at: int, f: float) -> float:
    """Linear interpolation of the force table starting at ``c[at]``, clamped at its ends."""
    x = (f - c[C.ft_f0]) / c[C.ft_df]
    if x <= 0.0:
        return c[at]
    if x >= FORCE_TABLE - 1:
        return c[at + FORCE_TABLE - 1]
    i = int(x)
    w = x - i
    return c[at + i] * (1.0 - w) + c[at + i + 1] * w


#: the load cycle's shape, compiled from its one home
wave_shape = njit(cache=True, forceinline=True)(waveform.wave_shape)


@njit(cache=True, forceinline=True)
def block_of(c, i: float) -> int:
    """The block of load cycle ``i`` (0, 1, ...): the blocks in order, repeated."""
    r = i % c[C.pf_round]
    n = int(c[C.pf_blocks])
    for b in range(n - 1):
        r -= c[C.pb_cycles + b]
        if r < 0.0:
            return b
    return n - 1


@njit(cache=True, forceinline=True)
def commanded_peak(st, c, b: int) -> float:
    """Block ``b``'s peak as commanded: its target and its correction (N, baseline in)."""
    return c[C.pf_base] + c[C.pb_peak + b] + st[S.w_dpeak + b]


@njit(cache=True, forceinline=True)
def history_point(c, k: int) -> float:
    """A history's turning point ``k`` of the approach, as its target (N above the
    baseline; before the first, the plateau)."""
    return c[C.pv_level + k] if k >= 0 else c[C.pf_plateau]


@njit(cache=True, forceinline=True)
def history_peak(st, c, k: int, top: float) -> float:
    """The commanded peak at turning point ``k`` (odd; -1: the plateau, ``top``): its
    target and the compensation's share of the swing up to it (N, baseline in)."""
    if k < 0:
        return top
    a = c[C.pv_level + k]
    return c[C.pf_base] + a + st[S.w_gain_peak] * (a - history_point(c, k - 1))


@njit(cache=True, forceinline=True)
def cycle_levels(st, c, i: float, top: float) -> tuple[float, float, float]:
    """Load cycle ``i``'s levels as commanded (N, baseline in): the peak before it, its
    valley, its peak; a block programme's with their corrections, or a history's turning
    points (``pv_level``: valley ``i`` at ``2i``, the peak after it at ``2i + 1``). Before
    the first load cycle is the plateau, ``top``."""
    base = c[C.pf_base]
    if c[C.pf_points] > 0.0:
        k = int(2.0 * i)
        v = c[C.pv_level + k]
        valley = base + v + st[S.w_gain_valley] * (v - history_point(c, k - 1))
        return history_peak(st, c, k - 1, top), valley, history_peak(st, c, k + 1, top)
    b = block_of(c, i)
    before = commanded_peak(st, c, block_of(c, i - 1.0)) if i >= 1.0 else top
    return before, base + c[C.pb_valley + b] + st[S.w_dvalley + b], commanded_peak(st, c, b)


@njit(cache=True, forceinline=True)
def load_phase_reference(st, c, j: float) -> tuple[float, float]:
    """The load reference ``(F_d, dF_d/dt)`` of a load phase that began at a sensed contact:
    from the load sensed then, a ramp up to the plateau, the hold, the load cycles if the
    profile has any, a ramp down to the baseline (the profile's ramp_up_s, hold_s,
    waveform, ramp_down_s), ``j`` samples in. Load cycle ``i`` runs from the peak before
    it (its block's, or the block's before; the plateau before the first) down to its
    block's valley and up to its block's peak (``references/waveform.py``)."""
    dt = c[C.dt]
    base = c[C.pf_base]
    up, hold, down = c[C.pf_up], c[C.pf_hold], c[C.pf_down]
    top = commanded_peak(st, c, 0) if c[C.pf_wave] > 0.0 else base + c[C.pf_plateau]
    f0 = st[S.f_start]
    if j <= up:
        return f0 + (top - f0) * j / up, (top - f0) / (up * dt)
    if j <= up + hold:
        return top, 0.0
    j -= up + hold
    if c[C.pf_wave] > 0.0:
        period, n = c[C.pf_period], c[C.pf_cycles]
        if j <= n * period:
            x = j / period
            i = math.floor(x)
            s, ds = wave_shape(c[C.pf_wave], x - i, c[C.pf_edge])
            before, valley, after = cycle_levels(st, c, min(i, n - 1.0), top)
            # down from the peak before (at i = n: the last peak itself), up to the next
            hi = before if x - i < 0.5 and i < n else after
            return valley + (hi - valley) * s, (hi - valley) * ds / (period * dt)
        j -= n * period
        top = cycle_levels(st, c, n - 1.0, top)[2]
    if j <= down:
        return top - (top - base) * j / down, -(top - base) / (down * dt)
    return base, 0.0


@njit(cache=True, forceinline=True)
def adapt_history(st, c, k: int, e: float) -> None:
    """A history's compensation at the close of turning point ``k``'s window (``e``: the
    extreme the load reached there): the share of the swing into a peak (a valley) added
    to its command moves by ``pf_gain`` of the share the load missed it by, within
    ``pb_limit[0]``; swings under a twentieth of the plateau teach nothing (noise)."""
    target = c[C.pv_level + k]
    swing = target - history_point(c, k - 1)
    if abs(swing) < 0.05 * c[C.pf_plateau]:
        return
    at = S.w_gain_peak if k % 2 == 1 else S.w_gain_valley
    g = st[at] + c[C.pf_gain] * (target - e) / swing
    st[at] = min(max(g, -c[C.pb_limit]), c[C.pb_limit])


@njit(cache=True, forceinline=True)
def compensate(st, meas, c, j: float) -> None:
    """Peak-valley compensation, ``j`` samples into the load phase: the measured load's
    extreme over each window (peak ``i``: a quarter of a load cycle either side of its
    instant; valley ``i`` likewise; the load low-passed over a 200th of a load cycle,
    which keeps the load cell's noise off the extremes), and at the window's end the
    commanded peak (valley) of its block corrected by ``pf_gain`` of what that extreme
    missed its target by, within the block's ``pb_limit``. The corrections carry over
    from cycle to cycle (the state), one per block: a block met again starts from its own."""
    if j == 0.0:
        st[S.w_half] = -1.0
        st[S.w_load] = meas[M_F] - c[C.pf_base]
    if c[C.pf_gain] <= 0.0:
        return
    x = (j - c[C.pf_up] - c[C.pf_hold]) / c[C.pf_period]
    if x < 0.0 or x > c[C.pf_cycles]:
        return
    load = st[S.w_load] + c[C.pf_alpha] * (meas[M_F] - c[C.pf_base] - st[S.w_load])
    st[S.w_load] = load
    window = math.floor(2.0 * x + 0.5)
    last = st[S.w_half]
    if window == last:
        e = st[S.w_extreme]
        st[S.w_extreme] = max(e, load) if window % 2.0 == 0.0 else min(e, load)
        return
    e = st[S.w_extreme]
    if c[C.pf_points] > 0.0:
        if e == e and last >= 1.0:
            adapt_history(st, c, int(last) - 1, e)
    elif e == e and last >= 2.0 and last % 2.0 == 0.0:  # peak i closed (peak 0: the hold's end)
        b = block_of(c, last / 2.0 - 1.0)  # the peak ends load cycle i - 1
        d = st[S.w_dpeak + b] + c[C.pf_gain] * (c[C.pb_peak + b] - e)
        st[S.w_dpeak + b] = min(max(d, -c[C.pb_limit + b]), c[C.pb_limit + b])
    elif e == e and last >= 1.0 and last % 2.0 == 1.0:  # valley i closed
        b = block_of(c, (last - 1.0) / 2.0)
        d = st[S.w_dvalley + b] + c[C.pf_gain] * (c[C.pb_valley + b] - e)
        st[S.w_dvalley + b] = min(max(d, -c[C.pb_limit + b]), c[C.pb_limit + b])
    st[S.w_half] = window
    st[S.w_extreme] = load


@njit(cache=True, forceinline=True)
def load_law(st, meas, f_d: float, fdot: float, fdot_lead: float, c) -> tuple[float, float]:
    """The command ``(u_law, u_fb)`` that makes the measured load follow ``f_d``
    (``fdot`` its rate now, ``fdot_lead`` a little ahead, where the friction turns)."""
    e = f_d - meas[M_F]
    integral = st[S.load_int]
    # the friction the reference's motion will meet, on the nominal Stribeck curve at the
    # velocity the structure asks for (v_d = dF_d/dt / k_s), and damping on the velocity error
    v_d = fdot / c[C.l_ks]
    r = fdot_lead / c[C.l_ks] / c[C.l_vs]
    stribeck = c[C.l_fc] + (c[C.l_fs] - c[C.l_fc]) * math.exp(-r * r)
    friction = stribeck * math.tanh(fdot_lead / c[C.l_fdot0])
    handover = st[S.f_handover] * c[C.l_decay]
    if fdot_lead * st[S.fdot_prev] <= 0.0 and fdot_lead != st[S.fdot_prev]:
        # the reference starts, stops or turns: what the integral held against the friction
        # of the last stretch is wrong for the next one; hand it over smoothly, so that the
        # command force is continuous and the new compensation takes over in a few ms
        handover += integral + st[S.f_friction] - friction
        integral = 0.0
    st[S.fdot_prev], st[S.f_friction], st[S.f_handover] = fdot_lead, friction, handover
    # integrate unless the last command saturated in the direction the error pushes
    saturated = abs(st[S.u_prev]) >= c[C.u_max] * (1.0 - 1e-9) and st[S.u_prev] * e > 0.0
    if not saturated:
        integral += c[C.l_ki] * c[C.dt] * e
        integral = min(max(integral, -c[C.l_imax]), c[C.l_imax])
    st[S.load_int] = integral
    damping = -c[C.l_damp] * (st[S.v_hat] - v_d)
    f_cmd = f_d + friction + handover + damping + c[C.l_kp] * e + integral
    f_eq7 = eq7_force(st[S.p_p_hat], st[S.p_n_hat], c[C.s_p], c[C.s_n], c[C.f_eq7])
    u_ff = _table(c, C.ft_u, f_cmd) + fdot * _table(c, C.ft_inv_bf, f_cmd)
    fb = -_table(c, C.ft_kf, f_cmd) * (f_eq7 - f_cmd)
    return u_ff + fb, fb
