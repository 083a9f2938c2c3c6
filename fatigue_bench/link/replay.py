"""The host's replay of what a device-executed job did: the record, and the check.

The device runs the shared controller step; the host runs it again on the sensed signals
the device streamed, from the same state. That gives the host the cycle's record (the
same ``record_sample`` as everywhere) and its controller's state, and it checks the
device: the command the device applied must be the one the step gives, and the safety
limits must hold where the device said they held.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..control.layout import R, S
from ..control.record import record_sample
from ..control.step import controller_step
from ..drive.limits import breach

#: how far the device's command may differ from the host's replay of the step (V): a
#: device that runs the step in float64 agrees to rounding
AGREE_V = 1e-6


@njit(cache=True, nogil=True)
def replay(meas, u_dev, row, rows, rest, st, c, p_nom, lim, record) -> tuple[int, int, float]:
    """Run the step over the samples in order (``row`` -1: hold on ``rest``), recording
    the job's rows; ``(i, code, value)`` for the first sample that breaks a safety limit
    (code > 0) or where the device's command differs (code -1, value the host's), else
    ``(n, 0, 0)``."""
    m = np.zeros(4)
    for i in range(u_dev.size):
        m[:] = meas[i]
        r = row[i]
        ref = rows[r] if r >= 0 else rest
        u = controller_step(st, m, ref, c, p_nom)
        if r >= 0:
            record_sample(record[r], m, u, st, c)
        code, value = breach(lim, m, ref[R.y_d], st[S.mode] < 0.5)
        if code:
            return i, code, value
        if not abs(u - u_dev[i]) <= AGREE_V:
            return i, -1, u
    return u_dev.size, 0, 0.0
