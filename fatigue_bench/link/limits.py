"""The profile's safety limits on the sensed signals, one check for every end of the link.

The host's real-time loop, the device's controller in a device-executed session and the
host's replay of a device's telemetry all judge a sample with :func:`breach`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .rt_layout import CFG, LC, STOP_FOLLOWING, STOP_LOAD, STOP_POSITION, STOP_PRESSURE


@njit(cache=True, nogil=True)
def breach(cfg, meas, y_d: float, position_mode: bool) -> tuple[int, float]:
    """The first safety limit the sensed signals break (its code, the value), or (0, 0)."""
    y, pp, pn, load = meas[0], meas[1], meas[2], meas[3]
    if not cfg[LC.position_min] <= y <= cfg[LC.position_max]:
        return STOP_POSITION, y
    if not pp <= cfg[LC.max_pressure]:  # NaN breaks it too (max() would drop a NaN)
        return STOP_PRESSURE, pp
    if not pn <= cfg[LC.max_pressure]:
        return STOP_PRESSURE, pn
    if load == load and load > cfg[LC.max_load]:
        return STOP_LOAD, load
    if position_mode and not abs(y - y_d) <= cfg[LC.max_following]:
        return STOP_FOLLOWING, abs(y - y_d)
    return 0, 0.0


def limit_values(safety) -> np.ndarray:
    """A profile's ``safety`` section as the limits a job carries (job.LIMITS' order)."""
    s = safety
    return np.array([s.position_min_m, s.position_max_m, s.max_pressure_pa,
                     s.max_contact_force_n, s.max_following_error_m])  # fmt: skip


def limits_config(limits: np.ndarray) -> np.ndarray:
    """The loop configuration :func:`breach` reads, from a job's limits."""
    cfg = np.zeros(CFG.size)
    cfg[LC.position_min], cfg[LC.position_max], cfg[LC.max_pressure] = limits[:3]
    cfg[LC.max_load], cfg[LC.max_following] = limits[3:5]
    return cfg
