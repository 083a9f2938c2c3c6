"""The load loop's design, on the linear model (docs/load-control.md).

* The inner force loop along the force: at each force of a table, the command that holds
  it at rest (Eq. 6 at equilibrium), the force's input gain ``b_F`` and the gain ``K_F``
  that puts the Eq. 7 force-error pole at the force bandwidth (Eq. 11-12).
* The outer loop: ``K_i`` puts the load loop's slow pole at ``control.force.load_bandwidth_hz``
  on the model of the inner loop (first order at ``lambda``) and the carriage on the
  structure (mass, damping, stiffness); :func:`load_loop_poles` gives every closed-loop
  pole of that model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..plant.linear import force_point
from ..plant.params import BenchParams
from .config import ControlConfig
from .layout import FORCE_TABLE

#: time constant of the handover at a turn of the load reference (s)
HANDOVER_S = 0.015
#: how far ahead the friction compensation looks at the load reference (s): the friction
#: turns about this much before the reference does, since it takes the inner loop that long
FRICTION_LEAD_S = 0.015


@dataclass(frozen=True)
class ForceTable:
    f0: float  # N
    df: float  # N
    u_v: np.ndarray  # command holding each force at rest
    k_f: np.ndarray  # V/N
    inv_b_f: np.ndarray  # V s/N


def force_table(cfg: ControlConfig, bp: BenchParams) -> ForceTable:
    """The inner loop along the force, from below the baseline (a ramp down with friction
    compensated asks for less than it) to beyond the plateau (a ramp up asks for more)."""
    lam = 2 * math.pi * cfg.law.force.bandwidth_hz
    base = bp.stop_area_m2 * bp.atmospheric_pressure_pa
    margin = 2.0 * bp.static_n + 20.0
    top = base + cfg.cycle.force.plateau_n
    forces = np.linspace(base - margin, top + margin, FORCE_TABLE)
    u, kf, inv_bf = (np.empty(FORCE_TABLE) for _ in range(3))
    for i, f in enumerate(forces):
        y = bp.structure_position_m + max(f - base, 0.0) / bp.structure_stiffness_n_m
        pt = force_point(bp, float(f), y)
        b_f = bp.area_p_m2 * pt.b_p_pa_s_v + bp.area_n_m2 * pt.b_n_pa_s_v  # N/s/V
        tau = math.sqrt(pt.tau_p_s * pt.tau_n_s)
        u[i], kf[i], inv_bf[i] = pt.u_v, (lam - 1.0 / tau) / b_f, 1.0 / b_f
    return ForceTable(float(forces[0]), float(forces[1] - forces[0]), u, kf, inv_bf)


@dataclass(frozen=True)
class LoadGains:
    k_i: float  # 1/s
    k_p: float  # -
    i_max_n: float
    fdot0_n_s: float
    damping_n_s_m: float


def load_gains(cfg: ControlConfig, bp: BenchParams) -> LoadGains:
    """``K_i`` that puts the load loop's slow pole at the load bandwidth, a proportional
    part that damps the carriage on the structure, the integral bounded by twice the
    static friction.

    Below the inner loop and the structure's mode the load follows
    ``F_load = F_cmd - F_fr``, so with ``F_cmd = F_d + K_p e + I`` the error obeys
    ``(1 + K_p) e = F_fr - I`` and ``dI/dt = K_i e`` decays at ``K_i / (1 + K_p)``: the
    slow pole is at ``2 pi f`` with ``K_i = 2 pi f (1 + K_p)``. That pole is the one that
    wears away what the friction's feed-forward misses (a carriage stuck short of the
    plateau, or pressing on after the ramp down)."""
    f = cfg.law.force
    return LoadGains(
        k_i=2 * math.pi * f.load_bandwidth_hz * (1.0 + f.load_proportional),
        k_p=f.load_proportional,
        i_max_n=2.0 * bp.static_n + 0.1 * cfg.cycle.force.plateau_n,
        fdot0_n_s=0.05 * cfg.cycle.force.plateau_n / cfg.cycle.force.ramp_up_s,
        damping_n_s_m=f.load_damping_n_s_m,
    )


def load_loop_model(cfg: ControlConfig, bp: BenchParams) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the linear load loop, state ``[F_eq7, y - y_s, v, I]``, input ``F_d``:
    the inner loop first order at ``lambda``, the carriage on the structure (mass, viscous
    friction, the structure's stiffness and damping), the outer PI on the load
    ``F_load = k_s (y - y_s) + c_s v``."""
    lam = 2 * math.pi * cfg.law.force.bandwidth_hz
    g = load_gains(cfg, bp)
    m, fv = bp.mass_kg, bp.viscous_n_s_m
    ks, cs = bp.structure_stiffness_n_m, bp.structure_damping_n_s_m
    # F_cmd = F_d + k_p (F_d - F_load) + I, F_load = ks x + cs v
    d = g.damping_n_s_m
    # F_cmd = F_d + k_p (F_d - F_load) - D v + I
    a = np.array(
        [
            [-lam, -lam * g.k_p * ks, -lam * (g.k_p * cs + d), lam],
            [0.0, 0.0, 1.0, 0.0],
            [1.0 / m, -ks / m, -(fv + cs) / m, 0.0],
            [0.0, -g.k_i * ks, -g.k_i * cs, 0.0],
        ]
    )
    b = np.array([lam * (1 + g.k_p), 0.0, 0.0, g.k_i])
    return a, b


def load_loop_poles(cfg: ControlConfig, bp: BenchParams) -> np.ndarray:
    """Every closed-loop pole of the linear load loop (rad/s)."""
    a, _ = load_loop_model(cfg, bp)
    return np.linalg.eigvals(a)
