"""The homing move: from wherever a session finds the carriage to the cycle's start.

A session (a run, or a resumed run) finds the bench wherever it was left. Before the
first cycle a host brings it to the cycle's start under position control: a jerk-limited
move at half the profile's speed and acceleration, then a rest (docs/hardware-link.md,
"Homing"). Every host loop uses these rows: the link's, and the driver loop's.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.layout import R
from ..profile.schema import Profile
from ..references.motion import DoubleS

# a double-S from where the carriage is to the cycle's start at this share of the
# profile's speed and acceleration, then a rest
HOMING_SHARE = 0.5
SETTLE_S = 0.3


def motion_rows(rest: np.ndarray, y, v=0.0, a=0.0, j=0.0) -> np.ndarray:
    """Copies of the reference row ``rest`` with the motion references ``y_d, v_d, a_d, j_d``
    set (scalars or arrays, one row per value of ``y``)."""
    y = np.atleast_1d(np.asarray(y, dtype=float))
    rows = np.repeat(rest[None, :], y.size, axis=0)
    rows[:, R.y_d], rows[:, R.v_d], rows[:, R.a_d], rows[:, R.j_d] = y, v, a, j
    return rows


def homing_rows(rest: np.ndarray, y0: float, profile: Profile, dt: float) -> np.ndarray:
    """The rows that bring the carriage from ``y0`` to ``rest``'s position: a double-S at
    ``HOMING_SHARE`` of the profile's speed and acceleration, then ``SETTLE_S`` at rest."""
    start = float(rest[R.y_d])
    pos = profile.references.position
    dist = abs(start - y0)
    moving = np.empty((0, rest.size))
    if dist > 1e-7:
        # triangular acceleration (j = a^2/v): a move of d reaches v <= sqrt(a d / 2)
        a = HOMING_SHARE * pos.a_max_m_s2
        v = min(HOMING_SHARE * pos.v_max_m_s, 0.999 * math.sqrt(a * dist / 2))
        move = DoubleS(y0, start, v, a, a * a / v)
        moving = motion_rows(rest, *move.sample(np.arange(0.0, move.duration_s, dt)))
    return np.vstack([moving, motion_rows(rest, np.full(round(SETTLE_S / dt), start))])


def longest_homing(rest: np.ndarray, profile: Profile, dt: float) -> int:
    """The rows of the longest homing move (from a stroke away)."""
    return len(homing_rows(rest, float(rest[R.y_d]) - profile.bench.stroke_m, profile, dt))
