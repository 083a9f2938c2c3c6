"""The S-N part of a sweep's report: the fit table (terminal and HTML) and the S-N plot of
a study (``fatigue/sn_study.py``).
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from ..fatigue.sn_study import SNStudy, fit_rows
from . import plots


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
    return "\n".join([*lines, *(f"  {t}" for t in _conditions(study))])


def _conditions(study: SNStudy) -> list[str]:
    """At which R, with which correction, and Miner's sum at failure (against the curve)."""
    lines = [f"at R = {study.r_ratio:.2f} (measured, mean of the specimens); mean-stress "
             f"correction: {study.correction}"]  # fmt: skip
    m = study.miner_at_failure()
    if m.size:
        lines.append(f"Miner's sum at failure against the stated curve: median {np.median(m):.2f}"
                     f" ({m.min():.2f} to {m.max():.2f} over {m.size} failures; the spread "
                     "is the specimens' own scatter of life)")  # fmt: skip
    return lines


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
            "count. " + "; ".join(map(html.escape, _conditions(study))) + ".</p>")  # fmt: skip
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
