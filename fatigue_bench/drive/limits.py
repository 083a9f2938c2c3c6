"""The profile's safety limits on the sensed signals, one check for every loop that drives
a bench: the link's host loop, the device's controller in a device-executed session, the
host's replay of a device's telemetry, and the sample-level driver loop
(:mod:`fatigue_bench.drive.loop`) all judge a sample with :func:`breach`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: the limits, in this order (a device-executed job carries them at its head)
LIMITS = ("position_min", "position_max", "max_pressure", "max_load", "max_following")
L_POSITION_MIN, L_POSITION_MAX, L_PRESSURE, L_LOAD, L_FOLLOWING = range(len(LIMITS))
#: which limit broke (0: none); the link's loops go on with their own codes from 5
STOP_POSITION, STOP_PRESSURE, STOP_LOAD, STOP_FOLLOWING = 1, 2, 3, 4


@njit(cache=True, nogil=True)
def breach(lim, meas, y_d: float, position_mode: bool) -> tuple[int, float]:
    """The first safety limit (``lim``, in :data:`LIMITS`' order) the sensed signals break:
    its code and the value, or (0, 0)."""
    y, pp, pn, load = meas[0], meas[1], meas[2], meas[3]
    if not lim[L_POSITION_MIN] <= y <= lim[L_POSITION_MAX]:
        return STOP_POSITION, y
    if not pp <= lim[L_PRESSURE]:  # NaN breaks it too (max() would drop a NaN)
        return STOP_PRESSURE, pp
    if not pn <= lim[L_PRESSURE]:
        return STOP_PRESSURE, pn
    if load == load and load > lim[L_LOAD]:
        return STOP_LOAD, load
    if position_mode and not abs(y - y_d) <= lim[L_FOLLOWING]:
        return STOP_FOLLOWING, abs(y - y_d)
    return 0, 0.0


def limit_values(safety) -> np.ndarray:
    """A profile's ``safety`` section as the limits :func:`breach` reads."""
    s = safety
    return np.array([s.position_min_m, s.position_max_m, s.max_pressure_pa,
                     s.max_contact_force_n, s.max_following_error_m])  # fmt: skip


def breach_text(code: int, value: float, safety) -> str:
    """What a breach of :func:`breach` means, in words ('' for another code)."""
    s = safety
    texts = {
        STOP_POSITION: f"position {value * 1e3:.1f} mm outside the window "
        f"[{s.position_min_m * 1e3:g}, {s.position_max_m * 1e3:g}] mm",
        STOP_PRESSURE: f"chamber pressure {value / 1e5:.2f} bar above "
        f"{s.max_pressure_pa / 1e5:g} bar",
        STOP_LOAD: f"load {value:.0f} N above {s.max_contact_force_n:g} N",
        STOP_FOLLOWING: f"following error {value * 1e3:.1f} mm above "
        f"{s.max_following_error_m * 1e3:g} mm",
    }
    return texts.get(code, "")
