"""The reference at the position -> force switch, and what it costs the force error.

Plain numpy: ``validate`` and ``run`` use it to warn before anything runs.
"""

from __future__ import annotations

import numpy as np

from ..plant.params import BenchParams
from ..profile.schema import Limit
from .config import CycleConfig
from .cycle import build_cycle


def switch_report(cfg: CycleConfig, bp: BenchParams) -> dict:
    """The reference at the position -> force switch: the pneumatic force that following it
    takes there (M a_d + dry and viscous friction, from the bench card, which the control law
    does not use) is the force error at the switching instant, since F_d is the baseline
    there; and the threshold where that force crosses zero on the forward move."""
    ref = build_cycle(cfg, bp)
    k0, k1 = ref.k_forward
    y, v, a = ref.y_d[k0 : k1 + 1], ref.v_d[k0 : k1 + 1], ref.a_d[k0 : k1 + 1]
    need = bp.mass_kg * a + bp.coulomb_n * np.sign(v) + bp.viscous_n_s_m * v
    k = ref.k_switch_force - k0
    rep = {"strategy": cfg.switch.strategy}
    rep["threshold_m"] = cfg.switch.threshold_m
    rep["t_switch_s"] = ref.k_switch_force * ref.dt
    rep["gap_to_structure_m"] = bp.structure_position_m - float(ref.y_d[ref.k_switch_force])
    if 0 <= k < y.size:
        rep.update(v_d_m_s=float(v[k]), a_d_m_s2=float(a[k]), force_to_follow_n=float(need[k]))
    # the last crossing from pulling back (deceleration beats friction) to pushing on
    cross = np.flatnonzero((need[:-1] < 0) & (need[1:] >= 0) & (v[1:] > 0))
    rep["force_neutral_threshold_m"] = float(y[cross[-1] + 1]) if cross.size else float("nan")
    return rep


def switch_warning(
    cfg: CycleConfig, bp: BenchParams, pressure_noise_pa: float, lim: Limit | None
) -> str:
    """What ``validate`` says when the switch alone will likely break the profile's limit on
    the largest force error: the force that following the reference takes at the switch
    (or, for the contact strategy, the sliding friction the creep pushes against) plus three
    sigma of the pressure-estimated force's noise. '' when it fits."""
    if lim is None or lim.max is None:
        return ""
    sigma = pressure_noise_pa * float(np.hypot(bp.area_p_m2, bp.area_n_m2))
    limit = f"force_max_err_n <= {lim.max:g} N"
    if cfg.switch.strategy == "contact":
        if bp.coulomb_n + 3 * sigma <= lim.max:
            return ""
        return (
            f"the contact strategy switches while the creep pushes against sliding friction "
            f"(F_c = {bp.coulomb_n:g} N) with F_d at the baseline, against {limit}: "
            "expect every cycle to break it"
        )
    sw = switch_report(cfg, bp)
    follow = sw.get("force_to_follow_n", 0.0)
    if abs(follow) + 3 * sigma <= lim.max:
        return ""
    return (
        f"at the threshold ({sw['threshold_m'] * 1e3:.2f} mm) following the reference takes "
        f"{follow:+.1f} N of pneumatic force at the switch, with F_d at the "
        f"baseline; with the pressure sensors' noise (sigma {sigma:.1f} N) many cycles will "
        f"break {limit}. That force crosses zero at y_d = "
        f"{sw['force_neutral_threshold_m'] * 1e3:.2f} mm (fatigue-bench design)"
    )
