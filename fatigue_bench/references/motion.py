"""Jerk-limited point-to-point move (double S) from rest to rest.

Seven phases of constant jerk (+j, 0, -j, 0, -j, 0, +j); with
``v_max * j_max == a_max**2`` the acceleration is triangular, as in the
paper's benchmark (Biagiotti & Melchiorri, *Trajectory Planning for Automatic
Machines*, section 3.4, with zero boundary velocities and accelerations).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _accel_times(v_max: float, a_max: float, j_max: float) -> tuple[float, float]:
    """(T_j, T_a): jerk time and whole acceleration time to reach ``v_max``."""
    if v_max * j_max >= a_max**2 * (1 - 1e-12):
        t_j = a_max / j_max
        return t_j, t_j + v_max / a_max
    t_j = np.sqrt(v_max / j_max)
    return t_j, 2 * t_j


def min_distance_for_velocity(v_max: float, a_max: float, j_max: float) -> float:
    """Shortest move that reaches ``v_max`` under the acceleration and jerk limits."""
    _, t_a = _accel_times(v_max, a_max, j_max)
    return v_max * t_a


def reachable_velocity(distance: float, a_max: float, j_max: float) -> float:
    """Largest cruise velocity a rest-to-rest move of ``distance`` can reach."""
    lo, hi = 0.0, 1e3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if min_distance_for_velocity(mid, a_max, j_max) <= distance:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class DoubleS:
    """A rest-to-rest move from ``q0`` to ``q1`` (either direction) that reaches ``v_max``."""

    q0: float
    q1: float
    v_max: float
    a_max: float
    j_max: float

    def __post_init__(self):
        dist = abs(self.q1 - self.q0)
        if dist < min_distance_for_velocity(self.v_max, self.a_max, self.j_max) * (1 - 1e-9):
            raise ValueError(
                f"a move of {dist} m cannot reach v_max = {self.v_max} m/s with a_max = "
                f"{self.a_max} and j_max = {self.j_max}; at most "
                f"{reachable_velocity(dist, self.a_max, self.j_max):.4g} m/s"
            )

    @property
    def _phases(self) -> tuple[np.ndarray, np.ndarray]:
        t_j, t_a = _accel_times(self.v_max, self.a_max, self.j_max)
        t_v = max(abs(self.q1 - self.q0) / self.v_max - t_a, 0.0)
        durations = np.array([t_j, t_a - 2 * t_j, t_j, t_v, t_j, t_a - 2 * t_j, t_j])
        durations = np.maximum(durations, 0.0)
        jerks = np.array([1, 0, -1, 0, -1, 0, 1], dtype=float) * self.j_max
        return durations, jerks

    @property
    def duration_s(self) -> float:
        return float(self._phases[0].sum())

    @property
    def cruise_s(self) -> float:
        return float(self._phases[0][3])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(y, v, a, j)`` at times ``t`` (s from the start of the move), shape of ``t``.

        Before the move the reference rests at ``q0``, after it at ``q1``.
        """
        durations, jerks = self._phases
        sign = 1.0 if self.q1 >= self.q0 else -1.0
        edges = np.concatenate([[0.0], np.cumsum(durations)])
        # exact states at the phase boundaries (piecewise-constant jerk)
        y = np.zeros(8)
        v = np.zeros(8)
        a = np.zeros(8)
        for k in range(7):
            h, jk = durations[k], jerks[k]
            y[k + 1] = y[k] + v[k] * h + a[k] * h**2 / 2 + jk * h**3 / 6
            v[k + 1] = v[k] + a[k] * h + jk * h**2 / 2
            a[k + 1] = a[k] + jk * h
        t = np.asarray(t, dtype=float)
        tc = np.clip(t, 0.0, edges[-1])
        k = np.clip(np.searchsorted(edges, tc, side="right") - 1, 0, 6)
        h = tc - edges[k]
        jk = jerks[k]
        ys = y[k] + v[k] * h + a[k] * h**2 / 2 + jk * h**3 / 6
        vs = v[k] + a[k] * h + jk * h**2 / 2
        acc = a[k] + jk * h
        inside = (t >= 0.0) & (t < edges[-1])
        # scale the unit-direction move so it ends exactly at q1 (removes round-off)
        dist = abs(self.q1 - self.q0)
        scale = dist / y[-1] if y[-1] > 0 else 1.0
        ys = np.where(t >= edges[-1], dist, ys * scale)
        return (
            self.q0 + sign * ys,
            sign * np.where(inside, vs * scale, 0.0),
            sign * np.where(inside, acc * scale, 0.0),
            sign * np.where(inside, jk * scale, 0.0),
        )
