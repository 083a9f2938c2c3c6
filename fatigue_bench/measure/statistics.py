"""Per-cycle statistics: pure functions of the recorded signals (measuring, not judging).

Definitions are in :mod:`fatigue_bench.spec.statistics`; this module computes the
``record`` columns of it from one cycle's record and references. On a simulated bench
the load on the structure and the carriage's speed are the simulation's truth; on a real
bench they are what its sensors give (the load cell, the velocity estimate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.record import REC_NAMES
from ..references.cycle import CycleReference, LoadCycles
from ..spec.statistics import COMPUTED
from . import cycle_scalars as compiled
from .load_cycles import damage_error_pct, errors_pct, peaks_and_valleys, settled

STATIC_WINDOW_S = 0.1
IMPACT_WINDOW_S = 0.2
SWITCH_WINDOW_S = 0.02
MIN_STIFFNESS_R2 = 0.9


@dataclass(frozen=True)
class Measuring:
    """What turns a record into statistics besides the record itself."""

    u_max: float
    plateau_n: float
    resolution_m: float  # the encoder's
    load_cell: bool
    #: True: the record's truth columns are known (simulation); else the sensed signals
    truth: bool = True
    #: on a real bench, load-cell readings below this are noise, not load (N)
    load_floor_n: float = 1.0
    #: the load cycles' targets (the profile's; the reference's may be compensated)
    targets: LoadCycles | None = None
    #: the position law governor's limit on |u| (V; inf: no governor)
    u_gov: float = float("inf")


def constants(ref: CycleReference, m: Measuring | None = None) -> np.ndarray:
    """The constants of the compiled statistics (``cycle_scalars.CONSTANTS``): the
    reference's and, with ``m``, the measuring's."""
    nan = float("nan")
    kf, kb = ref.k_forward, ref.k_backward
    values = {
        "dt": ref.dt, "kf0": kf[0], "kf1": kf[1], "kb0": kb[0], "kb1": kb[1],
        "k_ramp_default": ref.k_switch_force + ref.k_ramp_offset, "ramp_up_s": ref.ramp_up_s,
        "base_n": ref.base_n, "u_max": m.u_max if m else nan,
        "plateau_n": m.plateau_n if m else nan, "resolution_m": m.resolution_m if m else nan,
        "load_cell": float(m.load_cell) if m else nan, "truth": float(m.truth) if m else 1.0,
        "load_floor_n": m.load_floor_n if m else nan, "static_window": STATIC_WINDOW_S,
        "impact_window": IMPACT_WINDOW_S, "switch_window": SWITCH_WINDOW_S,
        "min_r2": MIN_STIFFNESS_R2, "u_gov": m.u_gov if m else nan,
    }  # fmt: skip
    return np.array([values[name] for name in compiled.CONSTANTS], dtype=float)


def ramp_start(rec: np.ndarray, ref: CycleReference) -> int:
    """The last sample before the force reference the controller tracked rises from its
    value at the switch to force control (the start of the load ramp)."""
    return int(compiled.ramp_start(np.ascontiguousarray(rec), constants(ref)))


def load_signal(rec: np.ndarray, m: Measuring, ref: CycleReference) -> np.ndarray:
    """The cycle's load on the structure (N), as the load statistics measure it: the
    truth in simulation, else the load cell above its noise floor."""
    return compiled.loads(np.ascontiguousarray(rec), constants(ref, m))[0]


def cycle_statistics(rec: np.ndarray, ref: CycleReference, m: Measuring,
                     load_cycles: bool = True) -> dict:  # fmt: skip
    """The ``record`` statistics of one cycle (every column of that origin): those of
    ``cycle_scalars.SCALARS`` compiled, the load cycles' peaks (unless ``load_cycles`` is
    False: a window of a test in contact measures them itself) and the plug-ins' here."""
    rec = np.ascontiguousarray(rec)
    c = constants(ref, m)
    out = dict(zip(compiled.SCALARS, compiled.scalars(rec, ref.y_d, c).tolist(), strict=True))
    if load_cycles:
        out |= load_cycle_statistics(rec, ref, m)
    return {**out, **_declared(rec, ref, m)}


def load_shift_s(rec: np.ndarray, ref: CycleReference) -> float:
    """How much later than ``ref`` schedules it the load phase ran (s): the force ramp
    re-timed on the sensed contact starts when the contact came."""
    return (ramp_start(rec, ref) - ref.k_switch_force - ref.k_ramp_offset) * ref.dt


def measured_load_cycles(rec: np.ndarray, ref: CycleReference, m: Measuring
                         ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The measured peaks and valleys of the cycle's load cycles, where the controller
    tracked them (:func:`load_shift_s`)."""
    return peaks_and_valleys(load_signal(rec, m, ref), ref, load_shift_s(rec, ref))


def load_cycle_statistics(rec: np.ndarray, ref: CycleReference, m: Measuring,
                          shift_s: float | None = None) -> dict:  # fmt: skip
    """The largest miss of a load cycle's peak and of its valley (% of the target range):
    every peak but the first (the end of the hold, before the first load cycle), and
    those each block's run gives after its settling load cycles. ``shift_s``: how much
    later than ``ref`` says the load cycles ran (default: from the ramp's start)."""
    names = ("peak_err_pct", "valley_err_pct", "load_cycle_peak_n", "load_cycle_valley_n",
             "peak_settled_err_pct", "valley_settled_err_pct",
             "history_damage_err_pct")  # fmt: skip
    if m.targets is None or ref.cycles is None:
        return dict.fromkeys(names, float("nan"))
    if shift_s is None:
        shift_s = load_shift_s(rec, ref)
    load = load_signal(rec, m, ref)
    peaks, valleys = peaks_and_valleys(load, ref, shift_s)
    damage = damage_error_pct(load, ref, shift_s)
    e_peak, e_valley = errors_pct(peaks, valleys, m.targets)
    late_peak, late_valley = settled(m.targets)

    def worst(e: np.ndarray) -> float:
        return float(np.nanmax(np.abs(e))) if np.isfinite(e).any() else float("nan")

    values = (worst(e_peak[1:]), worst(e_valley), np.nanmean(peaks[1:]) + ref.base_n,
              np.nanmean(valleys) + ref.base_n, worst(e_peak[late_peak]),
              worst(e_valley[late_valley]), damage)  # fmt: skip
    return {k: float(v) for k, v in zip(names, values, strict=True)}


def _declared(rec: np.ndarray, ref: CycleReference, m: Measuring) -> dict:
    """The statistics declared with ``spec.statistics.per_cycle``, each given the record's
    columns by name (a plug-in needs nothing of the record's layout)."""
    if not COMPUTED:
        return {}
    columns = {name: rec[:, i] for i, name in enumerate(REC_NAMES)}
    return {name: float(f(columns, ref, m)) for name, f in COMPUTED.items()}
