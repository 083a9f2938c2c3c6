"""Per-cycle statistics: pure functions of the recorded signals (measuring, not judging).

Definitions are in :mod:`fatigue_bench.campaign.columns`; this module computes
them from one cycle's record and references.
"""

from __future__ import annotations

import numpy as np

from ..references.cycle import CycleReference
from .kernel import REC_FC, REC_FCPK, REC_FEST, REC_LOAD, REC_MODE, REC_U, REC_V, REC_YM

STATIC_WINDOW_S = 0.1
IMPACT_WINDOW_S = 0.2
SWITCH_WINDOW_S = 0.02
MIN_STIFFNESS_R2 = 0.9


def measured_stiffness(
    rec: np.ndarray, ref: CycleReference, plateau_n: float, resolution_m: float, load_cell: bool
) -> float:
    """Slope (N/mm) of the measured force against the measured position over the ramp-up,
    20-80 % of the plateau.

    NaN when the encoder cannot see the deflection: when it spans fewer than 5 encoder
    steps, or when the position explains less than 90 % of the force's variance (a rigid
    wall: what moves is noise, stick-slip and the impact's bounce, not a deflection)."""
    k0 = ref.k_switch_force + ref.k_ramp_offset
    sl = slice(k0, ref.k_force_end + 1)
    f_d = ref.f_d[sl] - ref.base_n
    top = np.flatnonzero(f_d >= plateau_n)
    rising = np.arange(f_d.size) < (top[0] if top.size else f_d.size)  # the ramp-up only
    k = k0 + np.flatnonzero(rising & (f_d >= 0.2 * plateau_n) & (f_d <= 0.8 * plateau_n))
    if k.size < 10:
        return float("nan")
    y = rec[k, REC_YM]
    force = rec[k, REC_LOAD] if load_cell else rec[k, REC_FEST]
    if np.ptp(y) < 5 * max(resolution_m, 1e-9):
        return float("nan")
    r = np.corrcoef(y, force)[0, 1]
    if not r**2 >= MIN_STIFFNESS_R2:
        return float("nan")
    slope = np.polyfit(y, force, 1)[0]
    return float(slope * 1e-3)


def cycle_statistics(
    cycle: int,
    rec: np.ndarray,
    ref: CycleReference,
    u_max: float,
    plateau_n: float = 250.0,
    resolution_m: float = 1e-5,
    load_cell: bool = True,
) -> dict:
    dt = ref.dt
    y_err_mm = (rec[:, REC_YM] - ref.y_d) * 1e3
    mode = rec[:, REC_MODE]
    pos = mode < 0.5
    kf0, kf1 = ref.k_forward
    kb0, kb1 = ref.k_backward
    moves = np.zeros(ref.n, dtype=bool)
    moves[kf0 : kf1 + 1] = True
    moves[kb0 : kb1 + 1] = True
    moves &= pos
    force_phase = mode > 0.5
    ks = np.flatnonzero(np.diff(mode) != 0) + 1
    k_sw_force = int(ks[0]) if ks.size else -1
    k_sw_pos = int(ks[1]) if ks.size > 1 else -1
    nwin = max(1, int(round(STATIC_WINDOW_S / dt)))
    k_ramp = ref.k_switch_force + ref.k_ramp_offset
    f_err = np.abs(ref.f_d - rec[:, REC_FEST])[force_phase]
    l_err = np.abs(ref.f_d - rec[:, REC_FC])[force_phase]
    # between two samples the contact force can peak higher than at either (impacts)
    l_over = (rec[:, REC_FCPK] - ref.f_d)[force_phase]
    u = rec[:, REC_U]
    measured_f = rec[:, REC_LOAD] if load_cell else rec[:, REC_FEST]
    du = np.abs(np.diff(u, prepend=u[0]))
    contact = rec[:, REC_FC] > 0.0
    if contact.any():
        k_c = int(np.argmax(contact))
        impact = abs(rec[max(k_c - 1, 0), REC_V]) * 1e3
        sl = slice(k_c, min(k_c + int(round(IMPACT_WINDOW_S / dt)), ref.n))
        peak = float(np.max(rec[sl, REC_FCPK] - ref.f_d[sl]))
    else:
        impact, peak = 0.0, 0.0
    win = int(round(SWITCH_WINDOW_S / dt))
    ordinary = moves.copy()
    for k in (k_sw_force, k_sw_pos):
        if k > 0:
            ordinary[max(k - win, 0) : k + 5 * win] = False
    switch_du = max(
        (float(du[k : k + win].max()) for k in (k_sw_force, k_sw_pos) if k > 0), default=0.0
    )
    return {
        "cycle": cycle,
        "pos_mae_mm": float(np.mean(np.abs(y_err_mm[moves]))),
        "pos_max_err_mm": float(np.max(np.abs(y_err_mm[moves]))),
        "static_err_fwd_mm": float(np.mean(y_err_mm[k_ramp - nwin : k_ramp])),
        "static_err_bwd_mm": float(np.mean(y_err_mm[-nwin:])),
        "force_mae_n": float(np.mean(f_err)) if f_err.size else float("nan"),
        "force_max_err_n": float(np.max(f_err)) if f_err.size else float("nan"),
        "load_mae_n": float(np.mean(l_err)) if l_err.size else float("nan"),
        "load_max_err_n": float(max(np.max(l_err), np.max(l_over))) if l_err.size else float("nan"),
        "impact_speed_mm_s": impact,
        "contact_peak_n": max(peak, 0.0),
        "force_peak_n": float(np.max(measured_f[force_phase]))
        if force_phase.any()
        else float("nan"),
        "force_valley_n": float(np.min(measured_f[force_phase]))
        if force_phase.any()
        else float("nan"),
        "pos_peak_mm": float(np.max(rec[:, REC_YM]) * 1e3),
        "pos_valley_mm": float(np.min(rec[:, REC_YM]) * 1e3),
        "stiffness_n_mm": measured_stiffness(rec, ref, plateau_n, resolution_m, load_cell),
        "stiffness_ratio": float("nan"),  # against the reference cycle: set by the runner
        "damage": 0.0,  # the simulated specimen's: set by the engine
        # timing of a real-time link: set by the link's host side
        "jitter_p50_us": float("nan"),
        "jitter_p99_us": float("nan"),
        "jitter_max_us": float("nan"),
        "lost_frames": float("nan"),
        "late_commands": float("nan"),
        "u_max_v": float(np.max(np.abs(u))),
        "u_sat_frac": float(np.mean(np.abs(u) >= u_max * (1 - 1e-9))),
        "switch_du_v": switch_du,
        "track_du_max_v": float(np.max(du[ordinary])),
        "t_switch_force_s": k_sw_force * dt if k_sw_force > 0 else float("nan"),
        "t_switch_position_s": k_sw_pos * dt if k_sw_pos > 0 else float("nan"),
    }
