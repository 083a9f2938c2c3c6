"""Rainflow counting (ASTM E1049) of a campaign's load history, streamed cycle by cycle,
and Miner's damage sum against a Basquin S-N curve.

The counting itself is fatpack's (the four-point algorithm, which returns the residue
of open cycles by design, so that a history can be counted piece by piece): each
cycle's load is reduced to its turning points in fixed load classes, joined to the
residue carried from the cycles before, and counted; the closed cycles are final and
only the residue is carried on. Memory stays flat over a campaign of any length. At
any moment the residue's ranges count as half cycles (ASTM E1049, 5.4.4).

The classes are fixed for a campaign (their width from ``low``, ``high`` and their
number), so that every cycle is classified alike: turning points are class midpoints,
whole multiples of the width (no load is a midpoint, so no range grows by the grid's
offset), and a range smaller than one class is not a cycle (the load cell's noise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: load classes of the turning points over a campaign's load range
CLASSES = 1000
#: the residue a journal record can carry (open cycles of a bounded history are few)
RESIDUE_MAX = 128


def turning_points(seq: np.ndarray) -> np.ndarray:
    """The peaks and valleys of ``seq`` in order, its first and last point included
    (repeats merged: a plateau is one point)."""
    seq = np.asarray(seq, dtype=float)
    if seq.size == 0:
        return seq
    seq = seq[np.r_[True, np.diff(seq) != 0.0]]
    if seq.size < 3:
        return seq
    d = np.diff(seq)
    return seq[np.r_[True, d[:-1] * d[1:] < 0.0, True]]


def class_width(low: float, high: float, classes: int) -> float:
    """The width of at most ``classes`` classes over ``low`` .. ``high``: the smallest round
    width (1, 2 or 5 times a power of ten) that covers the span, so that round loads
    (250 N, 25 N) are midpoints themselves."""
    rough = (high - low) / classes
    decade = 10.0 ** np.floor(np.log10(rough))
    return float(next(m * decade for m in (1.0, 2.0, 5.0, 10.0)
                      if m * decade >= rough * (1 - 1e-12)))  # fmt: skip


def classified(history: np.ndarray, low: float, high: float, classes: int) -> np.ndarray:
    """``history`` in the classes of :func:`class_width`, whose midpoints are whole
    multiples of the width (no load is a midpoint: a range keeps its size to within a
    class, with no offset); values beyond ``low`` or ``high`` go to the end classes."""
    width = class_width(low, high, classes)
    k = np.rint(np.asarray(history, dtype=float) / width)
    return k.clip(*class_bounds(low, high, width)) * width


def class_bounds(low: float, high: float, width: float) -> tuple[float, float]:
    """The lowest and highest class (``k`` of the midpoint ``k * width``) of the range."""
    return float(np.ceil(low / width - 0.5)), float(np.floor(high / width + 0.5))


@dataclass
class RainflowCounter:
    """A streaming rainflow count of one campaign's load (N) from ``low`` to ``high``."""

    low: float
    high: float
    classes: int = CLASSES
    residue: np.ndarray | None = None

    def __post_init__(self):
        if self.residue is None:
            self.residue = np.zeros(0)

    def add(self, history: np.ndarray) -> np.ndarray:
        """Count a cycle's load ``history``: the cycles it closes, ``(n, 2)`` from / to."""
        import fatpack

        from .turning import classified_turning_points

        width = class_width(self.low, self.high, self.classes)
        new = classified_turning_points(np.ascontiguousarray(history, dtype=float), width,
                                        *class_bounds(self.low, self.high, width))  # fmt: skip
        seq = turning_points(np.concatenate([self.residue, new]))
        if seq.size < 4:
            self.residue = seq
            return np.zeros((0, 2))
        closed, residue = fatpack.find_rainflow_cycles(seq)
        self.residue = np.asarray(residue, dtype=float)
        if self.residue.size > RESIDUE_MAX:
            raise ValueError(
                f"the rainflow residue holds {self.residue.size} open cycles, more than "
                f"{RESIDUE_MAX}: the load history does not look like a cyclic test"
            )
        return np.asarray(closed, dtype=float).reshape(-1, 2)

    def residue_ranges(self) -> np.ndarray:
        """The ranges of the residue's open cycles (each counts as half a cycle)."""
        return np.abs(np.diff(self.residue))

    def residue_cycles(self) -> np.ndarray:
        """The residue's open cycles as ``(k, 2)`` from / to (each half a cycle)."""
        return np.column_stack([self.residue[:-1], self.residue[1:]])


def equivalent_amplitude(amplitude, mean, correction: str = "none", ultimate: float = 0.0,
                         gamma: float = 0.5) -> np.ndarray:  # fmt: skip
    """The fully reversed (R = -1) amplitude as damaging as ``amplitude`` at ``mean``
    (loads or stresses, ``ultimate`` in the same unit): Goodman ``S_a / (1 - S_m / S_u)``,
    Gerber ``S_a / (1 - (S_m / S_u)^2)``, Smith-Watson-Topper ``sqrt(S_max S_a)``, Walker
    ``S_max^(1 - gamma) S_a^gamma``; ``none`` leaves the amplitude as it is. A cycle at or
    beyond the ultimate (Goodman, Gerber), or never in tension (SWT, Walker: S_max <= 0),
    is infinitely and not at all damaging respectively."""
    a = np.asarray(amplitude, dtype=float)
    m = np.asarray(mean, dtype=float)
    if correction == "none":
        return a
    with np.errstate(divide="ignore", invalid="ignore"):
        if correction in ("goodman", "gerber"):
            x = m / ultimate  # Gerber's parabola: a compressive mean harms as a tensile one
            share = x if correction == "goodman" else x * x
            return np.where(share < 1.0, a / (1.0 - share), np.inf)
        top = m + a
        if correction == "swt":
            return np.where(top > 0.0, np.sqrt(np.clip(top, 0.0, None) * a), 0.0)
        if correction == "walker":
            return np.where(top > 0.0, np.clip(top, 0.0, None) ** (1.0 - gamma) * a**gamma, 0.0)
    raise ValueError(f"unknown mean-stress correction {correction!r}")


@dataclass(frozen=True)
class SNCurve:
    """Basquin's curve: ``N = reference_cycles (S / reference_amplitude) ** -exponent``
    cycles to failure at amplitude ``S`` (a load in N, or a stress in MPa), at the curve's
    own R ratio; a cycle at another mean is brought to the curve's by the mean-stress
    ``correction`` (:func:`equivalent_amplitude`: both the cycle and the curve's reference
    are taken to R = -1, so that a cycle at the curve's own R counts as the curve says)."""

    reference_amplitude: float
    reference_cycles: float
    exponent: float
    r_ratio: float = -1.0
    correction: str = "none"
    ultimate: float = 0.0  # in the amplitude's unit (Goodman, Gerber)
    gamma: float = 0.5  # Walker's exponent

    def cycles_to_failure(self, amplitude: np.ndarray) -> np.ndarray:
        a = np.asarray(amplitude, dtype=float)
        with np.errstate(divide="ignore"):
            return self.reference_cycles * (a / self.reference_amplitude) ** -self.exponent

    def _reference_equivalent(self) -> float:
        a, r = self.reference_amplitude, self.r_ratio
        mean = a * (1.0 + r) / (1.0 - r)  # S_max = 2 a / (1 - R), S_m = S_max - a
        return float(equivalent_amplitude(a, mean, self.correction, self.ultimate, self.gamma))

    def damage(self, ranges: np.ndarray, counts: np.ndarray | float = 1.0,
               means: np.ndarray | None = None) -> float:  # fmt: skip
        """Miner's sum of ``counts`` cycles of the given ranges (amplitude = range / 2) at
        ``means`` (the curve's own mean when None, or without a correction)."""
        r = np.asarray(ranges, dtype=float)
        if r.size == 0:
            return 0.0
        n = np.broadcast_to(np.asarray(counts, dtype=float), r.shape)
        amp = 0.5 * r
        if self.correction != "none" and means is not None:
            eq = equivalent_amplitude(amp, means, self.correction, self.ultimate, self.gamma)
            amp = eq * (self.reference_amplitude / self._reference_equivalent())
        return float(np.sum(n / self.cycles_to_failure(amp)))

    def damage_of(self, cycles: np.ndarray, counts: float = 1.0) -> float:
        """Miner's sum of ``(k, 2)`` cycles given by their turning points (from, to)."""
        c = np.asarray(cycles, dtype=float).reshape(-1, 2)
        return self.damage(np.abs(c[:, 1] - c[:, 0]), counts, c.mean(axis=1))
