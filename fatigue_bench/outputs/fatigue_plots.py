"""Figures of a fatigue test: the load-displacement loops of the traced cycles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .plots import _plt, _save


def hysteresis_figure(traces: dict[int, pd.DataFrame], path: Path, load_label: str) -> Path:
    """The load-displacement loops of the traced cycles overlaid, first to last: the
    load against the carriage's measured travel since the cycle's first contact."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    cmap = plt.get_cmap("viridis")
    cycles = sorted(traces)
    for i, c in enumerate(cycles):
        tr = traces[c]
        load = tr["contact_force_n"].to_numpy()
        top = float(np.max(load))
        on = np.flatnonzero(load > 0.005 * top) if top > 0 else np.zeros(0, int)
        if on.size < 2:
            continue
        sl = slice(max(on[0] - 1, 0), on[-1] + 2)
        x = (tr["y_meas_m"].to_numpy()[sl] - tr["y_meas_m"].to_numpy()[on[0]]) * 1e3
        ax.plot(x, load[sl], lw=0.9, color=cmap(i / max(len(cycles) - 1, 1)),
                label=f"cycle {c}")  # fmt: skip
    ax.set_xlabel("travel since first contact (mm, encoder)")
    ax.set_ylabel(f"load (N, {load_label})")
    ax.grid(True, alpha=0.3)
    if len(cycles) <= 12:
        ax.legend(fontsize=7, loc="best")
    else:  # a colour bar for many cycles
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(cycles[0], cycles[-1]))
        fig.colorbar(sm, ax=ax, label="cycle")
    ax.set_title("Load-displacement loops of the traced cycles (first to last)")
    return _save(fig, path)
