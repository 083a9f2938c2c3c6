"""Reports a test engineer hands on: ``report.html`` (self-contained) and ``summary.md``.

Everything is drawn from what the run folder stores (manifest, summary, per-cycle
table, traces, resolved profile), so a report can be rebuilt at any time without
re-running, and a partial or interrupted run gets a report that says so.
"""

from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..profile.errors import InputError
from ..spec.statistics import HEADLINE, PAPER, STATISTICS
from . import plots

VERDICT = {
    "completed": ("pass", "Completed: every cycle passed its acceptance limits"),
    "failed-acceptance": ("fail", "Completed, but failed acceptance"),
    "interrupted": ("partial", "Interrupted: a partial run"),
    "aborted": ("partial", "Aborted: a partial run"),
    "running": ("partial", "Still running, or stopped without closing (a crash): a partial run"),
}


@dataclass
class RunData:
    path: Path
    manifest: dict
    summary: dict
    table: pd.DataFrame
    profile_text: str

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def contact_label(self) -> str:
        """What the traces' contact force is: the simulation's truth or a bench's load cell."""
        plant = self.manifest.get("plant", "simulated")
        if plant == "simulated":
            return plots.TRUE_CONTACT
        return "load cell" if plant.startswith("udp://") else "contact force (from the plant)"

    @property
    def limits(self) -> dict[str, dict]:
        return {
            k: {"min": v["min"], "max": v["max"]}
            for k, v in self.summary["acceptance"]["limits"].items()
        }


def load_run(path: Path) -> RunData:
    """Read a run folder (raises :class:`InputError` if it is not one)."""
    need = ["manifest.json", "summary.json", "cycles.parquet", "profile.yaml"]
    missing = [n for n in need if not (path / n).is_file()]
    if (path / "sweep.json").is_file():
        raise InputError.single(
            str(path),
            f"is a sweep folder, not a run: 'fatigue-bench sweep' wrote its report, "
            f"{path / 'report.html'}; each variant's run folder is under {path / 'variants'}",
        )
    if not path.is_dir() or missing:
        raise InputError.single(
            str(path),
            "is not a run folder written by 'fatigue-bench run'"
            + (f" ({', '.join(missing)} missing)" if path.is_dir() else ""),
        )
    try:
        return RunData(
            path,
            json.loads((path / "manifest.json").read_text()),
            json.loads((path / "summary.json").read_text()),
            pd.read_parquet(path / "cycles.parquet"),
            (path / "profile.yaml").read_text(),
        )
    except (OSError, ValueError) as exc:
        raise InputError.single(str(path), f"cannot be read: {exc}") from None


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(alt)}">'
        f"<figcaption>{html.escape(alt)}</figcaption></figure>"
    )


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _limit_text(lim: dict | None) -> str:
    if not lim:
        return ""
    parts = []
    if lim.get("min") is not None:
        parts.append(f"&ge; {lim['min']:g}")
    if lim.get("max") is not None:
        parts.append(f"&le; {lim['max']:g}")
    return " and ".join(parts)


def summary_rows(run: RunData) -> list[dict]:
    stats = run.summary["statistics"]
    acc = run.summary["acceptance"]["limits"]
    rows = []
    for name in HEADLINE:
        s = stats.get(name, {})
        if not s.get("count"):
            continue
        rows.append(
            {
                "statistic": name,
                "unit": STATISTICS[name].unit,
                "mean": s["mean"],
                "p99": s["p99"],
                "max": s["max"],
                "worst_cycle": s["cycle_of_max"],
                "limit": acc.get(name),
                "failing": acc.get(name, {}).get("failing_cycles"),
                "paper": PAPER.get(name, ""),
                "definition": STATISTICS[name].definition,
            }
        )
    return rows


CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#1d1d1f;
background:#fafafa;line-height:1.45}
main{max-width:1100px;margin:0 auto;padding:1rem}
h1{font-size:1.5rem;margin:.2rem 0 .8rem}h2{font-size:1.2rem;margin-top:2rem;
border-bottom:1px solid #ddd;padding-bottom:.2rem}
.verdict{padding:1rem 1.2rem;border-radius:8px;font-size:1.15rem;font-weight:600;margin:1rem 0}
.pass{background:#e6f4ea;color:#0b5d1e;border:1px solid #8fd19e}
.fail{background:#fde8e8;color:#8a1111;border:1px solid #f3a3a3}
.partial{background:#fff4e0;color:#7a4b00;border:1px solid #f0c36d}
.verdict small{display:block;font-weight:400;font-size:.95rem;margin-top:.3rem}
.scroll{overflow-x:auto;-webkit-overflow-scrolling:touch}
table{border-collapse:collapse;font-size:.9rem;background:#fff;min-width:100%}
th,td{border-bottom:1px solid #e3e3e3;padding:.35rem .55rem;text-align:right;white-space:nowrap}
th{background:#f0f0f0;position:sticky;top:0}td:first-child,th:first-child{text-align:left}
td.bad{color:#b00020;font-weight:600}td.def{white-space:normal;text-align:left;color:#555;
min-width:16rem}
figure{margin:1rem 0;background:#fff;border:1px solid #e3e3e3;border-radius:6px;padding:.5rem}
img{max-width:100%;height:auto;display:block;margin:0 auto}
figcaption{font-size:.85rem;color:#555;text-align:center;margin-top:.3rem}
pre{background:#fff;border:1px solid #e3e3e3;padding:.8rem;overflow-x:auto;font-size:.8rem}
dl{display:grid;grid-template-columns:max-content 1fr;gap:.2rem 1rem;font-size:.9rem}
dt{font-weight:600}dd{margin:0;overflow-wrap:anywhere}
details{margin:.6rem 0;font-size:.9rem}summary{cursor:pointer;color:#1f5fa8}
@media (max-width:600px){main{padding:.6rem}h1{font-size:1.2rem}table{font-size:.8rem}}
"""


def _page(title: str, body: str) -> str:
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head>"
        f"<body><main>{body}</main></body></html>\n"
    )


def _verdict_html(run: RunData) -> str:
    status = run.manifest.get("status", "running")
    cls, text = VERDICT.get(status, VERDICT["running"])
    done, planned = run.summary["completed_cycles"], run.summary["planned_cycles"]
    acc = run.summary["acceptance"]
    detail = f"{done} of {planned} cycles completed"
    end = run.summary.get("end") or {}
    if end.get("how") in ("specimen-failure", "limit-stop"):
        detail += f". The test ended at cycle {end['cycle']}: {html.escape(str(end['reason']))}"
    elif done < planned:
        detail += (
            f"; this report covers the completed cycles only. Resume with "
            f"<code>fatigue-bench run --resume {html.escape(str(run.path))}</code>"
        )
    if acc["failing_cycles"]:
        failing = ", ".join(
            f"{k} ({v['failing_cycles']})" for k, v in acc["limits"].items() if v["failing_cycles"]
        )
        detail += f". {acc['failing_cycles']} cycles fail: {html.escape(failing)}"
    if run.manifest.get("reason") and status not in ("completed", "failed-acceptance"):
        detail += f". {html.escape(run.manifest['reason'])}"
    return f"<div class='verdict {cls}'>{text}<small>{detail}.</small></div>"


def _summary_table(run: RunData) -> str:
    head = (
        "<tr><th>statistic</th><th>unit</th><th>mean</th><th>p99</th><th>max</th>"
        "<th>worst cycle</th><th>limit</th><th>failing cycles</th><th>paper</th></tr>"
    )
    body = []
    for r in summary_rows(run):
        bad = " class='bad'" if r["failing"] else ""
        body.append(
            f"<tr><td>{r['statistic']}</td><td>{html.escape(r['unit'])}</td>"
            f"<td>{_fmt(r['mean'])}</td><td>{_fmt(r['p99'])}</td><td>{_fmt(r['max'])}</td>"
            f"<td>{r['worst_cycle']}</td><td>{_limit_text(r['limit'])}</td>"
            f"<td{bad}>{_fmt(r['failing'])}</td><td>{html.escape(r['paper'])}</td></tr>"
        )
    defs = "".join(
        f"<dt>{r['statistic']}</dt><dd>{html.escape(r['definition'])}</dd>"
        for r in summary_rows(run)
    )
    return (
        f"<div class='scroll'><table>{head}{''.join(body)}</table></div>"
        f"<details><summary>Definitions of the statistics</summary><dl>{defs}</dl></details>"
    )


def traced_in(run_dir: Path) -> set[int]:
    """Cycles with a complete stored trace (not the partial trace of a cycle cut short)."""
    return {
        int(p.stem[6:])
        for p in (run_dir / "traces").glob("cycle-*.parquet")
        if p.stem[6:].isdigit()
    }


def report_cycles(run: RunData) -> list[int]:
    """Cycles whose figures the report shows: first, last, worst, and listed ones."""
    traced = traced_in(run.path)
    done = run.summary["completed_cycles"]
    want = [1, done, int(run.summary.get("worst", {}).get("cycle") or 0)]
    try:
        import yaml

        want += list(yaml.safe_load(run.profile_text)["campaign"].get("trace_cycles", []))
    except Exception:  # noqa: BLE001  (the profile is for display only here)
        pass
    out = []
    for c in want:
        if c in traced and c not in out:
            out.append(c)
    return out


def _u_max(run: RunData) -> float:
    import yaml

    return float(yaml.safe_load(run.profile_text)["bench"]["valve"]["u_max_v"])


def writable_dir(path: Path) -> Path:
    """``path``, created with its parents, or an :class:`InputError` that says why not."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError.single(str(path), f"cannot be created: {exc.strerror or exc}") from None
    return path


def build_report(run_dir: Path, out_dir: Path | None = None) -> dict[str, Path]:
    """Write ``report.html``, ``summary.md`` and ``figures/`` for one run; return the paths."""
    run = load_run(run_dir)
    out_dir = out_dir or run_dir
    fig_dir = writable_dir(out_dir / "figures")
    figs = plots.campaign_figures(run.table, run.limits, fig_dir)
    worst = int(run.summary.get("worst", {}).get("cycle") or 0)
    cycle_figs: dict[int, dict[str, Path]] = {}
    for c in report_cycles(run):
        trace = pd.read_parquet(run.path / "traces" / f"cycle-{c:06d}.parquet")
        cycle_figs[c] = plots.cycle_figures(trace, c, fig_dir, _u_max(run), run.contact_label)

    m = run.manifest
    title = f"fatigue-bench report: {m.get('profile', run.name)}"
    parts = [
        f"<h1>{html.escape(title)}</h1>",
        _verdict_html(run),
        "<h2>Summary against the acceptance limits and the paper</h2>",
        _summary_table(run),
        "<p>Per-cycle statistics over the campaign; the paper's column is what Brun, "
        "Thomasset and Scavarda measured on their bench (one cycle). The pressure-estimated "
        "force (Eq. 7) is what the paper measured; the true contact force is what the "
        "structure feels.</p>",
        "<h2>The campaign</h2>",
        _img(figs["trends"], "Every per-cycle statistic against the cycle number"),
        _img(figs["distributions"], "Distributions of the per-cycle errors"),
    ]
    for c, f in cycle_figs.items():
        role = (
            " and ".join(
                r
                for r, ok in (
                    ("first", c == 1),
                    ("last", c == run.summary["completed_cycles"]),
                    ("worst", c == worst),
                )
                if ok
            )
            or "requested"
        )
        parts += [
            f"<h2>Cycle {c} ({role})</h2>",
            _img(f["tracking"], f"Cycle {c}: position and force tracking"),
            _img(f["errors"], f"Cycle {c}: tracking errors"),
            _img(f["control"], f"Cycle {c}: control signal"),
        ]
    prov = {
        k: m.get(k)
        for k in (
            "tool",
            "version",
            "python",
            "platform",
            "profile",
            "seed",
            "plant",
            "started_utc",
            "ended_utc",
            "status",
            "reason",
            "command",
        )
    }
    prov["dependencies"] = ", ".join(f"{k} {v}" for k, v in m.get("dependencies", {}).items())
    prov["sessions"] = "; ".join(
        f"cycles {s.get('from_cycle')}-{s.get('to_cycle', '?')} "
        f"({s.get('started_utc')} to {s.get('ended_utc', '?')}, {s.get('status', '?')})"
        for s in m.get("sessions", [])
    )
    parts.append(
        "<h2>Provenance</h2><dl>"
        + "".join(
            f"<dt>{html.escape(k)}</dt><dd>{html.escape(_fmt(v))}</dd>" for k, v in prov.items()
        )
        + "</dl>"
    )
    parts.append("<h2>Resolved profile</h2><pre>" + html.escape(run.profile_text) + "</pre>")
    report = out_dir / "report.html"
    report.write_text(_page(title, "".join(parts)))
    md = out_dir / "summary.md"
    md.write_text(summary_markdown(run))
    return {
        "report": report,
        "summary": md,
        **{f"campaign-{k}": v for k, v in figs.items()},
        **{f"cycle-{c}-{k}": v for c, f in cycle_figs.items() for k, v in f.items()},
    }


def summary_markdown(run: RunData) -> str:
    m = run.manifest
    status = m.get("status", "running")
    text = VERDICT.get(status, VERDICT["running"])[1]
    done, planned = run.summary["completed_cycles"], run.summary["planned_cycles"]
    lines = [
        f"## fatigue-bench: {m.get('profile', run.name)} - {text}",
        "",
        f"{done}/{planned} cycles, seed {m.get('seed')}, fatigue-bench "
        f"{m.get('version')}, {m.get('started_utc')} to {m.get('ended_utc')}.",
    ]
    end = run.summary.get("end") or {}
    if end.get("how") in ("specimen-failure", "limit-stop"):
        lines.append(f"The test ended at cycle {end['cycle']}: {end['reason']}.")
    elif done < planned:
        lines.append(f"Partial run: resume with `fatigue-bench run --resume {run.path}`.")
    acc = run.summary["acceptance"]
    if acc["failing_cycles"]:
        lines.append(
            f"{acc['failing_cycles']} cycles fail the acceptance limits (first: "
            f"{', '.join(map(str, acc['failing_cycle_list'][:10]))})."
        )
    lines += [
        "",
        "| statistic | mean | max (cycle) | limit | failing | paper |",
        "|---|---:|---:|---|---:|---|",
    ]
    for r in summary_rows(run):
        lim = _limit_text(r["limit"]).replace("&ge;", ">=").replace("&le;", "<=")
        lines.append(
            f"| {r['statistic']} ({r['unit']}) | {_fmt(r['mean'])} | "
            f"{_fmt(r['max'])} ({r['worst_cycle']}) | {lim} | "
            f"{_fmt(r['failing'])} | {r['paper']} |"
        )
    return "\n".join(lines) + "\n"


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
