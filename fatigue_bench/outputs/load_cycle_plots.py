"""The load cycles of a waveform test against their targets: the measured load of the
last traced cycle with each load cycle's target peak and valley marked, and the misses of
every peak and valley, in % of its block's target range, with each block's worst
(``measure/load_cycles.py`` measures them)."""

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
    from ..measure.load_cycles import errors_pct, settled
    from ..measure.statistics import load_signal, measured_load_cycles, ramp_start

    prof = load_checked(str(run_dir / "profile.yaml"))
    ref, m = assembly.cycle_reference(prof, cycle), assembly.measuring(prof, truth, cycle)
    rec = _record(trace)
    peaks, valleys = measured_load_cycles(rec, ref, m)
    target = m.targets
    e_peak, e_valley = errors_pct(peaks, valleys, target)
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 7.0), gridspec_kw={"height_ratios": [2, 1]})
    t = trace["t_s"].to_numpy()
    ax.plot(t, trace["f_ref_n"], lw=0.9, color="0.55", label="reference tracked")
    ax.plot(t, load_signal(rec, m, ref), lw=0.8, color="C0", label="load, measured")
    late = ramp_start(rec, ref) - ref.k_switch_force - ref.k_ramp_offset  # re-timed on contact
    start = ref.t_cycles_s + late * ref.dt
    period = 1.0 / target.frequency_hz
    t_peak = start + np.arange(target.n + 1) * period
    ax.plot(t_peak, target.peaks + ref.base_n, "_", ms=12, mew=1.4, color="C3",
            label="target peaks and valleys")  # fmt: skip
    ax.plot(t_peak[:-1] + period / 2, target.valleys + ref.base_n, "_", ms=12, mew=1.4,
            color="C3")  # fmt: skip
    ax.set_xlim(start - 0.6, start + target.duration_s + 0.6)
    ax.grid(True, alpha=0.3)
    ax.set_ylabel("load (N)")
    blocks = f" in {target.n_blocks} blocks" if target.n_blocks > 1 else ""
    h = prof.references.force.waveform.history
    if h is not None:
        first = (cycle - 1) * h.per_approach % len(h.points_n)
        blocks = (f", turning points {first + 1}-{first + h.per_approach} of a "
                  f"{len(h.points_n)}-point history")  # fmt: skip
    ax.set_title(f"Cycle {cycle}: {target.n} {target.shape} load cycles at "
                 f"{target.frequency_hz:g} Hz{blocks}", loc="left")  # fmt: skip
    ax.legend(loc="lower right", fontsize=7, ncol=3)
    lim = prof.acceptance.get("peak_err_pct") or prof.acceptance.get("peak_settled_err_pct")
    _misses(ax2, target, e_peak, e_valley, settled(target), lim)
    return _save(fig, path)


def _misses(ax, target, e_peak, e_valley, late, lim) -> None:
    """Every peak's and valley's miss, each block's in its own colour, and each block's
    worst, all and once settled."""
    block = target.block
    peak_block = np.r_[block[0], block]  # peak i ends load cycle i - 1
    rows = []
    for b in range(target.n_blocks):
        color = f"C{1 + b % 9}"
        on_p, on_v = peak_block == b, block == b
        on_p[0] = False  # the hold's end
        i = np.flatnonzero(on_p)
        ax.plot(i, e_peak[i], "^", ms=4, color=color)
        iv = np.flatnonzero(on_v)
        ax.plot(iv + 0.5, e_valley[iv], "v", ms=4, color=color)
        worst = [np.nanmax(np.abs(e[sel])) if sel.any() else np.nan
                 for e, sel in ((e_peak, on_p), (e_peak, on_p & late[0]),
                                (e_valley, on_v), (e_valley, on_v & late[1]))]  # fmt: skip
        level = f"{target.peaks[i[0]]:g}-{target.valleys[iv[0]]:g} N" if i.size else ""
        if target.span_n is not None:  # a history's turning points, of its whole range
            rows.append(f"turning points, in % of the history's {target.span_n:g} N range: "
                        f"peaks {worst[0]:.2f} %, valleys {worst[2]:.2f} %")  # fmt: skip
            continue
        rows.append(f"block {b + 1} ({level}): peaks {worst[0]:.2f} %, settled {worst[1]:.2f} %;"
                    f" valleys {worst[2]:.2f} %, settled {worst[3]:.2f} %")  # fmt: skip
    ax.plot(np.arange(1, target.n + 1), e_peak[1:], lw=0.5, color="0.6", zorder=0)
    ax.plot(np.arange(target.n) + 0.5, e_valley, lw=0.5, color="0.75", ls=":", zorder=0)
    ax.axhline(0.0, color="0.3", lw=0.6)
    if lim is not None and lim.max is not None:
        for s in (-1, 1):
            ax.axhline(s * lim.max, ls="--", lw=0.8, color="C3")
    settle = ("" if target.span_n is not None else
              f"; settled: from load cycle {target.settle + 1} of each block's run")  # fmt: skip
    ax.set_title(f"worst miss (^ peaks, v valleys{settle})\n" + "\n".join(rows), loc="left",
                 fontsize=7, family="monospace")  # fmt: skip
    ax.set_xlabel("load cycle")
    ax.set_ylabel("miss (% of range)")
    ax.grid(True, alpha=0.3)
