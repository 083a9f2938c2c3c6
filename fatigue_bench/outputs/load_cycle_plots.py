"""The load cycles of a waveform test against their targets: the measured load of the
last traced cycle with each load cycle's peak and valley marked, and the misses of every
peak and valley, in % of the target range (``measure/load_cycles.py`` measures them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..control.record import REC_NAMES
from .plots import _plt, _save


def _record(trace: pd.DataFrame) -> np.ndarray:
    rec = np.full((len(trace), len(REC_NAMES)), np.nan)
    for i, name in enumerate(REC_NAMES):
        if name in trace:
            rec[:, i] = trace[name].to_numpy(dtype=float)
    return rec


def load_cycles_figure(trace: pd.DataFrame, cycle: int, run_dir: Path, path: Path,
                       truth: bool) -> Path:  # fmt: skip
    """The traced ``cycle``'s load cycles (the profile is the run folder's own)."""
    from ..campaign import assembly
    from ..campaign.inputs import load_checked
    from ..measure.load_cycles import errors_pct
    from ..measure.statistics import load_signal, measured_load_cycles, ramp_start

    prof = load_checked(str(run_dir / "profile.yaml"))
    ref, m = assembly.cycle_reference(prof), assembly.measuring(prof, truth)
    rec = _record(trace)
    peaks, valleys = measured_load_cycles(rec, ref, m)
    target = m.targets
    e_peak, e_valley = errors_pct(peaks, valleys, target)
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 6.4), gridspec_kw={"height_ratios": [2, 1]})
    t = trace["t_s"].to_numpy()
    ax.plot(t, trace["f_ref_n"], lw=0.9, color="0.55", label="reference tracked")
    ax.plot(t, load_signal(rec, m, ref), lw=0.8, color="C0", label="load, measured")
    for level, name in ((target.peaks[0], "target peak"), (target.valleys[0], "target valley")):
        ax.axhline(level + ref.base_n, ls="--", lw=0.8, color="C3", label=name)
    late = ramp_start(rec, ref) - ref.k_switch_force - ref.k_ramp_offset  # re-timed on contact
    start = ref.t_cycles_s + late * ref.dt
    ax.set_xlim(start - 0.6, start + target.duration_s + 0.6)
    ax.grid(True, alpha=0.3)
    ax.set_ylabel("load (N)")
    ax.set_title(f"Cycle {cycle}: {target.n} {target.shape} load cycles at "
                 f"{target.frequency_hz:g} Hz", loc="left")  # fmt: skip
    ax.legend(loc="lower right", fontsize=7, ncol=2)
    i = np.arange(len(peaks))
    ax2.plot(i[1:], e_peak[1:], "^-", ms=4, lw=0.8, color="C1", label="peaks")
    ax2.plot(np.arange(len(valleys)) + 0.5, e_valley, "v-", ms=4, lw=0.8, color="C2",
             label="valleys")  # fmt: skip
    ax2.axhline(0.0, color="0.3", lw=0.6)
    lim = prof.acceptance.get("peak_err_pct")
    if lim is not None and lim.max is not None:
        for s in (-1, 1):
            ax2.axhline(s * lim.max, ls="--", lw=0.8, color="C3")
    ax2.set_xlabel("load cycle")
    ax2.set_ylabel("miss (% of range)")
    ax2.legend(loc="best", fontsize=7)
    ax2.grid(True, alpha=0.3)
    return _save(fig, path)
