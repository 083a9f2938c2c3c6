"""Gain design from the nominal linear models only (the controller never sees the plant).

* Position (paper Eq. 13-15, signs as ``docs/bench.md`` section 4): the first loop
  cancels the open-loop dynamics of the third-order model at the design
  position; the second loop places the error dynamics on a chosen polynomial.
* Force (Eq. 16): ``u = u_d - K_P (p_P - p_Pd) - K_N (p_N - p_Nd)`` with
  ``K_P = K_F S_P`` and ``K_N = -K_F S_N``, i.e. feedback on the force error
  ``S_P dp_P - S_N dp_N``; ``K_F`` puts the force-error pole of Eq. 11 at the
  chosen bandwidth at each operating point along the force reference, and the
  gains are interpolated in the desired force.
* Observer: position, velocity and an unknown force (dry friction, contact)
  from the encoder and the pressure-estimated pneumatic force, as a discrete
  current estimator with a triple pole at the chosen bandwidth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ..plant.linear import PositionModel, force_point, position_model
from ..plant.params import BenchParams
from .config import ControlConfig


@dataclass(frozen=True)
class PositionGains:
    model: PositionModel
    k_y: float  # 1/s^3
    k_v: float  # 1/s^2
    k_a: float  # 1/s

    @property
    def poles(self) -> np.ndarray:
        """Designed poles of the tracking error dynamics (rad/s)."""
        return np.roots([1.0, self.k_a, self.k_v, self.k_y])


def position_gains(cfg: ControlConfig, bp: BenchParams) -> PositionGains:
    c = cfg.law.position
    w = 2 * math.pi * c.bandwidth_hz
    if c.polynomial == "triple":  # (s + w)^3
        coeffs = (3 * w, 3 * w**2, w**3)
    else:  # third-order Butterworth: (s + w)(s^2 + w s + w^2)
        coeffs = (2 * w, 2 * w**2, w**3)
    model = position_model(bp, c.design_position_m, 0.0)
    return PositionGains(model, k_y=coeffs[2], k_v=coeffs[1], k_a=coeffs[0])


@dataclass(frozen=True)
class ForceGains:
    """``K_P``, ``K_N`` (V/Pa) tabulated against the desired force (N)."""

    force_n: np.ndarray
    k_p: np.ndarray
    k_n: np.ndarray
    k_f: np.ndarray  # V/N

    def at(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.interp(f, self.force_n, self.k_p), np.interp(f, self.force_n, self.k_n)


def force_gains(cfg: ControlConfig, bp: BenchParams, points: int = 21) -> ForceGains:
    lam = 2 * math.pi * cfg.law.force.bandwidth_hz
    base = bp.stop_area_m2 * bp.atmospheric_pressure_pa
    forces = base + np.linspace(0.0, cfg.cycle.force.plateau_n, points)
    kf = np.empty(points)
    for i, f in enumerate(forces):
        pt = force_point(bp, float(f))
        b_f = bp.area_p_m2 * pt.b_p_pa_s_v + bp.area_n_m2 * pt.b_n_pa_s_v  # N/s/V
        tau = math.sqrt(pt.tau_p_s * pt.tau_n_s)
        kf[i] = (lam - 1.0 / tau) / b_f
    return ForceGains(forces, kf * bp.area_p_m2, -kf * bp.area_n_m2, kf)


@dataclass(frozen=True)
class ObserverDesign:
    a_d: np.ndarray  # (4, 4)
    b_d: np.ndarray  # (4,) input: pneumatic force (N)
    l: np.ndarray  # (4,)
    poles_z: np.ndarray
    pressure_gain: float  # correction gain of the model-based pressure filter
    approach_pressure_gain: float  # the same while the carriage creeps on to the structure


def _acker(a: np.ndarray, b: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """Ackermann's formula: ``k`` with ``eig(a - b k) = poles`` (single input)."""
    n = a.shape[0]
    ctrb = np.column_stack([np.linalg.matrix_power(a, i) @ b for i in range(n)])
    coeffs = np.real(np.poly(poles))
    phi = sum(c * np.linalg.matrix_power(a, n - i) for i, c in enumerate(coeffs))
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    return e_n @ np.linalg.solve(ctrb, phi)


def observer_design(cfg: ControlConfig, bp: BenchParams) -> ObserverDesign:
    """Discrete current estimator of ``[y, v, d, dd/dt]`` from the encoder.

    The unknown force ``d`` (dry friction, contact, model error) is modelled as
    a ramp, so that a force that grows linearly (the carriage pressed while the
    force reference ramps) leaves no bias in the velocity estimate. The
    pneumatic force from the filtered pressures is the known input.
    """
    dt = cfg.law.sample_period_s
    m, fv = bp.mass_kg, bp.viscous_n_s_m
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, -fv / m, -1.0 / m, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0, 0.0],
        ]
    )
    b = np.array([0.0, 1.0 / m, 0.0, 0.0])
    big = np.zeros((5, 5))
    big[:4, :4] = a * dt
    big[:4, 4] = b * dt
    e = expm(big)
    a_d, b_d = e[:4, :4], e[:4, 4]
    z = math.exp(-2 * math.pi * cfg.law.observer.bandwidth_hz * dt)
    poles = np.full(4, z)
    c = np.array([1.0, 0.0, 0.0, 0.0])
    # current estimator: error dynamics A_d - L C A_d
    l_vec = _acker(a_d.T, (c @ a_d), poles)
    ob = cfg.law.observer
    g = _filter_gain(ob.pressure_filter_hz, dt)
    f_app = ob.approach_pressure_filter_hz
    g_app = g if f_app is None else _filter_gain(f_app, dt)
    return ObserverDesign(a_d, b_d, l_vec, poles, g, g_app)


def _filter_gain(hz: float, dt: float) -> float:
    """The correction gain per sample of a first-order filter at ``hz``."""
    return 1.0 - math.exp(-2 * math.pi * hz * dt)


@dataclass(frozen=True)
class TransferDesign:
    """The transient that re-initialises the position reference at a switch."""

    gains: np.ndarray  # [k_y, k_v, k_a] of (s + w_t)^3
    a_d: np.ndarray  # (3, 3) its exact discretisation over one control period
    b_d: np.ndarray  # (3,) the same for a jerk held over the period


def transfer_design(cfg: ControlConfig) -> TransferDesign:
    w = 2 * math.pi * cfg.law.position.transfer_bandwidth_hz
    k = np.array([w**3, 3 * w**2, 3 * w])
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-k[0], -k[1], -k[2]]])
    aug = np.zeros((4, 4))
    aug[:3, :3], aug[2, 3] = a, 1.0
    e = expm(aug * cfg.law.sample_period_s)
    return TransferDesign(k, expm(a * cfg.law.sample_period_s), e[:3, 3])


@dataclass(frozen=True)
class ControllerDesign:
    position: PositionGains
    force: ForceGains
    observer: ObserverDesign
    transfer: TransferDesign


def design_controller(cfg: ControlConfig, bp: BenchParams) -> ControllerDesign:
    return ControllerDesign(
        position_gains(cfg, bp),
        force_gains(cfg, bp),
        observer_design(cfg, bp),
        transfer_design(cfg),
    )
