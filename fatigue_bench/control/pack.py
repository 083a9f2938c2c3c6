"""Pack a design and a cycle reference into the flat arrays the compiled step reads."""

from __future__ import annotations

import math

import numpy as np

from ..plant.params import BenchParams
from ..profile.schema import Profile
from ..references.cycle import CycleReference
from .design import ControllerDesign
from .force_reference import ForceStateReference
from .layout import CONST, REF, C, R
from .strategy_table import strategy_code


def controller_constants(profile: Profile, bp: BenchParams, d: ControllerDesign) -> np.ndarray:
    """``c : ndarray, shape (CONST.size,)`` for :func:`~fatigue_bench.control.step.controller_step`.

    Raises ValueError for a switching strategy the controller does not know."""
    c = np.zeros(CONST.size)
    m = d.position.model
    dt = profile.control.sample_period_s
    c[C.dt] = dt
    c[C.w2] = m.omega_ol_rad_s**2
    c[C.two_zw] = 2 * m.zeta_ol * m.omega_ol_rad_s
    c[C.b] = m.b_m_s3_v
    c[C.k_y], c[C.k_v], c[C.k_a] = d.position.k_y, d.position.k_v, d.position.k_a
    c[C.mass], c[C.f_v] = bp.mass_kg, bp.viscous_n_s_m
    c[C.s_p], c[C.s_n] = bp.area_p_m2, bp.area_n_m2
    c[C.f_pn0] = bp.pneumatic_offset_n
    c[C.f_eq7] = bp.eq7_offset_n
    c[C.u_max] = bp.u_max_v
    c[C.decay] = math.exp(-dt / profile.control.bumpless_s)
    sw = profile.references.switch
    c[C.strategy] = strategy_code(sw.strategy)
    c[C.v_app] = sw.approach_speed_m_s
    c[C.f_detect] = sw.contact_detect_n
    c[C.n_app] = round(profile.references.force.wait_s / dt)
    c[C.load_cell] = 1.0 if profile.bench.sensors.load_cell else 0.0
    c[C.fs_nominal] = bp.static_n
    c[CONST.slice("obs_a")] = d.observer.a_d.ravel()
    c[CONST.slice("obs_b")] = d.observer.b_d
    c[CONST.slice("obs_l")] = d.observer.l
    c[C.k_pf] = d.observer.pressure_gain
    c[CONST.slice("tr_a")] = d.transfer.a_d.ravel()
    c[CONST.slice("tr_k")] = d.transfer.gains
    return c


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
    return np.ascontiguousarray(rows)
