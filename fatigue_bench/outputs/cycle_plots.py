"""The paper's three figures of one cycle (its Fig. 5-7: tracking, errors, control), drawn
from a stored trace.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .drawing import Job
from .marks import mark_largest, off_scale
from .plots import COLORS, TRUE_CONTACT, _plt, _save


def _force_reference(trace: pd.DataFrame) -> np.ndarray:
    """The force reference the controller tracked (re-timed at the contact by a soft
    landing), or the cycle's own for a trace written before it was recorded."""
    col = "f_ref_n" if "f_ref_n" in trace else "f_d_n"
    return trace[col].to_numpy()


def _switches(trace: pd.DataFrame) -> list[float]:
    mode = trace["mode"].to_numpy()
    k = np.flatnonzero(np.diff(mode) != 0) + 1
    return trace["t_s"].to_numpy()[k].tolist()


def _mark_switches(ax, switches: list[float], label: bool = False) -> None:
    for i, t in enumerate(switches):
        ax.axvline(
            t, color=COLORS["switch"], lw=0.9, ls="--", label="switch" if label and i == 0 else None
        )


def _draw_tracking(ax1, ax2, trace: pd.DataFrame, cycle: int, contact: str = TRUE_CONTACT) -> None:
    t = trace["t_s"].to_numpy()
    sw = _switches(trace)
    force = trace["mode"].to_numpy() > 0.5
    ax1.plot(t, trace["y_d_m"] * 1e3, color=COLORS["ref"], lw=1.2, label="desired $y_d$")
    ax1.plot(
        t, trace["y_meas_m"] * 1e3, color=COLORS["meas"], lw=0.9, label="measured $y$", alpha=0.85
    )
    _mark_switches(ax1, sw, label=True)
    ax1.set_ylabel("position (mm)")
    ax1.set_title(f"Cycle {cycle}: position and force tracking (paper Fig. 5)")
    ax1.legend(loc="lower center", ncol=3)
    fd = _force_reference(trace)
    ax2.plot(t, np.where(force, fd, np.nan), color=COLORS["ref"], lw=1.2, label="desired $F_d$")
    ax2.plot(
        t,
        np.where(force, trace["force_est_n"], np.nan),
        color=COLORS["est"],
        lw=0.7,
        label="estimated from pressures (Eq. 7)",
    )
    ax2.plot(t, trace["contact_force_n"], color=COLORS["true"], lw=0.8, label=contact)
    _mark_switches(ax2, sw)
    top = max(float(np.nanmax(fd)) * 1.6, 50.0)
    peak = float(trace["contact_peak_in_period_n"].max())
    if peak > top:
        k = int(trace["contact_peak_in_period_n"].to_numpy().argmax())
        ax2.annotate(
            f"impact peak {peak:.0f} N (off scale)",
            xy=(t[k], top * 0.97),
            xytext=(6, 0),
            textcoords="offset points",
            ha="left",
            va="top",
            fontsize=8,
            color=COLORS["true"],
        )
    ax2.set_ylim(-0.15 * top, top)
    ax2.set_ylabel("force (N)")
    ax2.legend(loc="upper right")


def _draw_errors(ax1, ax2, trace: pd.DataFrame, cycle: int, contact: str = TRUE_CONTACT) -> None:
    t = trace["t_s"].to_numpy()
    sw = _switches(trace)
    force = trace["mode"].to_numpy() > 0.5
    fd = _force_reference(trace)
    err_y = (trace["y_meas_m"] - trace["y_d_m"]).to_numpy() * 1e3
    ax1.plot(t, np.where(~force, err_y, np.nan), color=COLORS["meas"], lw=0.8)
    _mark_switches(ax1, sw, label=True)
    ax1.set_ylabel("$y - y_d$ (mm)")
    ax1.set_title(
        f"Cycle {cycle}: tracking errors (paper Fig. 6): position under position "
        "control, force under force control"
    )
    true_err = np.where(force, fd - trace["contact_force_n"], np.nan)
    ax2.plot(
        t,
        np.where(force, fd - trace["force_est_n"], np.nan),
        color=COLORS["est"],
        lw=0.7,
        label="$F_d$ - estimated (Eq. 7)",
    )
    ax2.plot(t, true_err, color=COLORS["true"], lw=0.8, label=f"$F_d$ - {contact}")
    _mark_switches(ax2, sw)
    low, high = min(-30.0, float(np.nanpercentile(true_err, 1)) * 1.2), 60.0
    ax2.set_ylim(low, high)
    off_scale(ax2, t, true_err, low, high, COLORS["true"])
    mark_largest(ax1, t, np.where(~force, err_y, np.nan), "mm", COLORS["fail"])
    if force.all():  # a window of a test in contact: no position control in it
        ax1.text(0.5, 0.5, "no position control in this cycle (a window of a test in "
                 "contact)", transform=ax1.transAxes, ha="center", color="0.4")  # fmt: skip
    else:
        ax1.legend(loc="upper right")
    mark_largest(ax2, t, np.where(force, fd - trace["force_est_n"], np.nan), "N", COLORS["fail"])
    ax2.set_ylabel("force error (N)")
    ax2.legend(loc="upper right")


def _draw_control(ax, trace: pd.DataFrame, cycle: int, u_max: float) -> None:
    t = trace["t_s"].to_numpy()
    force = trace["mode"].to_numpy() > 0.5
    ax.fill_between(
        t, -u_max, u_max, where=force, color="#f3e9f7", step="mid", label="force control"
    )
    ax.plot(t, trace["u_v"], color=COLORS["meas"], lw=0.7, label="command $u$")
    ax.axhline(u_max, color=COLORS["limit"], lw=0.8, ls=":", label=f"saturation ±{u_max:g} V")
    ax.axhline(-u_max, color=COLORS["limit"], lw=0.8, ls=":")
    _mark_switches(ax, _switches(trace))
    ax.set_ylim(-1.1 * u_max, 1.1 * u_max)
    ax.set_ylabel("servo-valve voltage (V)")
    ax.set_title(f"Cycle {cycle}: control signal (paper Fig. 7)")
    ax.legend(loc="lower left", ncol=3)


CYCLE_FIGURES = ("tracking", "errors", "control")


def cycle_figure(
    kind: str, trace: pd.DataFrame, cycle: int, path: Path, u_max: float,
    contact: str = TRUE_CONTACT,
) -> Path:  # fmt: skip
    """One of the paper's Fig. 5-7 for one cycle as a PNG: ``kind`` is ``tracking``,
    ``errors`` or ``control`` (:data:`CYCLE_FIGURES`).

    ``contact`` names the contact-force signal: the simulation's truth, or on a real
    bench what measures it (the load cell)."""
    plt = _plt()
    if kind == "control":
        fig, ax = plt.subplots(figsize=(8, 3.2))
        _draw_control(ax, trace, cycle, u_max)
    else:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True)
        draw = _draw_tracking if kind == "tracking" else _draw_errors
        draw(ax1, ax2, trace, cycle, contact)
        ax = ax2
    ax.set_xlabel("time in the cycle (s)")
    return _save(fig, path)


def cycle_jobs(
    trace: pd.DataFrame, cycle: int, out_dir: Path, u_max: float, contact: str = TRUE_CONTACT
) -> dict[str, Job]:
    """The jobs (:mod:`.drawing`) that draw the paper's three figures of one cycle."""
    name = f"cycle-{cycle:06d}"
    return {kind: (cycle_figure, (kind, trace, cycle, out_dir / f"{name}-{kind}.png", u_max,
                                  contact)) for kind in CYCLE_FIGURES}  # fmt: skip


def cycle_overview(
    trace: pd.DataFrame, cycle: int, path: Path, u_max: float, contact: str = TRUE_CONTACT
) -> Path:
    """All three of the paper's figures for one cycle in one tall PNG (``fatigue-bench plot``)."""
    plt = _plt()
    fig, axes = plt.subplots(
        5, 1, figsize=(8, 13), sharex=True, gridspec_kw={"height_ratios": [1, 1, 1, 1, 0.9]}
    )
    _draw_tracking(axes[0], axes[1], trace, cycle, contact)
    _draw_errors(axes[2], axes[3], trace, cycle, contact)
    _draw_control(axes[4], trace, cycle, u_max)
    axes[4].set_xlabel("time in the cycle (s)")
    return _save(fig, path)
