"""Constant-amplitude load cycles: the desired load of ``N`` sine, triangle or square load
cycles, each from a peak down to a valley and back, each peak and valley its own value
(the profile's are all alike; the peak-valley compensation moves the commanded ones in
the controller step, ``control/load_law.py:compensate``).

Peak ``i`` (of ``N + 1``) is at ``i / f``, valley ``i`` (of ``N``) at ``(i + 1/2) / f``.
Load cycle ``i`` runs from peak ``i`` down to valley ``i`` and up to peak ``i + 1``: the
load is ``V_i + (P - V_i) s(phase)``, ``P`` peak ``i`` on the way down and peak ``i + 1`` on
the way up, ``s`` the shape, 1 at the peaks and 0 at the valley. With equal peaks and
valleys it is the plain waveform; a block programme's levels change at a block's first
load cycle, continuously (from the last block's peak down to the new valley).
"""

from __future__ import annotations

import math

import numpy as np

#: the shapes' codes (the controller's constant ``pf_wave``; 0: none)
WAVES = {"sine": 1.0, "triangle": 2.0, "square": 3.0}


def wave_shape(kind: float, phase: float, edge: float) -> tuple[float, float]:
    """A load cycle's shape ``s`` and ``ds/dphase`` at ``phase`` (0 .. 1 from one peak to
    the next): 1 at the peaks, 0 at the valley; ``kind`` one of :data:`WAVES`, ``edge`` a
    square's edges in shares of the period. The cycle's references draw it in Python, the
    controller step's load phase compiled (``control/load_law.py``; the C step repeats it,
    bit for bit): one home for both."""
    if kind == 1.0:  # sine
        a = 2.0 * math.pi * phase
        return 0.5 * (1.0 + math.cos(a)), -math.pi * math.sin(a)
    if kind == 2.0:  # triangle
        return (1.0 - 2.0 * phase, -2.0) if phase < 0.5 else (2.0 * phase - 1.0, 2.0)
    lo, hi = 0.25 - 0.5 * edge, 0.75 - 0.5 * edge  # square: straight edges
    if phase < lo:
        return 1.0, 0.0
    if phase < lo + edge:
        return 1.0 - (phase - lo) / edge, -1.0 / edge
    if phase < hi:
        return 0.0, 0.0
    if phase < hi + edge:
        return (phase - hi) / edge, 1.0 / edge
    return 1.0, 0.0


def unit_shape(shape: str, phase: np.ndarray, edge: float = 0.0) -> np.ndarray:
    """:func:`wave_shape` over an array of phases (any real: taken modulo 1)."""
    kind = WAVES[shape]
    return np.array([wave_shape(kind, x, edge)[0] for x in np.mod(phase, 1.0)])


def load_cycles(t_s: np.ndarray, shape: str, frequency_hz: float, peaks: np.ndarray,
                valleys: np.ndarray, edge_s: float | None = None) -> np.ndarray:  # fmt: skip
    """The load at ``t_s`` seconds into the load cycles (``len(valleys)`` of them)."""
    peaks, valleys = np.asarray(peaks, dtype=float), np.asarray(valleys, dtype=float)
    n = len(valleys)
    period = 1.0 / frequency_hz
    x = np.clip(np.asarray(t_s, dtype=float), 0.0, n * period) / period
    i = np.minimum(np.floor(x).astype(int), n - 1)
    phase = x - i  # 0 .. 1 within load cycle i (1 at the last peak)
    top = np.where(phase < 0.5, peaks[i], peaks[i + 1])
    edge = 0.0 if edge_s is None else edge_s / period
    return valleys[i] + (top - valleys[i]) * unit_shape(shape, phase, edge)


def peak_instants(n: int, frequency_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """When the ``n + 1`` peaks and the ``n`` valleys are desired (s into the cycles)."""
    period = 1.0 / frequency_hz
    return np.arange(n + 1) * period, (np.arange(n) + 0.5) * period
