"""The per-cycle statistics in plain numpy, as they were defined before they were
compiled (``fatigue_bench/measure/cycle_scalars.py``): an independent statement of the
definitions of ``fatigue_bench.spec.statistics`` that the compiled ones are held to."""

from __future__ import annotations

import numpy as np

from fatigue_bench.control.record import K
from fatigue_bench.measure.statistics import Measuring
from fatigue_bench.references.cycle import CycleReference

STATIC_WINDOW_S = 0.1
IMPACT_WINDOW_S = 0.2
SWITCH_WINDOW_S = 0.02
MIN_STIFFNESS_R2 = 0.9


def ramp_start(rec: np.ndarray, ref: CycleReference) -> int:
    """The last sample before the force reference the controller tracked rises from its
    value at the switch to force control (the start of the load ramp)."""
    mode, f_ref = rec[:, K.mode], rec[:, K.f_ref_n]
    force = np.flatnonzero(mode > 0.5)
    if force.size:
        k0 = int(force[0])
        rising = np.flatnonzero(f_ref[k0:] > f_ref[k0] + 1e-9)
        if rising.size:
            return k0 + int(rising[0]) - 1
    return ref.k_switch_force + ref.k_ramp_offset


def measured_stiffness(rec: np.ndarray, ref: CycleReference, m: Measuring) -> float:
    """Slope (N/mm) of the measured force against the measured position over the ramp-up,
    20-80 % of the plateau.

    NaN when the encoder cannot see the deflection: when it spans fewer than 5 encoder
    steps, or when the position explains less than 90 % of the force's variance (a rigid
    wall: what moves is noise, stick-slip and the impact's bounce, not a deflection)."""
    plateau_n = m.plateau_n
    k0 = ramp_start(rec, ref)
    sl = slice(k0, min(k0 + int(round(ref.ramp_up_s / ref.dt)) + 2, ref.n))
    f_d = rec[sl, K.f_ref_n] - ref.base_n
    top = np.flatnonzero(f_d >= plateau_n)
    rising = np.arange(f_d.size) < (top[0] if top.size else f_d.size)  # the ramp-up only
    k = k0 + np.flatnonzero(rising & (f_d >= 0.2 * plateau_n) & (f_d <= 0.8 * plateau_n))
    if k.size < 10:
        return float("nan")
    y = rec[k, K.y_meas_m]
    force = rec[k, K.load_meas_n] if m.load_cell else rec[k, K.force_est_n]
    if np.ptp(y) < 5 * max(m.resolution_m, 1e-9):
        return float("nan")
    r = np.corrcoef(y, force)[0, 1]
    if not r**2 >= MIN_STIFFNESS_R2:
        return float("nan")
    slope = np.polyfit(y, force, 1)[0]
    return float(slope * 1e-3)


def load_signal(rec: np.ndarray, m: Measuring) -> np.ndarray:
    """The cycle's load on the structure (N), as the load statistics measure it."""
    return _load_signals(rec, m)[0]


def _load_signals(rec: np.ndarray, m: Measuring) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The load on the structure, its peak until the next sample, and the carriage's
    speed: the truth in simulation, else the load cell (above its noise floor) and the
    velocity estimate."""
    if m.truth:
        return rec[:, K.contact_force_n], rec[:, K.contact_peak_in_period_n], rec[:, K.v_m_s]
    load = rec[:, K.load_meas_n]
    load = np.where(np.isfinite(load) & (load >= m.load_floor_n), load, 0.0)
    return load, load, rec[:, K.v_est_m_s]


def _contact(load, load_peak, speed, f_ref, ref: CycleReference) -> tuple[float, float]:
    """The impact speed (mm/s) at the first contact of the cycle, and the largest load
    above the reference in the contact's first ``IMPACT_WINDOW_S`` (peaks between samples
    included)."""
    contact = load > 0.0
    if not contact.any():
        return 0.0, 0.0
    k_c = int(np.argmax(contact))
    impact = abs(speed[max(k_c - 1, 0)]) * 1e3
    sl = slice(k_c, min(k_c + int(round(IMPACT_WINDOW_S / ref.dt)), ref.n))
    return impact, max(float(np.max(load_peak[sl] - f_ref[sl])), 0.0)


def _switch_steps(u, moves, switches: tuple[int, int], dt: float) -> tuple[float, float]:
    """The largest command step right after either switch, and in ordinary tracking (the
    moves, away from the switches): ``(switch_du_v, track_du_max_v)``."""
    du = np.abs(np.diff(u, prepend=u[0]))
    win = int(round(SWITCH_WINDOW_S / dt))
    ordinary = moves.copy()
    for k in switches:
        if k > 0:
            ordinary[max(k - win, 0) : k + 5 * win] = False
    switch_du = max((float(du[k : k + win].max()) for k in switches if k > 0), default=0.0)
    return switch_du, float(np.max(du[ordinary]))


def load_cycle(load: np.ndarray) -> tuple[float, float, float]:
    """The mean, amplitude and R ratio (valley / peak) of one cycle's load history
    (NaN R for a cycle that carried no load)."""
    peak, valley = float(np.max(load)), float(np.min(load))
    r = valley / peak if peak != 0.0 else float("nan")
    return 0.5 * (peak + valley), 0.5 * (peak - valley), r


def loop_energy(position_m: np.ndarray, load_n: np.ndarray) -> float:
    """The area of the load-displacement loop (J): the integral of the load over the
    position along the cycle, positive when the loading branch carries more load than
    the unloading one (energy left in the specimen)."""
    return float(np.trapezoid(load_n, position_m))


def cycle_statistics(rec: np.ndarray, ref: CycleReference, m: Measuring) -> dict:
    """The ``record`` statistics of one cycle (every column of that origin)."""
    dt = ref.dt
    y_err_mm = (rec[:, K.y_meas_m] - ref.y_d) * 1e3
    mode = rec[:, K.mode]
    kf0, kf1 = ref.k_forward
    kb0, kb1 = ref.k_backward
    moves = np.zeros(ref.n, dtype=bool)
    moves[kf0 : kf1 + 1] = True
    moves[kb0 : kb1 + 1] = True
    moves &= mode < 0.5
    force_phase = mode > 0.5
    ks = np.flatnonzero(np.diff(mode) != 0) + 1
    k_sw_force = int(ks[0]) if ks.size else -1
    k_sw_pos = int(ks[1]) if ks.size > 1 else -1
    nwin = max(1, int(round(STATIC_WINDOW_S / dt)))
    k_ramp = ramp_start(rec, ref)
    load, load_peak, speed = _load_signals(rec, m)
    f_ref = rec[:, K.f_ref_n]  # what the controller tracked (the profile's F_d, re-timed or not)
    f_err = np.abs(f_ref - rec[:, K.force_est_n])[force_phase]
    l_err = np.abs(f_ref - load)[force_phase]
    # between two samples the contact force can peak higher than at either (impacts)
    l_over = (load_peak - f_ref)[force_phase]
    u = rec[:, K.u_v]
    measured_f = (rec[:, K.load_meas_n] if m.load_cell else rec[:, K.force_est_n])[force_phase]
    impact, peak = _contact(load, load_peak, speed, f_ref, ref)
    load_mean, load_amp, load_r = load_cycle(load)
    switch_du, track_du = _switch_steps(u, moves, (k_sw_force, k_sw_pos), dt)
    nan = float("nan")
    return {
        "pos_mae_mm": float(np.mean(np.abs(y_err_mm[moves]))),
        "pos_max_err_mm": float(np.max(np.abs(y_err_mm[moves]))),
        "static_err_fwd_mm": float(np.mean(y_err_mm[k_ramp - nwin : k_ramp])),
        "static_err_bwd_mm": float(np.mean(y_err_mm[-nwin:])),
        "force_mae_n": float(np.mean(f_err)) if f_err.size else nan,
        "force_max_err_n": float(np.max(f_err)) if f_err.size else nan,
        "load_mae_n": float(np.mean(l_err)) if l_err.size else nan,
        "load_max_err_n": float(max(np.max(l_err), np.max(l_over))) if l_err.size else nan,
        "impact_speed_mm_s": impact,
        "contact_peak_n": peak,
        "force_peak_n": float(np.max(measured_f)) if measured_f.size else nan,
        "force_valley_n": float(np.min(measured_f)) if measured_f.size else nan,
        "pos_peak_mm": float(np.max(rec[:, K.y_meas_m]) * 1e3),
        "pos_valley_mm": float(np.min(rec[:, K.y_meas_m]) * 1e3),
        "load_mean_n": load_mean,
        "load_amplitude_n": load_amp,
        "load_r_ratio": load_r,
        "loop_energy_mj": loop_energy(rec[:, K.y_meas_m], load) * 1e3,
        "stiffness_n_mm": measured_stiffness(rec, ref, m),
        "u_max_v": float(np.max(np.abs(u))),
        "u_sat_frac": float(np.mean(np.abs(u) >= m.u_max * (1 - 1e-9))),
        "u_gov_frac": float(np.mean((rec[:, K.mode] < 0.5) & (np.abs(u) >= m.u_gov * (1 - 1e-9)))),
        "switch_du_v": switch_du,
        "track_du_max_v": track_du,
        "t_switch_force_s": k_sw_force * dt if k_sw_force > 0 else nan,
        "t_switch_position_s": k_sw_pos * dt if k_sw_pos > 0 else nan,
    }
