"""The report of a sweep: every variant in a table, the statistics against each varied key."""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..profile.loader import unit_of
from ..spec.statistics import STATISTICS
from ..store.rundir import RunFolder
from . import plots
from .page import _img, _page, wrappable

#: per varied key, these are drawn against it (the metric of interest first)
SWEEP_STATS = [
    "force_max_err_n_max",
    "force_mae_n_mean",
    "pos_mae_mm_mean",
    "static_err_fwd_mm_mean",
    "switch_du_v_max",
    "contact_peak_n_max",
    "impact_speed_mm_s_mean",
    "u_max_v_max",
    "failing_cycles",
]


def _unit(col: str) -> str:
    for stat, info in STATISTICS.items():
        unit = info.unit
        if col.startswith(stat + "_"):
            return unit
    return "cycles" if col == "failing_cycles" else ""


def variant_limits(sweep_dir: Path) -> dict[str, dict]:
    """The acceptance limits of the sweep's variants (those of its first variant's
    resolved profile: a sweep varies settings, not limits, unless it says so)."""
    for variant in sorted(p for p in (sweep_dir / "variants").glob("*") if p.is_dir())[:1]:
        limits = RunFolder.open(variant).read_limits()
        return {k: {"min": v.min, "max": v.max} for k, v in limits.items()}
    return {}


def _limit_line(ax, col: str, limits: dict) -> None:
    """The per-cycle limit of the statistic a column aggregates (a column's largest
    value must stay below a max; its smallest above a min)."""
    stat, _, agg = col.rpartition("_")
    lim = limits.get(stat) or {}
    for bound in ("max", "min"):
        if lim.get(bound) is not None and (agg == bound or agg == "mean"):
            ax.axhline(lim[bound], color=plots.COLORS["limit"], ls="--", lw=0.9, zorder=1,
                       label=f"per-cycle limit {bound} {lim[bound]:g}")  # fmt: skip


def _one_legend(fig, axes, group_names: set[str], height: float) -> float:
    """One legend for the figure (the groups are the same in every panel); a panel's own
    legend keeps what is its own (its limits, the best variant). The share of the
    figure's height left for the panels."""
    seen: dict = {}
    for ax in axes:
        own = []
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab in group_names:
                seen.setdefault(lab, h)
            else:
                own.append((h, lab))
        if own:
            ax.legend(*zip(*own, strict=True), fontsize=6, loc="best")
    rows = int(np.ceil(len(seen) / 3))
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="upper center", fontsize=8,
                   ncol=min(len(seen), 3), bbox_to_anchor=(0.5, 1.0 - 0.3 / height),
                   frameon=False)  # fmt: skip
    return 1.0 - (0.35 + 0.22 * rows) / height


def sweep_figure(table: pd.DataFrame, key: str, metric: str, out: Path,
                 limits: dict | None = None, grid: list[str] | None = None,
                 scatter: bool = False) -> Path:  # fmt: skip
    """Every statistic against ``key``, one line per value of the other ``grid`` keys
    (default: every varied key); variants drawn at random around a grid point (a
    dispersion) are points, and the line joins their means. A dispersed ``key``
    (``scatter``) gives a cloud of points per group: each variant drew its own value."""
    plt = plots._plt()
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    cols = [metric] + [c for c in SWEEP_STATS if c != metric and c in table]
    ok = table[table["status"].isin(["completed", "failed-acceptance"])]
    ncol = 3
    nrow = int(np.ceil(len(cols) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(11, 2.6 * nrow), squeeze=False)
    grid = [k for k in ok.columns if "." in k] if grid is None else grid
    others = [k for k in grid if k != key and k in ok]
    group_names: set[str] = set()
    numeric = pd.api.types.is_numeric_dtype(ok[key])
    for ax, col in zip(axes.ravel(), cols, strict=False):
        groups = ok.groupby(others) if others else [((), ok)]
        for i, (label, g) in enumerate(groups):
            g = g.sort_values(key)
            name = ", ".join(
                f"{o}={v:g}" if isinstance(v, float) else f"{o}={v}"
                for o, v in zip(others, np.atleast_1d(label), strict=False)
            )
            group_names.add(name)
            means = g.groupby(key, sort=True)[col].mean()
            if scatter:
                ax.plot(g[key], g[col], "o", ms=3, alpha=0.6, color=f"C{i % 10}",
                        label=name or None)  # fmt: skip
            elif len(means) < len(g):  # several samples a point: the points, and their means
                ax.plot(g[key], g[col], "o", ms=3, alpha=0.5, color=f"C{i % 10}")
                ax.plot(means.index, means.to_numpy(), marker="o", ms=3.5, lw=1.0,
                        color=f"C{i % 10}", label=name or None)  # fmt: skip
            else:
                ax.plot(g[key], g[col], marker="o", ms=3.5, lw=1.0, label=name or None)
        passing = ok[ok["status"] == "completed"]
        if col == metric and not scatter and len(passing) and passing[col].notna().any():
            best = passing.loc[passing[col].idxmin()]
            at = f"{best[key]:.6g}" if numeric else str(best[key])
            ax.axvline(best[key], color=plots.COLORS["switch"], ls="--", lw=0.9,
                       label=f"best passing at {at}")  # fmt: skip
        _limit_line(ax, col, limits or {})
        ax.set_title(
            f"{col} ({_unit(col)})", loc="left", fontweight="bold" if col == metric else "normal"
        )
        unit = unit_of(key.rsplit(".", 1)[-1])
        ax.set_xlabel(f"{key} ({unit})" if unit else key)
        if numeric:  # a named choice (a release, a strategy) is a category axis
            ax.xaxis.set_major_locator(MaxNLocator(nbins=4))  # long values: few ticks
            ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:.6g}"))
    for ax in axes.ravel()[len(cols) :]:
        ax.set_visible(False)
    top = _one_legend(fig, axes.ravel()[: len(cols)], group_names, 2.6 * nrow)
    fig.suptitle(f"Sweep: statistics of every variant against {key}", y=0.999)
    return plots._save(fig, out, top)


def value_text(v) -> str:
    """A varied key's value as the sweep prints it (6 significant digits)."""
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _best_line(table: pd.DataFrame, keys: list[str], metric: str) -> str:
    """The passing variant with the smallest ``metric``, or that none passes."""
    if metric not in table:
        return ""
    passing = table[table["status"] == "completed"]
    m = html.escape(metric)
    if not len(passing) or not passing[metric].notna().any():
        ran = table[table["status"] == "failed-acceptance"]
        return f"<p><b>No variant passes acceptance</b> ({len(ran)} ran and failed it).</p>"
    b = passing.loc[passing[metric].idxmin()]
    at = ", ".join(f"{html.escape(k)} = {html.escape(value_text(b[k]))}" for k in keys)
    return f"<p><b>Best passing variant, smallest {m}:</b> {b[metric]:.4g} at {at} ({b['id']}).</p>"


#: what a robustness summary shows of each arm (a profile, a design): the distribution
ARM_STATS = ("pos_mae_mm_max", "force_max_err_n_max", "load_mae_n_max", "force_peak_n_max",
             "u_sat_frac_max", "u_gov_frac_max", "failing_cycles")  # fmt: skip


def _cannot_follow(table: pd.DataFrame, arms: list[str]) -> pd.Series:
    """Per variant: is its plant one that cannot follow the moves? Found before the run, on
    the card its controller was designed on; where the sweep has an identified design, the
    identified card speaks for the plant in every design (the nominal card knows nothing
    of it)."""
    if "follows" not in table or "draw" not in table or table["draw"].isna().all():
        return pd.Series(False, index=table.index)
    judge = table[table["design"] == "identified"] if "design" in arms else table
    by = ["draw", "profile"] if "profile" in arms else ["draw"]
    bad = judge[judge["follows"] == False].groupby(by).size()  # noqa: E712 (NaN: unknown)
    return pd.Series(table.set_index(by).index.isin(bad.index), index=table.index)


def arm_keys(table: pd.DataFrame) -> list[str]:
    """The keys that make a sweep's arms: ``profile`` and ``design`` where varied, then
    every varied profile key whose values are names (a release, a strategy), not numbers."""
    from ..sweep.values import ARMS

    named = [k for k in table.columns if "." in k and not k.startswith("plant.")
             and not pd.api.types.is_numeric_dtype(table[k])
             and table[k].nunique() > 1]  # fmt: skip
    return [k for k in ARMS if k in table] + named


def arm_summary(table: pd.DataFrame) -> list[dict]:
    """Per arm of a sweep (each profile, design and named choice varied), over its
    variants: how many, how many ran, how many pass their limits (the share of those that
    ran on plants that can follow the moves), the plants that cannot (counted apart, and
    how they fared), the variants that could not run and why, and the median, 95th
    percentile and largest of each statistic (of the plants that can follow)."""
    arms = arm_keys(table)
    if not arms:
        return []
    apart = _cannot_follow(table, arms)
    out = []
    for label, g in table.groupby(arms, sort=False):
        done = g[g["status"].isin(["completed", "failed-acceptance"])]
        ran = done[~apart[done.index]]
        cannot = done[apart[done.index]]
        passed = int((ran["status"] == "completed").sum())
        reasons = g[~g.index.isin(done.index)]["reason"].astype(str).str.slice(0, 160)
        stats = {}
        for col in ARM_STATS:
            if col in ran and ran[col].notna().any():
                v = ran[col].dropna().to_numpy(dtype=float)
                stats[col] = (float(np.median(v)), float(np.percentile(v, 95)), float(v.max()))
        out.append({
            "arm": dict(zip(arms, np.atleast_1d(label), strict=False)),
            "variants": len(g),
            "ran": len(ran),
            "passed": passed,
            "share": passed / len(ran) if len(ran) else float("nan"),
            "cannot_follow": len(cannot),
            "cannot_follow_passed": int((cannot["status"] == "completed").sum()),
            "not_run": reasons.value_counts().to_dict(),
            "stats": stats,
        })  # fmt: skip
    return out


def arm_text(a: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in a["arm"].items())


def _arms_section(table: pd.DataFrame) -> str:
    summary = arm_summary(table)
    if not summary:
        return ""
    cols = [c for c in ARM_STATS if any(c in a["stats"] for a in summary)]
    head = "".join(f"<th>{wrappable(c)}<br>median / p95 / max</th>" for c in cols)
    rows = []
    for a in summary:
        cells = "".join(
            "<td>"
            + (" / ".join(f"{x:.3g}" for x in a["stats"][c]) if c in a["stats"] else "")
            + "</td>"
            for c in cols
        )
        cannot = a["cannot_follow"]
        rows.append(
            f"<tr><td>{html.escape(arm_text(a))}</td><td>{a['passed']} of {a['ran']} "
            f"({a['share']:.0%})</td><td>{cannot}"
            + (f" ({a['cannot_follow_passed']} passed anyway)" if cannot else "")
            + f"</td><td>{a['variants'] - a['ran'] - cannot}</td>{cells}</tr>"
        )
    why = "".join(
        f"<li>{html.escape(arm_text(a))}: {n} x {html.escape(r)}</li>"
        for a in summary for r, n in a["not_run"].items()
    )  # fmt: skip
    return (
        "<h2>Each profile and design over the drawn plants</h2><p>The share of the variants "
        "that ran on a plant that can follow the moves and met every acceptance limit. A "
        "plant that cannot (its valve would saturate whatever the design, found before the "
        "run on the identified card, or on the card where nothing was identified) is counted "
        "apart, run all the same; variants that could not run are counted apart with their "
        "reason.</p><div class='scroll'><table><tr><th>arm</th><th>pass</th>"
        f"<th>cannot follow</th><th>not run</th>{head}</tr>{''.join(rows)}</table></div>"
        + (f"<ul>{why}</ul>" if why else "")
    )


def sweep_sn_study(sweep_dir: Path, table: pd.DataFrame):
    """The S-N study of a sweep's specimens (None: the sweep is not one)."""
    from ..fatigue.sn_study import sn_study
    from ..sweep.runs import read_spec

    return sn_study(table, read_spec(sweep_dir).base)


def _sn_section(sweep_dir: Path, table: pd.DataFrame, base: dict) -> str:
    from ..fatigue.sn_study import sn_study
    from .sn_report import fit_table_html, sn_figure

    study = sn_study(table, base)
    if study is None:
        return ""
    # the study's record: each fit's method, at which R and correction, on which specimens
    (sweep_dir / "sn-study.json").write_text(json.dumps(study.record(), indent=1) + "\n")
    fig = sn_figure(study, sweep_dir / "figures" / "sn-curve.png")
    return ("<h2>S-N curve</h2>" + fit_table_html(study)
            + _img(fig, "S-N curve: failures, run-outs, both fits and their bands"))  # fmt: skip


def _figures(sweep_dir: Path, table: pd.DataFrame, spec, limits, metric: str) -> list[Path]:
    """The statistics against each varied and each dispersed key: a line (or a cloud)
    per grid point and arm; a dispersed key never makes a group."""
    from ..sweep.values import ARMS

    varied = [k for k in spec.vary if k in table and k not in ARMS]
    dispersed = [k for k in spec.disperse if k in table and k not in varied]
    groups = varied + [k for k in ARMS if k in table]
    out = sweep_dir / "figures"
    return [
        sweep_figure(table, k, metric, out / f"sweep-{k}.png", limits, groups, k in dispersed)
        for k in varied + dispersed
        if table[k].nunique() > 1
    ]


def build_sweep_report(sweep_dir: Path, table: pd.DataFrame, keys: list[str], metric: str) -> Path:
    from ..sweep.runs import read_spec

    spec = read_spec(sweep_dir)
    limits = variant_limits(sweep_dir)
    figs = _figures(sweep_dir, table, spec, limits, metric)
    first = [c for c in (metric, "failing_cycles") if c in table]  # what the sweep is for
    shown = [
        "id",
        *keys,
        "status",
        *first,
        *[c for c in SWEEP_STATS if c in table and c not in first],
        "completed_cycles",
    ]
    head = "".join(f"<th>{wrappable(c)}</th>" for c in shown)
    rows = []
    for _, r in table.iterrows():
        cells = []
        for c in shown:
            v = r.get(c)
            text = (
                (f"{v:.6g}" if c in keys else f"{v:.4g}")
                if isinstance(v, float) and not np.isnan(v)
                else ("" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v))
            )
            cells.append(f"<td>{html.escape(text)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    bad = table[~table["status"].isin(["completed", "failed-acceptance"])]
    notes = "".join(
        f"<li>{html.escape(str(r['id']))}: {html.escape(str(r['status']))} - "
        f"{html.escape(str(r['reason']))}</li>"
        for _, r in bad.iterrows()
    )
    best = _best_line(table, keys, metric)
    body = (
        f"<h1>fatigue-bench sweep: {len(table)} variants</h1>{best}"
        + _arms_section(table)
        + _sn_section(sweep_dir, table, spec.base)
        + (f"<h2>Variants that did not run</h2><ul>{notes}</ul>" if notes else "")
        + "<h2>All variants</h2><div class='scroll'><table><tr>"
        + head
        + "</tr>"
        + "".join(rows)
        + "</table></div>"
        + "".join(_img(f, f"Statistics against {f.stem[6:]}") for f in figs)
    )
    page = sweep_dir / "report.html"
    page.write_text(_page("fatigue-bench sweep", body))
    return page
