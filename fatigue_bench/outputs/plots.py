"""Figures of a run: the campaign's trends, and what every figure shares
(the style, saving); the paper's three figures of a cycle are in :mod:`.cycle_plots`, the
report's cycles compared in :mod:`.cycle_compare`.

matplotlib is imported here only, with the Agg backend (no display needed), and
never inside the hot loop: every figure is drawn from the stored traces and tables.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..spec.statistics import STATISTICS
from .drawing import Job

DPI = 110
#: the simulation's contact force; a bench's figures name what measured it instead
TRUE_CONTACT = "true contact force"

COLORS = {
    "ref": "#222222",
    "meas": "#1f77b4",
    "true": "#d62728",
    "est": "#1f77b4",
    "load": "#2ca02c",
    "switch": "#9467bd",
    "limit": "#d62728",
    "fail": "#d62728",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(
        {
            "font.size": 9,
            "axes.titlesize": 10,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "legend.fontsize": 8,
            "figure.dpi": DPI,
        }
    )
    return plt


def _save(fig, path: Path, top: float = 1.0, laid_out: bool = False) -> Path:
    """Lay ``fig`` out (below ``top``, a share of its height: room for a figure legend;
    ``laid_out``: its margins are set already, :func:`_grid_margins`), write it and close it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not laid_out:
        fig.tight_layout(rect=(0.0, 0.0, 1.0, top))
        # tight_layout leaves a placeholder layout engine behind, and savefig then draws
        # the whole figure once more "for the layout" (its ticks and texts are most of a
        # figure's cost): the layout is done, so no engine
        fig.set_layout_engine(None)
    fig.savefig(path, dpi=DPI)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def _grid_margins(fig, rows: int, title_lines: int) -> None:
    """Margins in inches for a grid of like panels in ``rows``, each with a title above it
    and its tick labels at its left, under a suptitle of ``title_lines``: tight_layout
    would measure every tick label of every panel, twice, more than half of the cost of a
    figure of twelve panels."""
    w, h = fig.get_size_inches()
    top, bottom, gap = 0.3 + 0.19 * title_lines, 0.55, 0.42
    panel = (h - top - bottom - gap * (rows - 1)) / rows
    fig.subplots_adjust(left=0.7 / w, right=1.0 - 0.25 / w, bottom=bottom / h, top=1.0 - top / h,
                        wspace=0.28, hspace=gap / panel)  # fmt: skip


#: statistics drawn against the cycle number: every one of the per-cycle table
TREND_STATS = [name for name in STATISTICS if name != "cycle"]


def _breaks(table: pd.DataFrame, limits: dict) -> np.ndarray:
    """Cycles that break any of ``limits`` (plain ``{"min", "max"}`` dicts), as the verdict
    judges them (a link statistic a simulated run does not have breaks nothing)."""
    from ..campaign.acceptance import breaks
    from ..profile.schema import Limit

    bad = np.zeros(len(table), dtype=bool)
    for name, lim in limits.items():
        if lim.get("min") is not None or lim.get("max") is not None:
            limit = Limit(min=lim.get("min"), max=lim.get("max"))
            part = table["in_contact_part"] if "in_contact_part" in table else None
            bad |= breaks(name, limit, table[name].to_numpy(dtype=float), part)
    return bad


def _limit_lines(ax, lim: dict, horizontal: bool = True) -> None:
    for key in ("min", "max"):
        if lim.get(key) is not None:
            line = ax.axhline if horizontal else ax.axvline
            line(lim[key], color=COLORS["limit"], ls="--", lw=1.0, zorder=1,
                 label=f"limit {key} {lim[key]:g}")  # fmt: skip


def _trend_panel(ax, table: pd.DataFrame, name: str, lim: dict, style: dict) -> None:
    cyc = table["cycle"].to_numpy()
    val = table[name].to_numpy(dtype=float)
    ax.plot(cyc, val, color=COLORS["meas"], zorder=3, **style)  # over its limit line
    if lim and np.nanmax(val) - np.nanmin(val) == 0:  # a flat series on its limit: widen
        ax.set_ylim(val[0] - 1, val[0] + 1) if val[0] == 0 else None
    bad = _breaks(table, {name: lim}) if lim else np.zeros(len(table), dtype=bool)
    if bad.any():
        ax.plot(
            cyc[bad],
            val[bad],
            "x",
            color=COLORS["fail"],
            ms=3.5,
            mew=0.8,
            label=f"{int(bad.sum())} cycles fail",
        )
    _limit_lines(ax, lim)
    ax.set_title(f"{name} ({STATISTICS[name].unit})", loc="left")
    ax.ticklabel_format(axis="y", useOffset=False)
    if lim:
        ax.legend(loc="best", fontsize=7)


#: the load on the structure: in the main trends whether judged or not
LOAD_TRENDS = ("load_mae_n", "load_max_err_n", "contact_peak_n", "force_peak_n")
#: the fatigue quantities, in a figure of their own
FATIGUE_TRENDS = ("load_mean_n", "load_amplitude_n", "load_r_ratio", "loop_energy_mj",
                  "stiffness_n_mm", "stiffness_ratio", "damage", "miner_damage")  # fmt: skip


def trend_groups(table: pd.DataFrame, limits: dict) -> tuple[list[str], list[str]]:
    """The statistics of the main trends figure (those the profile judges, and the load
    on the structure) and of the secondary one (the rest that vary). A statistic this
    run cannot have (link timing offline, a rigid wall's stiffness) is all NaN, a flat
    one (no damage, say) says nothing: neither is drawn."""

    def varies(name: str) -> bool:
        val = table[name].to_numpy(dtype=float)
        val = val[np.isfinite(val)]
        return val.size > 0 and (val.size == 1 or float(np.ptp(val)) > 0 or name in limits)

    shown = [s for s in TREND_STATS if s in table and varies(s)]
    main = [s for s in shown if s in limits or s in LOAD_TRENDS]
    return main, [s for s in shown if s not in main and s not in FATIGUE_TRENDS]


def fatigue_group(table: pd.DataFrame, main: list[str]) -> list[str]:
    """The fatigue quantities of the fatigue figure: those that vary and are not in the
    main figure (``main``, of :func:`trend_groups`) already."""
    return [s for s in FATIGUE_TRENDS if s in table and s not in main
            and np.isfinite(table[s].to_numpy(dtype=float)).any()
            and np.nanmax(table[s]) != np.nanmin(table[s])]  # fmt: skip


def trends_figure(table: pd.DataFrame, limits: dict, path: Path,
                  stats: list[str] | None = None, title: str = "") -> Path:  # fmt: skip
    """Statistics against the cycle number, with their limits (``stats``: all that the run
    has)."""
    plt = _plt()
    if stats is None:
        stats = [s for s in TREND_STATS if s in table and table[s].notna().any()]
    ncol = 3 if len(stats) > 4 else 2
    nrow = int(np.ceil(len(stats) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(11, 2.3 * nrow), sharex=True, squeeze=False)
    style = {"lw": 0.8} if len(table) > 60 else {"lw": 0.8, "marker": "o", "ms": 2.5}
    from matplotlib.ticker import MaxNLocator

    for ax, name in zip(axes.ravel(), stats, strict=False):
        _trend_panel(ax, table, name, limits.get(name, {}), style)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # cycles are whole
    for ax in axes.ravel()[len(stats) :]:
        ax.set_visible(False)
    for col in range(ncol):  # the lowest panel of each column carries the cycle axis
        shown = [ax for ax in axes[:, col] if ax.get_visible()]
        if shown:
            shown[-1].xaxis.set_tick_params(labelbottom=True)
            shown[-1].set_xlabel("cycle")
    n_bad = int(_breaks(table, limits).sum())
    verdict = f"{n_bad} of {len(table)} cycles fail a limit" if n_bad else "every cycle passes"
    fig.suptitle(
        f"{title or 'Per-cycle statistics against the cycle number'}: {verdict}\n(red "
        "dashes: acceptance limits; crosses: the cycles that break that limit)",
        y=1.0 - 0.08 / fig.get_size_inches()[1],
    )
    _grid_margins(fig, nrow, 2)
    return _save(fig, path, laid_out=True)


def campaign_jobs(table: pd.DataFrame, limits: dict, out_dir: Path) -> dict[str, Job]:
    """The jobs (:mod:`.drawing`) that draw the campaign's trends;
    ``limits`` maps a statistic to ``{"min": ..., "max": ...}`` (plain dicts)."""
    main, more = trend_groups(table, limits)
    jobs: dict[str, Job] = {
        "trends": (trends_figure, (table, limits, out_dir / "campaign-trends.png", main,
                                   "What the profile judges, and the load on the structure")),
    }  # fmt: skip
    fatigue = fatigue_group(table, main)
    if fatigue:
        jobs["fatigue"] = (trends_figure, (table, limits, out_dir / "campaign-fatigue.png",
                                           fatigue, "Fatigue quantities per cycle"))  # fmt: skip
    if more:
        jobs["trends-more"] = (trends_figure, (table, limits,
                                               out_dir / "campaign-trends-more.png", more,
                                               "The other per-cycle statistics"))  # fmt: skip
    return jobs


def comparison_figure(tables: dict[str, pd.DataFrame], out_dir: Path) -> Path:
    """Trends of several runs overlaid, one line per run."""
    plt = _plt()
    stats = [s for s in TREND_STATS if all(s in t for t in tables.values())][:9]
    fig, axes = plt.subplots(3, 3, figsize=(11, 7), sharex=True)
    for ax, name in zip(axes.ravel(), stats, strict=False):
        for label, table in tables.items():
            ax.plot(table["cycle"], table[name], lw=0.9, label=label)
        ax.set_title(f"{name} ({STATISTICS[name].unit})", loc="left")
    axes.ravel()[0].legend(loc="best", fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("cycle")
    fig.suptitle("Runs compared: per-cycle statistics against the cycle number", y=1.0)
    return _save(fig, out_dir / "comparison-trends.png")
