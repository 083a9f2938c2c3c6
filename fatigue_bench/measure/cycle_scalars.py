"""The per-cycle statistics of a record, compiled: one pass over the cycle's samples.

:func:`scalars` computes every statistic of :func:`.statistics.cycle_statistics` that
does not need the load cycles' smoothing or a plug-in, from the record as the kernel
wrote it (row by row: no column-major copy is made). The definitions are those of
:mod:`fatigue_bench.spec.statistics`; ``tests/support/statistics_reference.py`` holds
them in plain numpy, and a test holds the two equal on records of every kind of bench
(sums are taken in order here, pairwise there: they agree to rounding).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..control.record import K

#: the statistics :func:`scalars` returns, in its order
SCALARS = (
    "pos_mae_mm", "pos_max_err_mm", "static_err_fwd_mm", "static_err_bwd_mm", "force_mae_n",
    "force_max_err_n", "load_mae_n", "load_max_err_n", "impact_speed_mm_s", "contact_peak_n",
    "force_peak_n", "force_valley_n", "pos_peak_mm", "pos_valley_mm", "load_mean_n",
    "load_amplitude_n", "load_r_ratio", "loop_energy_mj", "stiffness_n_mm", "u_max_v",
    "u_sat_frac", "u_gov_frac", "switch_du_v", "track_du_max_v", "t_switch_force_s",
    "t_switch_position_s",
)  # fmt: skip
#: the constants :func:`scalars` takes, in its order (``Measuring`` and the reference's)
CONSTANTS = ("dt", "kf0", "kf1", "kb0", "kb1", "k_ramp_default", "ramp_up_s", "base_n",
             "u_max", "plateau_n", "resolution_m", "load_cell", "truth", "load_floor_n",
             "static_window", "impact_window", "switch_window", "min_r2", "u_gov")  # fmt: skip
_C = {name: i for i, name in enumerate(CONSTANTS)}
DT, KF0, KF1, KB0, KB1, K_RAMP0, RAMP_UP, BASE = (_C[k] for k in CONSTANTS[:8])
U_MAX, PLATEAU, RES, LOAD_CELL, TRUTH, FLOOR = (_C[k] for k in CONSTANTS[8:14])
W_STATIC, W_IMPACT, W_SWITCH, MIN_R2, U_GOV = (_C[k] for k in CONSTANTS[14:])


@njit(cache=True)
def loads(rec, c):
    """The load on the structure, its peak until the next sample, and the carriage's
    speed: the truth in simulation, else the load cell above its noise floor and the
    velocity estimate."""
    n = rec.shape[0]
    load, peak, speed = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        if c[TRUTH] > 0.0:
            load[k], peak[k] = rec[k, K.contact_force_n], rec[k, K.contact_peak_in_period_n]
            speed[k] = rec[k, K.v_m_s]
        else:
            f = rec[k, K.load_meas_n]
            f = f if math.isfinite(f) and f >= c[FLOOR] else 0.0
            load[k], peak[k], speed[k] = f, f, rec[k, K.v_est_m_s]
    return load, peak, speed


@njit(cache=True)
def ramp_start(rec, c) -> int:
    """The last sample before the force reference rises from its value at the switch to
    force control (the start of the load ramp); the scheduled one without a switch."""
    n = rec.shape[0]
    for k0 in range(n):
        if rec[k0, K.mode] > 0.5:
            for k in range(k0, n):
                if rec[k, K.f_ref_n] > rec[k0, K.f_ref_n] + 1e-9:
                    return k - 1
            break
    return int(c[K_RAMP0])


@njit(cache=True)
def _mean_of(values, lo: int, hi: int) -> float:
    """The mean of ``values[lo:hi]`` with Python's slice bounds (negative from the end)."""
    n = values.size
    lo = max(lo + n, 0) if lo < 0 else min(lo, n)
    hi = max(hi + n, 0) if hi < 0 else min(hi, n)
    if hi <= lo:
        return np.nan
    return values[lo:hi].mean()


@njit(cache=True)
def _stiffness(rec, c, k_ramp: int) -> float:
    """The slope (N/mm) of the measured force on the measured position over 20-80 % of
    the ramp-up (NaN when fewer than 10 samples, under 5 encoder steps, or r2 < 0.9)."""
    n = rec.shape[0]
    hi = min(k_ramp + int(round(c[RAMP_UP] / c[DT])) + 2, n)
    plateau = c[PLATEAU]
    ys, fs = np.empty(max(hi - k_ramp, 0)), np.empty(max(hi - k_ramp, 0))
    m = 0
    for k in range(k_ramp, hi):
        f_d = rec[k, K.f_ref_n] - c[BASE]
        if f_d >= plateau:
            break  # the ramp-up only
        if 0.2 * plateau <= f_d <= 0.8 * plateau:
            ys[m] = rec[k, K.y_meas_m]
            fs[m] = rec[k, K.load_meas_n] if c[LOAD_CELL] > 0.0 else rec[k, K.force_est_n]
            m += 1
    if m < 10:
        return np.nan
    y, f = ys[:m], fs[:m]
    if y.max() - y.min() < 5.0 * max(c[RES], 1e-9):
        return np.nan
    dy, df = y - y.mean(), f - f.mean()
    vyy, vff, vyf = (dy * dy).sum(), (df * df).sum(), (dy * df).sum()
    if not (vyy > 0.0 and vff > 0.0 and vyf * vyf >= c[MIN_R2] * vyy * vff):
        return np.nan
    return vyf / vyy * 1e-3


@njit(cache=True)
def _switch_steps(rec, moves, k_force: int, k_pos: int, c):
    """The largest command step right after either switch, and the largest in ordinary
    tracking (the moves away from the switches)."""
    n = rec.shape[0]
    win = int(round(c[W_SWITCH] / c[DT]))
    du = np.empty(n)
    du[0] = 0.0
    for k in range(1, n):
        du[k] = abs(rec[k, K.u_v] - rec[k - 1, K.u_v])
    ordinary = moves.copy()
    switch_du = 0.0
    for ks in (k_force, k_pos):
        if ks > 0:
            ordinary[max(ks - win, 0) : ks + 5 * win] = False
            if ks < n:
                switch_du = max(switch_du, du[ks : ks + win].max())
    track = -np.inf
    for k in range(n):
        if ordinary[k]:
            track = max(track, du[k])
    return switch_du, track


@njit(cache=True)
def scalars(rec, y_d, c):
    """The statistics of :data:`SCALARS` of one cycle's record ``rec`` (its desired
    position ``y_d``; ``c`` the constants of :data:`CONSTANTS`).

    Long because it is one pass: every sum and extreme is taken in the same loop over
    the samples, which is what makes it cheap; the windows after it are short."""
    n, dt = rec.shape[0], c[DT]
    load, peak, speed = loads(rec, c)
    moves = np.zeros(n, dtype=np.bool_)
    y_err = np.empty(n)
    k_force = k_pos = -1
    nm = nf = 0
    pos_sum = pos_max = f_sum = f_max = l_sum = l_max = 0.0
    over, meas_max, meas_min = -np.inf, -np.inf, np.inf
    y_max, y_min, load_max, load_min, energy = -np.inf, np.inf, -np.inf, np.inf, 0.0
    u_abs_max, saturated, governed, k_contact = 0.0, 0, 0, -1
    for k in range(n):
        row = rec[k]
        mode = row[K.mode]
        if k > 0 and mode != rec[k - 1, K.mode]:
            if k_force < 0:
                k_force = k
            elif k_pos < 0:
                k_pos = k
        y = row[K.y_meas_m]
        e = (y - y_d[k]) * 1e3
        y_err[k] = e
        in_move = (c[KF0] <= k <= c[KF1]) or (c[KB0] <= k <= c[KB1])
        if in_move and mode < 0.5:
            moves[k] = True
            nm += 1
            pos_sum += abs(e)
            pos_max = max(pos_max, abs(e))
        f_ref = row[K.f_ref_n]
        if mode > 0.5:
            nf += 1
            fe, le = abs(f_ref - row[K.force_est_n]), abs(f_ref - load[k])
            f_sum, f_max, l_sum, l_max = f_sum + fe, max(f_max, fe), l_sum + le, max(l_max, le)
            over = max(over, peak[k] - f_ref)
            f = row[K.load_meas_n] if c[LOAD_CELL] > 0.0 else row[K.force_est_n]
            meas_max, meas_min = max(meas_max, f), min(meas_min, f)
        y_max, y_min = max(y_max, y), min(y_min, y)
        load_max, load_min = max(load_max, load[k]), min(load_min, load[k])
        if k > 0:
            energy += 0.5 * (load[k] + load[k - 1]) * (y - rec[k - 1, K.y_meas_m])
        u = abs(row[K.u_v])
        u_abs_max = max(u_abs_max, u)
        saturated += u >= c[U_MAX] * (1.0 - 1e-9)
        governed += mode < 0.5 and u >= c[U_GOV] * (1.0 - 1e-9)
        if k_contact < 0 and load[k] > 0.0:
            k_contact = k
    impact = contact = 0.0
    if k_contact >= 0:
        impact = abs(speed[max(k_contact - 1, 0)]) * 1e3
        hi = min(k_contact + int(round(c[W_IMPACT] / dt)), n)
        for k in range(k_contact, hi):
            contact = max(contact, peak[k] - rec[k, K.f_ref_n])
    nwin = max(1, int(round(c[W_STATIC] / dt)))
    k_ramp = ramp_start(rec, c)
    switch_du, track_du = _switch_steps(rec, moves, k_force, k_pos, c)
    r = load_min / load_max if load_max != 0.0 else np.nan
    nan = np.nan
    return np.array([
        pos_sum / nm if nm else nan, pos_max if nm else nan,
        _mean_of(y_err, k_ramp - nwin, k_ramp), _mean_of(y_err, -nwin, n),
        f_sum / nf if nf else nan, f_max if nf else nan,
        l_sum / nf if nf else nan, max(l_max, over) if nf else nan,
        impact, contact, meas_max if nf else nan, meas_min if nf else nan,
        y_max * 1e3, y_min * 1e3,
        0.5 * (load_max + load_min), 0.5 * (load_max - load_min), r, energy * 1e3,
        _stiffness(rec, c, k_ramp), u_abs_max, saturated / n, governed / n, switch_du, track_du,
        k_force * dt if k_force > 0 else nan, k_pos * dt if k_pos > 0 else nan,
    ])  # fmt: skip
