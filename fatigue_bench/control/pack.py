"""Pack a design and a cycle reference into the flat arrays the compiled step reads."""

from __future__ import annotations

import math

import numpy as np

from ..plant.model import pneumatic_offset
from ..plant.params import BenchParams
from ..references.cycle import CycleReference, load_phase_samples
from ..references.waveform import WAVES
from .config import ControlConfig
from .design import ControllerDesign
from .force_reference import ForceStateReference
from .layout import CONST, LAW_LOAD_CELL, LAW_PRESSURES, REF, C, R
from .load_design import FRICTION_LEAD_S, HANDOVER_S, force_table, load_gains
from .strategy_table import strategy_code

#: in position (``control.position.in_position_m``) the net pneumatic push decays to zero
#: in this time (s): fast beside the chambers' drift at rest, slow beside the transducers'
#: noise on the push (1.6 N at 1 kPa each)
HOLD_S = 0.1
#: a soft landing's carriage is at rest when its velocity estimate, low-passed over this
#: time (s), is under half the creep's speed
STILL_S = 0.02
#: the position law's governor (``control.position.governor``) keeps the command within
#: this share of the valve's range
GOVERN_SHARE = 0.98


def controller_constants(cfg: ControlConfig, bp: BenchParams, d: ControllerDesign) -> np.ndarray:
    """``c : ndarray, shape (CONST.size,)`` for :func:`~fatigue_bench.control.step.controller_step`.

    Raises ValueError for a switching strategy the controller does not know."""
    c = np.zeros(CONST.size)
    m = d.position.model
    dt = cfg.law.sample_period_s
    c[C.dt] = dt
    c[C.w2] = m.omega_ol_rad_s**2
    c[C.two_zw] = 2 * m.zeta_ol * m.omega_ol_rad_s
    c[C.b] = m.b_m_s3_v
    c[C.k_y], c[C.k_v], c[C.k_a] = d.position.k_y, d.position.k_v, d.position.k_a
    c[C.mass], c[C.f_v] = bp.mass_kg, bp.viscous_n_s_m
    c[C.s_p], c[C.s_n] = bp.area_p_m2, bp.area_n_m2
    c[C.f_pn0] = pneumatic_offset.py_func(bp.to_array())
    c[C.f_eq7] = bp.eq7_offset_n
    c[C.u_max] = bp.u_max_v
    c[C.decay] = math.exp(-dt / cfg.law.bumpless_s)
    c[C.in_pos] = cfg.law.position.in_position_m
    # a jerk is a force rate over the mass
    c[C.k_hold] = 1.0 / (HOLD_S * bp.mass_kg)
    sw = cfg.cycle.switch
    c[C.strategy] = strategy_code(sw.strategy)
    c[C.v_app] = sw.approach_speed_m_s
    c[C.k_still] = dt / STILL_S
    c[C.f_detect] = sw.contact_detect_n
    c[C.app_lead] = sw.approach_lead_m
    c[C.n_app] = round(cfg.cycle.force.wait_s / dt)
    c[C.load_cell] = 1.0 if cfg.load_cell else 0.0
    c[C.fs_nominal] = bp.static_n
    c[CONST.slice("obs_a")] = d.observer.a_d.ravel()
    c[CONST.slice("obs_b")] = d.observer.b_d
    c[CONST.slice("obs_l")] = d.observer.l
    c[C.k_pf] = d.observer.pressure_gain
    c[C.k_pf_app] = d.observer.approach_pressure_gain
    c[CONST.slice("tr_a")] = d.transfer.a_d.ravel()
    c[CONST.slice("tr_k")] = d.transfer.gains
    c[CONST.slice("tr_b")] = d.transfer.b_d
    c[C.u_gov] = GOVERN_SHARE * bp.u_max_v if cfg.law.position.governor else 0.0
    _load_constants(c, cfg, bp)
    return c


#: the compensation's low-pass of the load: its time constant is this share of a load cycle
COMP_FILTER = 200.0


def _load_constants(c: np.ndarray, cfg: ControlConfig, bp: BenchParams) -> None:
    """The load loop's gains and tables, and the load phase's timing."""
    f = cfg.law.force
    c[C.law] = LAW_LOAD_CELL if f.feedback == "load-cell" else LAW_PRESSURES
    g = load_gains(cfg, bp)
    c[C.l_ki], c[C.l_kp], c[C.l_imax] = g.k_i, g.k_p, g.i_max_n
    c[C.l_fc], c[C.l_fs], c[C.l_vs] = bp.coulomb_n, bp.static_n, bp.stribeck_velocity_m_s
    c[C.l_ks], c[C.l_damp], c[C.l_fdot0] = bp.structure_stiffness_n_m, g.damping_n_s_m, g.fdot0_n_s
    c[C.l_decay] = math.exp(-cfg.law.sample_period_s / HANDOVER_S)
    c[C.l_lead] = round(FRICTION_LEAD_S / cfg.law.sample_period_s)
    t = force_table(cfg, bp)
    c[C.ft_f0], c[C.ft_df] = t.f0, t.df
    c[CONST.slice("ft_u")], c[CONST.slice("ft_kf")] = t.u_v, t.k_f
    c[CONST.slice("ft_inv_bf")] = t.inv_b_f
    frc, dt = cfg.cycle.force, cfg.law.sample_period_s
    c[C.pf_base] = bp.stop_area_m2 * bp.atmospheric_pressure_pa
    c[C.pf_plateau] = frc.plateau_n
    c[C.pf_up], c[C.pf_hold], c[C.pf_down], period = load_phase_samples(frc, dt)
    w = frc.waveform
    if w is not None:
        # in contact, the load cycles of every segment run on in one load phase
        segments = max(cfg.cycle.in_contact_cycles, 1)
        c[C.pf_wave], c[C.pf_cycles] = WAVES[w.shape], w.total_cycles() * segments
        c[C.pf_period] = period
        c[C.pf_edge] = (w.edge_s or 0.0) * w.frequency_hz
        comp = w.compensation
        c[C.pf_gain] = comp.gain if comp.enabled else 0.0
        if w.history is not None:  # one block at the plateau; the points per approach
            levels = [(1, frc.plateau_n, 0.0)]
            c[C.pf_points] = w.history.per_approach
            history_segment(c, w.history, 0)
        else:
            levels = w.levels(frc.plateau_n)
        c[C.pf_blocks], c[C.pf_round] = len(levels), sum(n for n, _, _ in levels)
        for b, (n, peak, valley) in enumerate(levels):
            c[C.pb_cycles + b], c[C.pb_peak + b], c[C.pb_valley + b] = n, peak, valley
            c[C.pb_limit + b] = comp.limit_pct / 100.0 * (peak - valley)
        if w.history is not None:  # a share of each swing
            c[C.pb_limit] = comp.limit_pct / 100.0
        # the load's noise off its extremes: a low-pass of a 200th of a load cycle, which
        # takes 0.05 % off the load's amplitude
        tau = 1.0 / (COMP_FILTER * w.frequency_hz)
        c[C.pf_alpha] = dt / (tau + dt)


def history_segment(c: np.ndarray, history, approach: int) -> None:
    """The turning points approach ``approach`` (0, 1, ...) of ``history`` runs, into the
    constants (``pv_level``)."""
    seg = history.segment(approach)
    c[C.pv_level : C.pv_level + len(seg)] = seg


def reference_rows(
    ref: CycleReference, fsr: ForceStateReference, d: ControllerDesign
) -> np.ndarray:
    """``refs : ndarray, shape (n, REF.size)``: one row of references and gains a sample."""
    rows = np.zeros((ref.n, REF.size))
    rows[:, R.y_d], rows[:, R.v_d], rows[:, R.a_d], rows[:, R.j_d] = (
        ref.y_d,
        ref.v_d,
        ref.a_d,
        ref.j_d,
    )
    rows[:, R.f_d] = ref.f_d
    # outside the force phase the force reference holds its last values (never used there)
    k = ref.k_switch_force
    rows[:, R.p_pd] = np.nan_to_num(fsr.p_pd, nan=fsr.p_pd[k])
    rows[:, R.p_nd] = np.nan_to_num(fsr.p_nd, nan=fsr.p_nd[k])
    rows[:, R.u_d] = np.nan_to_num(fsr.u_d, nan=fsr.u_d[k])
    rows[:, R.k_p], rows[:, R.k_n] = d.force.at(ref.f_d)
    rows[:, R.want_force] = ref.want_force.astype(float)
    rows[:, R.fdot_d] = np.gradient(ref.f_d, ref.dt)
    lead = round(FRICTION_LEAD_S / ref.dt)
    rows[:, R.fdot_lead] = np.concatenate([rows[lead:, R.fdot_d], np.zeros(lead)])
    return np.ascontiguousarray(rows)
