"""The S-N part of a sweep's report: each specimen's life at its load, the curve fitted
two ways (ASTM E739 and maximum likelihood with run-outs), the S-N plot, the fit table.

A variant is a specimen when its test ended by its failure, as a run-out, or (on a
specimen) at the planned count: a life known to be longer, censored like a run-out. Its
amplitude is the mean over its cycles of the measured load amplitude (a stress in MPa
when the profile gives the specimen's area), its life the cycle its test ended at.
Where the base profile's specimen follows the simulation's damage law, the law's own
median curve is drawn too: the truth a fit should find.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..fatigue.sn_fit import SNFit, fit_e739, fit_mle
from ..plant.specimen import cycles_to_failure
from . import plots


@dataclass
class SNStudy:
    amplitude: np.ndarray
    life: np.ndarray
    failed: np.ndarray
    unit: str  # "MPa" or "N"
    fits: list[SNFit]
    truth: tuple[float, float] | None  # (C, m) of N = C S^-m, the damage law's median
    why_no_fit: str = ""

    def true_life(self, amplitude) -> np.ndarray:
        c, m = self.truth
        return c * np.asarray(amplitude, float) ** -m


def _truth(base: dict, stress: bool, r_ratio: float) -> tuple[float, float] | None:
    """The damage law's median S-N curve ``(C, m)`` in amplitudes, for a load that
    returns to zero each cycle (R = 0: the peak is twice the amplitude)."""
    d = base.get("bench", {}).get("structure", {})
    law = d.get("damage", {})
    if d.get("kind") != "specimen" or not law.get("enabled") or abs(r_ratio) > 0.05:
        return None
    m = float(law["exponent"])
    life_at_1 = cycles_to_failure(2.0, float(law["reference_force_n"]),
                                  float(law["reference_cycles"]), m,
                                  1.0 - float(law["failure_stiffness_ratio"]))  # fmt: skip
    c = life_at_1  # N(S = 1 N) = C
    if stress:  # S in MPa: F = S x area
        c *= float(base["specimen"]["area_mm2"]) ** -m
    return c, m


def sn_study(table: pd.DataFrame, base: dict) -> SNStudy | None:
    """The specimens of a sweep table and their fits (None: the sweep is no S-N study)."""
    if "end" not in table:
        return None
    ended = ["specimen-failure", "run-out"]
    structure = base.get("bench", {}).get("structure", {})
    if structure.get("kind") == "specimen":
        ended.append("completed")  # stopped at the planned count, short of a run-out: censored
    rows = table[table["end"].isin(ended)]
    ageing = structure.get("damage", {}).get("enabled")
    if rows.empty or not (ageing or (rows["end"] == "specimen-failure").any()):
        return None  # specimens that cannot fail, none failed: a study of something else
    stress = bool(rows["stress_amplitude_mpa_mean"].notna().all())
    col = "stress_amplitude_mpa_mean" if stress else "load_amplitude_n_mean"
    amplitude = rows[col].to_numpy(float)
    life = rows["end_cycle"].to_numpy(float)
    failed = (rows["end"] == "specimen-failure").to_numpy()
    fits, why = [], ""
    try:
        fits = [fit_e739(amplitude[failed], life[failed]), fit_mle(amplitude, life, failed)]
    except ValueError as exc:
        why = str(exc)
    r = float(np.nanmean(rows["load_r_ratio_mean"].to_numpy(float)))
    return SNStudy(amplitude, life, failed, "MPa" if stress else "N", fits,
                   _truth(base, stress, r), why)  # fmt: skip


def fit_rows(study: SNStudy) -> list[dict]:
    """One row per fit (and the truth): the numbers of the fit table."""
    rows = []
    for f in study.fits:
        se_m = float(np.sqrt(f.cov[1, 1]))
        rows.append({"fit": f.method, "m": f.exponent, "m_se": se_m,
                     "A": f.intercept, "sigma_log10N": f.sigma,
                     "failures": f.failures, "runouts": f.runouts})  # fmt: skip
    if study.truth is not None:
        c, m = study.truth
        rows.append({"fit": "the damage law (simulated truth)", "m": m, "m_se": None,
                     "A": float(np.log10(c)), "sigma_log10N": None,
                     "failures": None, "runouts": None})  # fmt: skip
    return rows


def fit_table_text(study: SNStudy) -> str:
    """The fit table as the terminal prints it."""
    if not study.fits:
        return f"S-N: {len(study.life)} specimens, no fit: {study.why_no_fit}"
    n_fail, n_out = int(study.failed.sum()), int((~study.failed).sum())
    lines = [f"S-N curve, log10 N = A - m log10 S (S: amplitude in {study.unit}), "
             f"{n_fail} failures, {n_out} run-outs:"]  # fmt: skip
    lines.append(f"  {'fit':<42} {'m':>12} {'A':>8} {'sigma':>7}")
    for r in fit_rows(study):
        m = f"{r['m']:.3f}" + (f" +-{r['m_se']:.2f}" if r["m_se"] is not None else "")
        sig = f"{r['sigma_log10N']:.3f}" if r["sigma_log10N"] is not None else ""
        lines.append(f"  {r['fit']:<42} {m:>12} {r['A']:>8.3f} {sig:>7}")
    lo, hi = study.fits[0].tested
    lines.append(f"  tested amplitudes {lo:.4g} to {hi:.4g} {study.unit}; bands 95 %, "
                 "not extrapolated")  # fmt: skip
    return "\n".join(lines)


def fit_table_html(study: SNStudy) -> str:
    if not study.fits:
        return f"<p>{len(study.life)} specimens; no fit: {html.escape(study.why_no_fit)}</p>"
    head = "<tr><th>fit</th><th>m</th><th>A</th><th>&sigma; of log10 N</th>" \
           "<th>failures</th><th>run-outs</th></tr>"  # fmt: skip
    body = []
    for r in fit_rows(study):
        m = f"{r['m']:.3f}" + (f" &plusmn; {r['m_se']:.2f}" if r["m_se"] is not None else "")
        cells = [html.escape(r["fit"]), m, f"{r['A']:.3f}",
                 "" if r["sigma_log10N"] is None else f"{r['sigma_log10N']:.3f}",
                 "" if r["failures"] is None else str(r["failures"]),
                 "" if r["runouts"] is None else str(r["runouts"])]  # fmt: skip
        body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    lo, hi = study.fits[0].tested
    note = (f"<p>log10 N = A &minus; m log10 S, S the load amplitude in {study.unit}; "
            f"95 % confidence bands of the median line over the tested amplitudes "
            f"({lo:.4g} to {hi:.4g} {study.unit}), not extrapolated. E739 leaves the "
            "run-outs out; the likelihood fit counts each as a life longer than its "
            "count.</p>")  # fmt: skip
    return f"<div class='scroll'><table>{head}{''.join(body)}</table></div>{note}"


def sn_figure(study: SNStudy, out: Path) -> Path:
    plt = plots._plt()
    fig, ax = plt.subplots(figsize=(8, 5.2))
    f, r = study.failed, ~study.failed
    ax.scatter(study.life[f], study.amplitude[f], s=22, color="C0", zorder=3,
               label=f"failure ({int(f.sum())})")  # fmt: skip
    if r.any():
        ax.scatter(study.life[r], study.amplitude[r], s=60, marker=r"$\rightarrow$",
                   color="C2", zorder=3, label=f"run-out ({int(r.sum())})")  # fmt: skip
        at = np.c_[study.life[r], np.round(study.amplitude[r], 1)]
        points, counts = np.unique(at, axis=0, return_counts=True)
        for (n, a), k in zip(points, counts, strict=True):
            if k > 1:  # run-outs at one count and load coincide: say how many
                ax.annotate(f"x{k}", (n, a), xytext=(9, 3), textcoords="offset points",
                            fontsize=8, color="C2")  # fmt: skip
    lo = min(study.amplitude.min(), *(g.tested[0] for g in study.fits)) if study.fits else 0
    hi = max(study.amplitude.max(), *(g.tested[1] for g in study.fits)) if study.fits else 0
    s = np.geomspace(lo, hi, 100) if study.fits else np.zeros(0)
    for g, color, style in zip(study.fits, ("C1", "C3"), ("-", "--"), strict=False):
        ax.plot(g.median_life(s), s, style, color=color, lw=1.4,
                label=f"{g.method}: m = {g.exponent:.2f}")  # fmt: skip
        b_lo, b_hi = g.band(s)
        ax.fill_betweenx(s, b_lo, b_hi, color=color, alpha=0.13, lw=0,
                         label=f"95 % band ({g.method.split(' (')[0]})")  # fmt: skip
    if study.truth is not None and s.size:
        ax.plot(study.true_life(s), s, ":", color="k", lw=1.2,
                label=f"the damage law (truth): m = {study.truth[1]:g}")  # fmt: skip
    from matplotlib.ticker import LogLocator, ScalarFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=tuple(range(1, 10))))
    ax.yaxis.set_major_formatter(ScalarFormatter())
    ax.yaxis.set_minor_formatter(plt.NullFormatter())
    ax.set_xlabel("cycles to failure N (run-outs: cycles survived)")
    what = "stress" if study.unit == "MPa" else "load"
    ax.set_ylabel(f"{what} amplitude S ({study.unit})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("S-N curve of the study")
    return plots._save(fig, out)
