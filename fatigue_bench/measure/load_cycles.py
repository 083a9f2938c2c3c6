"""The peaks and valleys of a cycle's load cycles, measured, against their targets.

Each peak (valley) is the largest (smallest) load within a quarter of a period of the
instant the reference desires it, read on the load signal smoothed by a short
Savitzky-Golay filter (cubic, over at most 21 samples and a tenth of a period): the
extreme of the raw signal would be biased by the load cell's noise, and the filter keeps
a sine's peak to within a few thousandths of a newton. The errors are in % of the target
load range (peak - valley): the scale fatigue damage is judged on, and one that does
not blow up near a valley of 0 N.
"""

from __future__ import annotations

import numpy as np

from ..references.cycle import CycleReference, LoadCycles
from ..references.waveform import peak_instants

SMOOTH_SAMPLES = 21


def smoothed(load: np.ndarray, period_samples: float) -> np.ndarray:
    window = min(SMOOTH_SAMPLES, int(period_samples / 10)) | 1  # odd
    if window < 5 or load.size < window:
        return load
    # here, not at the top: scipy.signal imports scipy.stats, 1.3 s that every run paid
    # before its first cycle; only a profile with load cycles needs it
    from scipy.signal import savgol_filter

    return savgol_filter(load, window, 3)


def peaks_and_valleys(load: np.ndarray, ref: CycleReference, shift_s: float = 0.0
                      ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The measured peaks (``n + 1``) and valleys (``n``) of the load cycles of ``ref``, in
    N above the baseline as their targets (``load``: the load as the reference's force,
    baseline included), NaN where a window holds no sample. ``shift_s``: how much later
    than scheduled the force ramp started (a strategy that re-times it on contact)."""
    cycles = ref.cycles
    period = 1.0 / cycles.frequency_hz
    dt = ref.dt
    s = smoothed(np.asarray(load, dtype=float) - ref.base_n, period / dt)
    t_peaks, t_valleys = peak_instants(cycles.n, cycles.frequency_hz)

    def extreme(instants: np.ndarray, pick) -> np.ndarray:
        out = np.full(instants.size, np.nan)
        for i, t in enumerate(ref.t_cycles_s + shift_s + instants):
            lo = max(int(np.ceil((t - period / 4) / dt)), 0)
            hi = min(int(np.floor((t + period / 4) / dt)) + 1, s.size)
            if hi > lo:
                out[i] = pick(s[lo:hi])
        return out

    return extreme(t_peaks, np.max), extreme(t_valleys, np.min)


def _rainflow_damage(seq: np.ndarray, width: float, m: float) -> float:
    """``sum n S^m`` of the rainflow ranges ``S`` of ``seq`` in classes of ``width`` (its
    residue's ranges as half cycles, ASTM E1049 5.4.4)."""
    import fatpack

    from ..fatigue.counting import turning_points

    pts = turning_points(np.rint(np.asarray(seq, dtype=float) / width) * width)
    if pts.size < 2:
        return 0.0
    closed, residue = (fatpack.find_rainflow_cycles(pts) if pts.size >= 4
                       else (np.zeros((0, 2)), pts))  # fmt: skip
    closed = np.asarray(closed, dtype=float).reshape(-1, 2)
    ranges = np.abs(closed[:, 1] - closed[:, 0])
    half = np.abs(np.diff(np.asarray(residue, dtype=float)))
    return float(np.sum(ranges**m) + 0.5 * np.sum(half**m))


#: a swing smaller than this share of a history's range is not a rainflow cycle
DAMAGE_CLASS = 1.0 / 200.0


def history_window(load: np.ndarray, ref: CycleReference, shift_s: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """A history's approach: the load measured over its turning points (N above the
    baseline, from the hold's end to a quarter of a load cycle past the last turning
    point, smoothed as for the peaks) and the commanded turning points (the plateau
    first)."""
    cycles = ref.cycles
    period = 1.0 / cycles.frequency_hz
    s = smoothed(np.asarray(load, dtype=float) - ref.base_n, period / ref.dt)
    t0 = ref.t_cycles_s + shift_s
    lo = max(int(np.floor(t0 / ref.dt)), 0)
    hi = min(int(np.ceil((t0 + cycles.duration_s + period / 4) / ref.dt)) + 1, s.size)
    commanded = np.empty(2 * cycles.n + 1)
    commanded[0::2], commanded[1::2] = cycles.peaks, cycles.valleys
    return s[lo:hi], commanded


def damage_error_pct(load: np.ndarray, ref: CycleReference, shift_s: float = 0.0) -> float:
    """How far the rainflow damage (``sum n S^m`` at the history's exponent) of the load
    measured over a history's turning points strays from the commanded turning points'
    (%), both counted in the same classes (:func:`history_window`). NaN without a
    history."""
    cycles = ref.cycles
    if cycles is None or cycles.damage_exponent is None:
        return float("nan")
    measured, commanded = history_window(load, ref, shift_s)
    width, m = cycles.span_n * DAMAGE_CLASS, cycles.damage_exponent
    want = _rainflow_damage(commanded, width, m)
    return 100.0 * (_rainflow_damage(measured, width, m) - want) / want


def errors_pct(peaks: np.ndarray, valleys: np.ndarray, target: LoadCycles
               ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Each peak's and valley's miss of its target, in % of the target range of its load
    cycle's block (peak ``i`` ends load cycle ``i - 1``; peak 0, the hold's end, is the
    first block's), or of a history's whole range."""
    span = target.peaks[1:] - target.valleys
    if target.span_n is not None:
        span = np.full(target.n, target.span_n)
    return (100.0 * (peaks - target.peaks) / np.r_[span[0], span],
            100.0 * (valleys - target.valleys) / span)  # fmt: skip


def settled(target: LoadCycles) -> tuple[np.ndarray, np.ndarray]:
    """Which peaks and valleys count once the compensation had ``target.settle`` load
    cycles of each block's run to settle (peak 0, the hold's end, never)."""
    later = target.index_in_block() >= target.settle
    return np.r_[False, later], later
