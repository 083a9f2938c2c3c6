"""The whole cycle schedule: rest, forward move, force phase, backward move, rest.

Everything is sampled once per control period; the cycle is the same every time,
so the arrays are computed once per campaign.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plant.params import BenchParams
from .config import CycleConfig
from .motion import DoubleS


def force_profile(
    t_s: np.ndarray,
    base_n: float,
    plateau_n: float,
    wait_s: float,
    ramp_up_s: float,
    hold_s: float,
    ramp_down_s: float,
) -> np.ndarray:
    """Desired force (N) at ``t_s`` seconds after the switch to force control."""
    t1 = wait_s
    t2 = t1 + ramp_up_s
    t3 = t2 + hold_s
    t4 = t3 + ramp_down_s
    f = np.interp(t_s, [0.0, t1, t2, t3, t4], [0.0, 0.0, plateau_n, plateau_n, 0.0])
    return base_n + f


@dataclass(frozen=True)
class CycleReference:
    """One cycle of references, one entry a control period (arrays of shape (n,)).

    ``want_force`` is the paper's supervisor decision precomputed from the
    desired position: force control from the sample where ``y_d`` reaches the
    threshold on the forward move until, the force back at the baseline, ``y_d``
    is at or below it on the backward move.
    """

    dt: float
    t: np.ndarray
    y_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    j_d: np.ndarray
    f_d: np.ndarray
    want_force: np.ndarray
    base_n: float
    k_switch_force: int
    k_force_end: int
    k_switch_position: int
    k_forward: tuple[int, int]
    k_backward: tuple[int, int]
    k_ramp_offset: int  # samples from the switch to the start of the force ramp
    ramp_up_s: float

    @property
    def n(self) -> int:
        return self.t.size

    @property
    def duration_s(self) -> float:
        return self.n * self.dt


def _motion(fwd: DoubleS, bwd: DoubleS, t: np.ndarray, t0_fwd: float, t0_bwd: float):
    """``(y_d, v_d, a_d, j_d)`` over the cycle: the forward move from ``t0_fwd``, the
    backward one from ``t0_bwd`` (each at rest before and after)."""
    forward, backward = fwd.sample(t - t0_fwd), bwd.sample(t - t0_bwd)
    back = t >= t0_bwd - 1e-12
    return tuple(np.where(back, b, f) for f, b in zip(forward, backward, strict=True))


def build_cycle(cfg: CycleConfig, bp: BenchParams) -> CycleReference:
    """Sample the references of one cycle at its control period (``bp``: the bench's card,
    for the force baseline)."""
    dt = cfg.dt
    pos, frc = cfg.position, cfg.force
    thr = cfg.switch.threshold_m
    fwd = DoubleS(pos.start_m, pos.end_m, pos.v_max_m_s, pos.a_max_m_s2, pos.j_max_m_s3)
    bwd = DoubleS(pos.end_m, pos.start_m, pos.v_max_m_s, pos.a_max_m_s2, pos.j_max_m_s3)
    t_move = fwd.duration_s
    # the instant the desired position reaches the threshold on the forward move
    k_fwd0 = int(round(pos.rest_before_s / dt))
    k_fwd1 = k_fwd0 + int(np.ceil(t_move / dt))
    y_fwd = fwd.sample(np.arange(k_fwd0, k_fwd1 + 1) * dt - pos.rest_before_s)[0]
    k_sw = k_fwd0 + int(np.argmax(y_fwd >= thr - 1e-12))
    force_len = frc.wait_s + frc.ramp_up_s + frc.hold_s + frc.ramp_down_s
    k_fend = k_sw + int(round(force_len / dt))
    k_bwd0 = max(k_fend, k_fwd1)
    k_bwd1 = k_bwd0 + int(np.ceil(t_move / dt))
    n = k_bwd1 + int(round(pos.rest_after_s / dt)) + 1
    t = np.arange(n) * dt
    y, v, a, j = _motion(fwd, bwd, t, pos.rest_before_s, k_bwd0 * dt)
    base = bp.stop_area_m2 * bp.atmospheric_pressure_pa
    f_d = np.full(n, base)
    ks = np.arange(k_sw, k_fend + 1)
    f_d[ks] = force_profile(
        (ks - k_sw) * dt,
        base,
        frc.plateau_n,
        frc.wait_s,
        frc.ramp_up_s,
        frc.hold_s,
        frc.ramp_down_s,
    )
    want = np.zeros(n, dtype=bool)
    k_back = int(np.argmax((np.arange(n) > k_fend) & (y <= thr + 1e-12)))
    want[k_sw:k_back] = True
    return CycleReference(
        dt,
        t,
        y,
        v,
        a,
        j,
        f_d,
        want,
        base,
        k_sw,
        k_fend,
        k_back,
        (k_fwd0, k_fwd1),
        (k_bwd0, k_bwd1),
        int(round(frc.wait_s / dt)),
        frc.ramp_up_s,
    )
