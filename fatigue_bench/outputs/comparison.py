"""A comparison of several runs: statistics side by side, trends overlaid."""

from __future__ import annotations

import html
from pathlib import Path

from ..profile.fields import flatten
from ..spec.statistics import PAPER, STATISTICS, shown
from . import plots
from .page import _fmt, _img, _page
from .run_data import RunData, load_run, writable_dir

#: profile keys that say nothing about a run's physics or test (they never label a run)
QUIET_KEYS = ("description", "outputs.")


def differences(runs: list[RunData]) -> dict[str, list[object]]:
    """The settings that differ between the runs (profile keys, the plant), in order."""
    flats = []
    for r in runs:
        flat = flatten(r.record.profile)
        flat["plant"] = r.manifest.plant
        flats.append(flat)
    keys = list(dict.fromkeys(k for f in flats for k in f))
    return {
        k: [f.get(k) for f in flats]
        for k in keys
        if not k.startswith(QUIET_KEYS) and len({repr(f.get(k)) for f in flats}) > 1
    }


def _short(key: str, value) -> str:
    v = f"{value:.6g}" if isinstance(value, float) else str(value)
    return f"{key.rsplit('.', 1)[-1]}={v}"


def run_labels(runs: list[RunData], diff: dict[str, list[object]]) -> list[str]:
    """Each run by what differs (at most three settings), else by its folder's name."""
    labels = []
    for i, r in enumerate(runs):
        shown = [_short(k, v[i]) for k, v in list(diff.items())[:3]]
        label = ", ".join(shown) if shown and "name" not in diff else r.name
        while label in labels:
            label += "'"
        labels.append(label)
    return labels


def _differences_html(diff: dict[str, list[object]], labels: list[str]) -> str:
    if not diff:
        return "<p>The runs have the same settings.</p>"
    rows = "".join(
        f"<tr><td>{html.escape(k)}</td>"
        + "".join(f"<td>{html.escape(_short(k, v).split('=', 1)[1])}</td>" for v in vals)
        + "</tr>"
        for k, vals in diff.items()
    )
    heads = "".join(f"<th>{html.escape(lab)}</th>" for lab in labels)
    return (
        "<h2>What differs</h2><div class='scroll'><table><tr><th>setting</th>"
        f"{heads}</tr>{rows}</table></div>"
    )


def _statistics_table(runs: list[RunData], labels: list[str]) -> tuple[str, list[str]]:
    """The statistics side by side: the HTML table's rows and the Markdown lines (beside a
    run of the paper's benchmark, a last column of what the paper measured on its bench)."""
    paper = any(r.summary.paper_benchmark for r in runs)
    head = (
        "<tr><th>statistic</th>"
        + "".join(f"<th>{html.escape(lab)}<br><small>mean / max</small></th>" for lab in labels)
        + ("<th>the paper<br><small>measured</small></th>" if paper else "")
        + "</tr>"
    )
    rows = []
    md = [
        "Each cell is the statistic's mean / max over the run's cycles"
        + ("; the last column, what the paper measured on its bench." if paper else "."),
        "",
        "| statistic | " + " | ".join(labels) + (" | the paper |" if paper else " |"),
        "|---|" + "---:|" * (len(labels) + paper),
    ]
    judged = {n for r in runs for n in r.summary.acceptance.get("limits", {})}
    for name in shown(judged):
        cells, mcells = [], []
        for r in runs:
            s = r.summary.statistics.get(name, {})
            val = f"{_fmt(s.get('mean'))} / {_fmt(s.get('max'))}" if s.get("count") else ""
            cells.append(f"<td>{val}</td>")
            mcells.append(val)
        if paper:
            cells.append(f"<td>{html.escape(PAPER.get(name, ''))}</td>")
            mcells.append(PAPER.get(name, ""))
        rows.append(
            f"<tr><td>{name} ({html.escape(STATISTICS[name].unit)})</td>" + "".join(cells) + "</tr>"
        )
        md.append(f"| {name} | " + " | ".join(mcells) + " |")
    return head + "".join(rows), md


def build_comparison(run_dirs: list[Path], out_dir: Path) -> dict[str, Path]:
    """A comparison of several runs: what differs, statistics side by side, trends
    overlaid."""
    runs = [load_run(p) for p in run_dirs]
    diff = differences(runs)
    labels = run_labels(runs, diff)
    writable_dir(out_dir / "figures")
    fig = plots.comparison_figure(
        {lab: r.table for lab, r in zip(labels, runs, strict=True)}, out_dir / "figures"
    )
    table, md = _statistics_table(runs, labels)
    verdicts = "".join(
        f"<tr><td>{html.escape(lab)}</td><td>{html.escape(r.verdict[1])}</td>"  # noqa: E501
        f"<td>{r.summary.completed_cycles}/{r.summary.planned_cycles}</td>"
        f"<td>{r.summary.acceptance['failing_cycles']}</td>"
        f"<td>{html.escape(str(r.manifest.profile))}</td>"
        f"<td>{html.escape(str(r.path))}</td></tr>"
        for lab, r in zip(labels, runs, strict=True)
    )
    diff_html = _differences_html(diff, labels)
    body = (
        "<h1>fatigue-bench: comparison of runs</h1>"
        "<div class='scroll'><table><tr><th>run</th><th>verdict</th><th>cycles</th>"
        f"<th>failing cycles</th><th>profile</th><th>folder</th></tr>{verdicts}</table></div>"
        + diff_html
        + "<h2>Statistics side by side</h2><p>Each cell: mean / max over the run's cycles.</p>"
        f"<div class='scroll'><table>{table}</table></div>"
        "<h2>Trends overlaid</h2>" + _img(fig, "Per-cycle statistics of every run")
    )
    page = out_dir / "comparison.html"
    page.write_text(_page("fatigue-bench: comparison of runs", body))
    md_path = out_dir / "comparison.md"
    diff_md = [f"- {k}: " + " / ".join(_short(k, v).split("=", 1)[1] for v in vals)
               for k, vals in diff.items()]  # fmt: skip
    what = ["What differs (in the order of the columns):", "", *diff_md, ""] if diff_md else []
    md_path.write_text("## fatigue-bench: comparison of runs\n\n" + "\n".join([*what, *md]) + "\n")
    return {"report": page, "summary": md_path, "trends": fig}
