"""Pack a design and a cycle reference into the flat arrays the compiled step reads."""

from __future__ import annotations

import math

import numpy as np

from ..plant.params import BenchParams
from ..profile.schema import Profile
from ..references.cycle import CycleReference
from .design import ControllerDesign
from .step import (
    C_2ZW,
    C_AD,
    C_B,
    C_BD,
    C_DECAY,
    C_FDET,
    C_FEQ7,
    C_FPN0,
    C_FSNOM,
    C_FV,
    C_KA,
    C_KPF,
    C_KV,
    C_KY,
    C_L,
    C_LOADCELL,
    C_M,
    C_NAPP,
    C_SN,
    C_SP,
    C_STRATEGY,
    C_T,
    C_TAUB,
    C_TRA,
    C_TRK,
    C_UMAX,
    C_VAPP,
    C_W2,
    N_C,
    N_REF,
    R_AD,
    R_FD,
    R_JD,
    R_KN,
    R_KP,
    R_PND,
    R_PPD,
    R_UD,
    R_VD,
    R_WANT,
    R_YD,
    STRATEGY_CONTACT,
    STRATEGY_DESIRED_POSITION,
)


def controller_constants(profile: Profile, bp: BenchParams, d: ControllerDesign) -> np.ndarray:
    """``c : ndarray, shape (N_C,)`` for :func:`~fatigue_bench.control.step.controller_step`."""
    c = np.zeros(N_C)
    m = d.position.model
    c[C_T] = profile.control.sample_period_s
    c[C_W2] = m.omega_ol_rad_s**2
    c[C_2ZW] = 2 * m.zeta_ol * m.omega_ol_rad_s
    c[C_B] = m.b_m_s3_v
    c[C_KY], c[C_KV], c[C_KA] = d.position.k_y, d.position.k_v, d.position.k_a
    c[C_M], c[C_FV] = bp.mass_kg, bp.viscous_n_s_m
    c[C_SP], c[C_SN] = bp.area_p_m2, bp.area_n_m2
    c[C_FPN0] = (bp.area_p_m2 - bp.area_n_m2) * bp.atmospheric_pressure_pa
    c[C_FEQ7] = (bp.area_p_m2 - bp.area_n_m2 - bp.stop_area_m2) * bp.atmospheric_pressure_pa
    c[C_UMAX] = bp.u_max_v
    c[C_TAUB] = profile.control.bumpless_s
    c[C_DECAY] = math.exp(-profile.control.sample_period_s / profile.control.bumpless_s)
    sw = profile.references.switch
    c[C_STRATEGY] = STRATEGY_CONTACT if sw.strategy == "contact" else STRATEGY_DESIRED_POSITION
    c[C_VAPP] = sw.approach_speed_m_s
    c[C_FDET] = sw.contact_detect_n
    c[C_NAPP] = round(profile.references.force.wait_s / profile.control.sample_period_s)
    c[C_LOADCELL] = 1.0 if profile.bench.sensors.load_cell else 0.0
    c[C_FSNOM] = bp.static_n
    c[C_AD : C_AD + 16] = d.observer.a_d.ravel()
    c[C_BD : C_BD + 4] = d.observer.b_d
    c[C_L : C_L + 4] = d.observer.l
    c[C_KPF] = d.observer.pressure_gain
    c[C_TRA : C_TRA + 9] = d.transfer.a_d.ravel()
    c[C_TRK : C_TRK + 3] = d.transfer.gains
    return c


def reference_rows(ref: CycleReference, d: ControllerDesign) -> np.ndarray:
    """``refs : ndarray, shape (n, N_REF)``: one row of references and gains a sample."""
    rows = np.zeros((ref.n, N_REF))
    rows[:, R_YD], rows[:, R_VD], rows[:, R_AD], rows[:, R_JD] = ref.y_d, ref.v_d, ref.a_d, ref.j_d
    rows[:, R_FD] = ref.f_d
    # outside the force phase the force reference holds its last values (never used there)
    rows[:, R_PPD] = np.nan_to_num(ref.p_pd, nan=ref.p_pd[ref.k_switch_force])
    rows[:, R_PND] = np.nan_to_num(ref.p_nd, nan=ref.p_nd[ref.k_switch_force])
    rows[:, R_UD] = np.nan_to_num(ref.u_d, nan=ref.u_d[ref.k_switch_force])
    rows[:, R_KP], rows[:, R_KN] = d.force.at(ref.f_d)
    rows[:, R_WANT] = ref.want_force.astype(float)
    return np.ascontiguousarray(rows)
