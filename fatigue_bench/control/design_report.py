"""The numbers ``fatigue-bench design`` prints, as one plain dictionary (also its JSON)."""

from __future__ import annotations

import numpy as np

from ..plant.linear import force_point, position_model
from ..plant.params import BenchParams
from ..plant.sensors import SensorParams
from ..references.feasibility import cycle_feasibility
from ..references.switching import switch_report
from .config import ControlConfig
from .design import design_controller
from .load_design import load_gains, load_loop_poles


def load_loop_report(cfg: ControlConfig, bp: BenchParams) -> dict:
    """How the force loop closes (on the pressures, or the load cell around them) and how
    the load phase relates to the contact, with the load loop's poles on the linear model."""
    f, sw = cfg.law.force, cfg.cycle.switch
    rep = {
        "feedback": f.feedback,
        "strategy": sw.strategy,
        "load_phase": (
            "starts at the sensed contact, from the load sensed then"
            if sw.strategy == "soft-landing"
            else "on the cycle's fixed timeline (wait, ramps, hold after the switch)"
        ),
    }
    if f.feedback == "load-cell":
        g = load_gains(cfg, bp)
        poles = load_loop_poles(cfg, bp)
        rep.update(
            k_i_per_s=g.k_i,
            k_p=g.k_p,
            damping_n_s_m=g.damping_n_s_m,
            poles_rad_s=[[float(p.real), float(p.imag)] for p in poles],
            min_damping_ratio=float((-poles.real / abs(poles)).min()),
        )
    return rep


def design_report(cfg: ControlConfig, bp: BenchParams, sensors: SensorParams) -> dict:
    """The design on the bench card ``bp`` (what ``fatigue-bench design`` prints)."""
    y0 = cfg.law.position.design_position_m
    model = position_model(bp, y0, 0.0)
    plateau = cfg.cycle.force.plateau_n
    base = bp.stop_area_m2 * bp.atmospheric_pressure_pa
    points = [force_point(bp, f).__dict__ for f in base + np.linspace(0.0, plateau, 5)]
    rep = {"design_position_m": y0}
    rep.update(model.to_dict())
    rep["force_points"] = points
    d = design_controller(cfg, bp)
    pg, fg, ob = d.position, d.force, d.observer
    gains = {
        "K_v1 = -omega_ol^2/b (Eq. 13)": (-(model.omega_ol_rad_s**2) / model.b_m_s3_v, "V s/m"),
        "K_a1 = -2 zeta_ol omega_ol/b (the paper prints +)": (
            -2 * model.zeta_ol * model.omega_ol_rad_s / model.b_m_s3_v,
            "V s^2/m",
        ),
        "K_y2 (Eq. 15)": (pg.k_y, "1/s^3"),
        "K_v2": (pg.k_v, "1/s^2"),
        "K_a2": (pg.k_a, "1/s"),
        "K_P at F_d = base (Eq. 16)": (float(fg.k_p[0]), "V/Pa"),
        "K_P at the plateau": (float(fg.k_p[-1]), "V/Pa"),
        "K_N at F_d = base": (float(fg.k_n[0]), "V/Pa"),
        "K_N at the plateau": (float(fg.k_n[-1]), "V/Pa"),
        "observer gain L_y": (float(ob.l[0]), "-"),
        "observer gain L_v": (float(ob.l[1]), "1/s"),
        "observer gain L_d": (float(ob.l[2]), "N/m"),
        "pressure filter gain": (ob.pressure_gain, "-"),
        "pressure filter gain, approaching": (ob.approach_pressure_gain, "-"),
    }
    rep["gains"] = gains
    rep["position_poles_rad_s"] = [complex(p).real for p in pg.poles]
    rep["force_gain_table"] = {
        "force_n": fg.force_n.tolist(),
        "k_p_v_pa": fg.k_p.tolist(),
        "k_n_v_pa": fg.k_n.tolist(),
    }
    rep["switch"] = switch_report(cfg.cycle, bp)
    rep["load_loop"] = load_loop_report(cfg, bp)
    rep["feasibility"] = cycle_feasibility(cfg.cycle, bp).to_dict()
    rep["bench"] = bp.to_dict()
    rep["sensors"] = sensors.__dict__
    return rep
