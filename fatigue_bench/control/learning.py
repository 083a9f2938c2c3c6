"""Cycle-to-cycle learning (iterative learning control by feedback-error learning).

The cycles repeat, so what the feedback had to add in cycle ``j`` is largely what
it will have to add again. After each cycle the feed-forward takes a share of it:

    u_ff[j + 1] = u_ff[j] + gain * Q(u_fb[j])

where ``u_fb`` is the feedback part of the acting law's command (the position
law's error terms, or Eq. 16's pressure terms) and ``Q`` a zero-phase low-pass
(Butterworth, forward and backward) applied to each stretch of one control mode
separately, since the two laws differ. With ``0 < gain <= 1`` the feedback's
repeatable work moves into the feed-forward and the errors it answered fall;
what is not repeatable (sensor noise, stick-slip) the filter keeps out.
"""

from __future__ import annotations

import numpy as np


def learn(
    u_ff: np.ndarray,
    u_fb: np.ndarray,
    mode: np.ndarray,
    gain: float,
    filter_hz: float,
    dt: float,
    forget: float = 0.05,
    settle_s: float = 0.1,
) -> np.ndarray:
    """The next cycle's feed-forward (V), shape of ``u_ff``.

    ``forget`` bleeds a share of the old feed-forward off each cycle, so that what
    no feed-forward can correct does not pile up; nothing is learnt in the first
    ``settle_s`` after a switch, whose transient belongs to the switch, not to the
    repeating trajectory.
    """
    # imported here: scipy.signal takes a third of a second, which only learning runs need
    from scipy.signal import butter, filtfilt

    b, a = butter(2, min(filter_hz, 0.45 / dt), fs=1.0 / dt)
    inc = np.zeros_like(u_fb)
    edges = np.flatnonzero(np.diff(mode) != 0) + 1
    pad = 3 * max(len(a), len(b))
    settle = int(round(settle_s / dt))
    for i, seg in enumerate(np.split(np.arange(u_fb.size), edges)):
        if seg.size > pad:
            # even (mirror) extension at the ends: the default odd one pins the filtered
            # value at a segment's first sample to that sample, which has not yet felt the
            # feed-forward learnt there, so what is learnt at a cycle's start grew without
            # bound (brun2000-plus saturated the valve from cycle ~145 on)
            inc[seg] = filtfilt(b, a, u_fb[seg], padtype="even")
            if i > 0:
                n = min(settle, seg.size)
                inc[seg[:n]] *= np.linspace(0.0, 1.0, n)
    return (1.0 - forget) * u_ff + gain * inc
