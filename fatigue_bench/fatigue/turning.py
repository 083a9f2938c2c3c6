"""A cycle's load reduced to its classified turning points, compiled: one pass over its
samples instead of numpy's several (each cycle of a campaign is reduced so before it is
counted, :meth:`.counting.RainflowCounter.add`)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def classified_turning_points(history, width: float, k_low: float, k_high: float):
    """``turning_points(classified(history, ...))`` of :mod:`.counting`: each load in its
    class (the midpoint ``k * width``, ``k`` rounded half to even and kept within
    ``k_low .. k_high``), repeats merged, and of each run in one direction its end only;
    the first and the last point kept."""
    out = np.empty(history.size)
    m, direction = 0, 0
    for x in history:
        v = min(max(np.rint(x / width), k_low), k_high) * width
        if m == 0:
            out[0], m = v, 1
            continue
        if v == out[m - 1]:
            continue
        d = 1 if v > out[m - 1] else -1
        if m >= 2 and d == direction:
            out[m - 1] = v  # the run goes on: its end is the turning point
        else:
            out[m], m = v, m + 1
        direction = d
    return out[:m]
