"""The report's cycles on the same axes: whether the first, the last and the worst differ.

The report draws the paper's three figures (tracking, errors, control) for one cycle, the
worst (:func:`featured_cycle`): the others it names say mostly the same, so they are
overlaid here instead, their errors and commands against the time in the cycle (the
cycles share their references). One figure shows whether the campaign drifted and where;
``fatigue-bench plot RUN --cycle N`` draws the paper's figures of any traced cycle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .cycle_plots import _force_reference
from .plots import _plt, _save


def featured_cycle(cycles: list[int], worst: int, last: int) -> int:
    """The cycle whose paper figures the report draws: the worst one if it was traced,
    else the last, else the first the report names."""
    for c in (worst, last):
        if c in cycles:
            return c
    return cycles[0]


def compare_figure(traces: dict[int, pd.DataFrame], roles: dict[int, str], path: Path,
                   u_max: float) -> Path:  # fmt: skip
    """The position error under position control, the force error (Eq. 7) under force
    control and the command of each cycle of ``traces`` (``roles``: what each is to the
    campaign, for the legend)."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.4), sharex=True)
    for i, (cycle, trace) in enumerate(traces.items()):
        t = trace["t_s"].to_numpy()
        force = trace["mode"].to_numpy() > 0.5
        err_y = (trace["y_meas_m"] - trace["y_d_m"]).to_numpy() * 1e3
        err_f = _force_reference(trace) - trace["force_est_n"].to_numpy()
        style = {"color": f"C{i}", "lw": 0.8, "alpha": 0.85}
        label = f"cycle {cycle} ({roles.get(cycle, 'requested')})"
        axes[0].plot(t, np.where(~force, err_y, np.nan), label=label, **style)
        axes[1].plot(t, np.where(force, err_f, np.nan), **style)
        axes[2].plot(t, trace["u_v"].to_numpy(), **style)
    axes[0].set_ylabel("$y - y_d$ (mm)")
    axes[0].set_title("The report's cycles compared: position error under position control",
                      loc="left")  # fmt: skip
    axes[0].legend(loc="upper right", ncol=min(len(traces), 4))
    axes[1].set_ylabel("$F_d$ - Eq. 7 (N)")
    axes[1].set_title("force error under force control (pressure-estimated force)", loc="left")
    axes[2].set_ylabel("command $u$ (V)")
    axes[2].set_ylim(-1.1 * u_max, 1.1 * u_max)
    axes[2].set_title("servo-valve command", loc="left")
    axes[2].set_xlabel("time in the cycle (s)")
    return _save(fig, path)
