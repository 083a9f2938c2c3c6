"""The identification's report: what was found against the card, with its interval, and
the held-out move measured against the model (the identified card's, and the card's)."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from ..control.record import K
from ..identify.run import Identification
from .page import _img, _page

TRACES = (
    (K.y_meas_m, 1e3, "model - measured\nposition (mm)"),
    (K.p_p_meas_pa, 1e-5, "p_P (bar)"),
    (K.p_n_meas_pa, 1e-5, "p_N (bar)"),
)
STYLE = {"measured": ("k", 1.6), "identified": ("tab:blue", 1.0), "card": ("tab:red", 0.8)}


def validation_figure(found: Identification, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traces = found.validation["traces"]
    fig, axes = plt.subplots(len(TRACES), len(traces), figsize=(11, 7.5), sharex="col",
                             squeeze=False)  # fmt: skip
    for j, (segment, runs) in enumerate(traces.items()):
        t = np.arange(len(runs["measured"])) * found.experiment.dt
        for i, (col, scale, label) in enumerate(TRACES):
            ax = axes[i, j]
            for name, rec in runs.items():
                color, width = STYLE[name]
                y = rec[:, col] * scale
                if i == 0:  # the moves overlay at this scale: their difference
                    y = y - runs["measured"][:, col] * scale
                ax.plot(t, y, color=color, lw=width, label=name)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0, j].set_title(segment, fontsize=10)
        axes[-1, j].set_xlabel("time in the move (s)")
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle("Held-out moves: the bench measured against the model in closed loop")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def experiment_figure(found: Identification, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ex, rec = found.experiment, found.record
    t = np.arange(ex.n) * ex.dt
    fig, axes = plt.subplots(3, 1, figsize=(11, 6.5), sharex=True)
    axes[0].plot(t, rec[:, K.y_meas_m] * 1e3, lw=0.8)
    axes[0].set_ylabel("position (mm)")
    axes[1].plot(t, rec[:, K.p_p_meas_pa] * 1e-5, lw=0.6, label="p_P")
    axes[1].plot(t, rec[:, K.p_n_meas_pa] * 1e-5, lw=0.6, label="p_N")
    axes[1].set_ylabel("pressure (bar)")
    axes[1].legend(loc="upper left", fontsize=8)
    axes[2].plot(t, rec[:, K.load_meas_n], lw=0.8)
    axes[2].set_ylabel("load cell (N)")
    axes[2].set_xlabel("bench time (s)")
    for seg in ex.segments:
        for ax in axes:
            ax.axvline(seg.start * ex.dt, color="0.8", lw=0.5)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"The identification experiment ({ex.duration_s:.0f} s of bench time)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _g(x: float) -> str:
    return f"{x:.5g}"


def _rows(found: Identification) -> str:
    out = []
    for e in found.fit.estimates:
        change = (e.estimate - e.prior) / e.prior if e.prior else 0.0
        interval = f"{_g(e.low)} .. {_g(e.high)}" if e.identifiable else "-"
        verdict = "identified" if e.identifiable else html.escape(e.note)
        out.append(
            f"<tr><td><code>{e.parameter.key}</code></td><td>{e.parameter.unit}</td>"
            f"<td>{_g(e.prior)}</td><td>{_g(e.estimate)}</td><td>{interval}</td>"
            f"<td>{change:+.1%}</td><td>{verdict}</td></tr>"
        )
    return "".join(out)


def write_report(found: Identification, out: Path) -> Path:
    fig_dir = out / "figures"
    fig_dir.mkdir(exist_ok=True)
    exp = experiment_figure(found, fig_dir / "experiment.png")
    val = validation_figure(found, fig_dir / "validation.png")
    err = found.validation["errors"]
    val_rows = "".join(
        f"<tr><td>{name}</td><td>{e['position_mm']:.3g}</td><td>{e['pressure_kpa']:.3g}</td></tr>"
        for name, e in err.items()
    )
    fit = found.fit
    verdict = "The fit converged." if fit.converged else f"The fit did not converge: {fit.message}."
    rms = ", ".join(f"{k} {v:.3g}" for k, v in fit.residuals.items() if np.isfinite(v))
    body = (
        f"<h1>Identification of {html.escape(found.profile.name)}</h1>"
        f"<p>{found.plant} bench, {found.experiment.duration_s:.0f} s of experiment. "
        f"{verdict} Residuals (RMS): {rms}.</p>"
        "<h2>The parameters</h2><p>Each estimate with its 95 % interval (delete-one-part "
        "jackknife over the experiment's moves, or tenths of the press). A parameter the data "
        "cannot identify keeps the card's value.</p><table><tr><th>bench key</th><th>unit</th>"
        "<th>card</th><th>estimate</th><th>95 % interval</th><th>change</th><th></th></tr>"
        f"{_rows(found)}</table>"
        "<h2>Validation on the held-out moves</h2><p>RMS difference between the bench's record "
        "and the model's, each in closed loop under the same controller, from the state the "
        "sensors gave at the move's start.</p><table><tr><th>model</th><th>position (mm)</th>"
        f"<th>pressures (kPa)</th></tr>{val_rows}</table>"
        f"{_img(val, 'held-out moves, measured against modelled')}"
        "<h2>The experiment</h2>"
        f"{_img(exp, 'the identification experiment')}"
    )
    path = out / "report.html"
    path.write_text(_page(f"identification: {found.profile.name}", body))
    return path
