"""Constant-amplitude load cycles: the desired load of ``N`` sine, triangle or square load
cycles, each from a peak down to a valley and back, whose peaks and valleys may each be
commanded apart (peak-valley compensation moves them; ``control/amplitude.py``).

Peak ``i`` (of ``N + 1``) is at ``i / f``, valley ``i`` (of ``N``) at ``(i + 1/2) / f``.
Between them the load is ``V(t) + (P(t) - V(t)) s(phase)``, where ``P`` and ``V`` run
linearly from one commanded peak (valley) to the next and ``s`` is the shape, 1 at the
peak and 0 at the valley: with equal peaks and valleys it is the plain waveform, and it
stays continuous however the compensation moves them.
"""

from __future__ import annotations

import numpy as np


def unit_shape(shape: str, phase: np.ndarray, edge: float = 0.0) -> np.ndarray:
    """The shape over the phase (0 .. 1 from one peak to the next): 1 at 0 and 1, 0 at 1/2.
    ``edge``: a square's edges in shares of the period."""
    phase = np.mod(phase, 1.0)
    if shape == "sine":
        return 0.5 * (1.0 + np.cos(2.0 * np.pi * phase))
    if shape == "triangle":
        return np.abs(2.0 * phase - 1.0)
    # square: 1 around the peak, 0 around the valley, straight edges centred on 1/4, 3/4
    down = np.clip((phase - (0.25 - edge / 2)) / edge, 0.0, 1.0)
    up = np.clip((phase - (0.75 - edge / 2)) / edge, 0.0, 1.0)
    return 1.0 - down + up


def load_cycles(t_s: np.ndarray, shape: str, frequency_hz: float, peaks: np.ndarray,
                valleys: np.ndarray, edge_s: float | None = None) -> np.ndarray:  # fmt: skip
    """The load at ``t_s`` seconds into the load cycles (``len(valleys)`` of them)."""
    n = len(valleys)
    period = 1.0 / frequency_hz
    t = np.clip(np.asarray(t_s, dtype=float), 0.0, n * period)
    top = np.interp(t, np.arange(n + 1) * period, peaks)
    bottom = np.interp(t, (np.arange(n) + 0.5) * period, valleys)
    edge = 0.0 if edge_s is None else edge_s / period
    return bottom + (top - bottom) * unit_shape(shape, t / period, edge)


def peak_instants(n: int, frequency_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """When the ``n + 1`` peaks and the ``n`` valleys are desired (s into the cycles)."""
    period = 1.0 / frequency_hz
    return np.arange(n + 1) * period, (np.arange(n) + 0.5) * period
