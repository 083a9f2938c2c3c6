"""A comparison of several runs: statistics side by side, trends overlaid."""

from __future__ import annotations

import html
from pathlib import Path

from ..spec.statistics import HEADLINE, STATISTICS
from . import plots
from .page import _fmt, _img, _page
from .run_data import VERDICT, load_run, writable_dir


def build_comparison(run_dirs: list[Path], out_dir: Path) -> dict[str, Path]:
    """A comparison of several runs: statistics side by side, trends overlaid."""
    runs = [load_run(p) for p in run_dirs]
    labels = []
    for r in runs:
        label = r.name
        while label in labels:
            label += "'"
        labels.append(label)
    writable_dir(out_dir / "figures")
    fig = plots.comparison_figure(
        {lab: r.table for lab, r in zip(labels, runs, strict=True)}, out_dir / "figures"
    )
    head = (
        "<tr><th>statistic</th>"
        + "".join(f"<th>{html.escape(lab)}<br><small>mean / max</small></th>" for lab in labels)
        + "</tr>"
    )
    rows = []
    md = ["| statistic | " + " | ".join(labels) + " |", "|---|" + "---:|" * len(labels)]
    for name in HEADLINE:
        cells, mcells = [], []
        for r in runs:
            s = r.summary["statistics"].get(name, {})
            val = f"{_fmt(s.get('mean'))} / {_fmt(s.get('max'))}" if s.get("count") else ""
            cells.append(f"<td>{val}</td>")
            mcells.append(val)
        rows.append(
            f"<tr><td>{name} ({html.escape(STATISTICS[name].unit)})</td>" + "".join(cells) + "</tr>"
        )
        md.append(f"| {name} | " + " | ".join(mcells) + " |")
    verdicts = "".join(
        f"<tr><td>{html.escape(lab)}</td><td>{html.escape(VERDICT.get(r.manifest.get('status', 'running'), VERDICT['running'])[1])}</td>"  # noqa: E501
        f"<td>{r.summary['completed_cycles']}/{r.summary['planned_cycles']}</td>"
        f"<td>{r.summary['acceptance']['failing_cycles']}</td>"
        f"<td>{html.escape(str(r.manifest.get('profile')))}</td></tr>"
        for lab, r in zip(labels, runs, strict=True)
    )
    body = (
        "<h1>fatigue-bench: comparison of runs</h1>"
        "<div class='scroll'><table><tr><th>run</th><th>verdict</th><th>cycles</th>"
        f"<th>failing cycles</th><th>profile</th></tr>{verdicts}</table></div>"
        "<h2>Statistics side by side</h2>"
        f"<div class='scroll'><table>{head}{''.join(rows)}</table></div>"
        "<h2>Trends overlaid</h2>" + _img(fig, "Per-cycle statistics of every run")
    )
    page = out_dir / "comparison.html"
    page.write_text(_page("fatigue-bench: comparison of runs", body))
    md_path = out_dir / "comparison.md"
    md_path.write_text("## fatigue-bench: comparison of runs\n\n" + "\n".join(md) + "\n")
    return {"report": page, "summary": md_path, "trends": fig}
