"""Reports a test engineer hands on: ``report.html`` (self-contained) and ``summary.md``.

Everything is drawn from what the run folder stores (manifest, summary, per-cycle
table, traces, resolved profile), so a report can be rebuilt at any time without
re-running, and a partial or interrupted run gets a report that says so.
"""

from __future__ import annotations

import html
from pathlib import Path

from ..spec.statistics import PAPER, STATISTICS, shown
from . import cycle_compare, cycle_plots, plots
from .comparison import build_comparison
from .drawing import Job, Progress, draw
from .page import _fmt, _img, _limit_text, _page
from .run_data import RunData, _u_max, load_run, report_cycles, writable_dir

__all__ = ["build_comparison", "build_report", "load_run", "summary_markdown", "writable_dir"]


def summary_rows(run: RunData) -> list[dict]:
    stats = run.summary.statistics
    acc = run.summary.acceptance["limits"]
    rows = []
    for name in shown(acc):
        s = stats.get(name, {})
        if not s.get("count"):
            continue
        rows.append(
            {
                "statistic": name,
                "unit": STATISTICS[name].unit,
                "mean": s["mean"],
                "p99": s["p99"],
                "max": s.get("worst", s["max"]),
                "worst_cycle": s.get("cycle_of_worst", s["cycle_of_max"]),
                "limit": acc.get(name),
                "failing": acc.get(name, {}).get("failing_cycles"),
                "paper": PAPER.get(name, "") if run.summary.paper_benchmark else None,
                "definition": STATISTICS[name].definition,
            }
        )
    return rows


def _test_record(run: RunData) -> dict:
    """The run's test record and what the inspection of its specimen found, if stated
    (``fatigue-bench inspect``)."""
    from ..store.inspection import read_inspection

    record = run.summary.test_record
    return {**record, **read_inspection(run.path)} if record else record


def _record_html(run: RunData) -> str:
    """The test record (the standards' fields), the report's opening."""
    record = _test_record(run)
    if not record:
        return ""
    rows = "".join(
        f"<tr><th>{html.escape(label)}</th><td>{html.escape(text)}</td></tr>"
        for label, text in _record_rows(record)
    )
    return f"<h2>Test record</h2><div class='scroll'><table class='record'>{rows}</table></div>"


def _record_rows(record: dict) -> list[tuple[str, str]]:
    """``(label, text)`` of each field stated, then one row naming the fields not stated."""
    from ..fatigue.record import LABELS, NOT_STATED, field_text

    shown = [(LABELS[k], field_text(v)) for k, v in record.items()
             if k in LABELS and v != NOT_STATED]  # fmt: skip
    missing = [LABELS[k] for k, v in record.items() if k in LABELS and v == NOT_STATED]
    return shown + ([("Not stated", ", ".join(missing))] if missing else [])


def _verdict_html(run: RunData) -> str:
    cls, text = run.verdict
    status = run.manifest.status
    done, planned = run.summary.completed_cycles, run.summary.planned_cycles
    acc = run.summary.acceptance
    detail = f"{done} of {planned} cycles completed"
    end = run.summary.end
    if end and end.how in ("specimen-failure", "limit-stop"):
        detail += f". The test ended at cycle {end.cycle}: {html.escape(str(end.reason))}"
    elif run.writer:
        detail += "; this report covers the cycles completed when it was drawn"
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
    if run.manifest.reason and status not in ("completed", "failed-acceptance"):
        detail += f". {html.escape(run.manifest.reason)}"
    for note in run.summary.notes:
        detail += f". {html.escape(note[0].upper() + note[1:])}"
    if status == "completed" and not acc.get("judged", True) and not run.writer:
        cls, text = "partial", "Completed: nothing judged (the profile has no acceptance limits)"
    return f"<div class='verdict {cls}'>{text}<small>{detail}.</small></div>"


def _summary_table(run: RunData) -> str:
    paper = bool(run.summary.paper_benchmark)
    # what the verdict rests on first (limit, worst, failing): on a phone they are on screen
    head = (
        "<tr><th>statistic</th><th>limit</th><th>worst</th><th>failing</th>"
        "<th>mean</th><th>p99</th><th>worst at cycle</th>"
        + ("<th>paper</th>" if paper else "")
        + "</tr>"
    )
    body = []
    for r in summary_rows(run):
        bad = " class='bad'" if r["failing"] else ""
        unit = f" ({html.escape(r['unit'])})" if r["unit"] and r["unit"] != "-" else ""
        body.append(
            f"<tr><td>{r['statistic']}{unit}</td><td class='lim'>{_limit_text(r['limit'])}</td>"
            f"<td>{_fmt(r['max'])}</td><td{bad}>{_fmt(r['failing'])}</td>"
            f"<td>{_fmt(r['mean'])}</td><td>{_fmt(r['p99'])}</td><td>{r['worst_cycle']}</td>"
            + (f"<td>{html.escape(r['paper'])}</td>" if paper else "")
            + "</tr>"
        )
    defs = "".join(
        f"<dt>{r['statistic']}</dt><dd>{html.escape(r['definition'])}</dd>"
        for r in summary_rows(run)
    )
    return (
        f"<div class='scroll'><table class='summary'>{head}{''.join(body)}</table></div>"
        f"<details><summary>Definitions of the statistics</summary><dl>{defs}</dl></details>"
    )


PROVENANCE = (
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


def cycle_roles(run: RunData, cycles: list[int]) -> dict[int, str]:
    """What each of ``cycles`` is to the campaign: first, last, worst (or requested)."""
    worst = run.summary.worst.cycle if run.summary.worst else 0
    out = {}
    for c in cycles:
        roles = (("first", c == 1), ("last", c == run.summary.completed_cycles),
                 ("worst", c == worst))  # fmt: skip
        out[c] = " and ".join(r for r, ok in roles if ok) or "requested"
    return out


def _cycle_sections(run: RunData, featured: int, figs: dict[str, Path], roles: dict[int, str],
                    compared: Path | None) -> list[str]:  # fmt: skip
    """The featured cycle's paper figures, then the report's cycles compared."""
    c = featured
    parts = [
        f"<h2>Cycle {c} ({roles[c]}): the paper's figures</h2>",
        _img(figs["tracking"], f"Cycle {c}: position and force tracking"),
        _img(figs["errors"], f"Cycle {c}: tracking errors"),
        _img(figs["control"], f"Cycle {c}: control signal"),
    ]
    if compared is not None:
        named = ", ".join(f"{n} ({r})" for n, r in roles.items())
        parts += [
            "<h2>The report's cycles compared</h2>",
            f"<p>Cycles {html.escape(named)} on the same axes. The paper's three figures of "
            "any traced cycle: <code>fatigue-bench plot RUN_DIR --cycle N</code>.</p>",
            _img(compared, "The report's cycles compared: errors and command"),
        ]
    return parts


def _provenance(m: dict) -> str:
    prov = {k: m.get(k) for k in PROVENANCE}
    prov["dependencies"] = ", ".join(f"{k} {v}" for k, v in m.get("dependencies", {}).items())
    prov["sessions"] = "; ".join(
        f"cycles {s.get('from_cycle')}-{s.get('to_cycle', '?')} "
        f"({s.get('started_utc')} to {s.get('ended_utc', '?')}, {s.get('status', '?')})"
        for s in m.get("sessions", [])
    )
    items = "".join(
        f"<dt>{html.escape(k)}</dt><dd>{html.escape(_fmt(v))}</dd>" for k, v in prov.items()
    )
    return f"<h2>Provenance</h2><dl>{items}</dl>"


def _change(card, plant) -> str:
    """The plant's value against the card's, as a relative change where both are numbers."""
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (card, plant))
    return f"{(plant - card) / card:+.1%}" if numbers and card else ""


def plant_rows(run: RunData) -> list[tuple[str, str, str, str]]:
    """``(bench key, card, plant, change)`` where the plant run differs from the card."""
    return [
        (k, _fmt(c), _fmt(p), _change(c, p)) for k, (c, p) in run.manifest.plant_differs.items()
    ]


def _plant_html(run: RunData) -> str:
    rows = plant_rows(run)
    if not rows:
        return ""
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in row) + "</tr>" for row in rows
    )
    return (
        "<h2>The plant apart from the card</h2><p>The profile's <code>plant:</code> is the "
        "bench the simulation (or the emulator) ran; the controller was designed on the card "
        "(<code>bench:</code>) and saw only the sensors.</p><table><tr><th>bench key</th>"
        f"<th>card</th><th>plant</th><th>change</th></tr>{body}</table>"
    )


def _campaign_figures(figs: dict) -> list[str]:
    if not figs:
        return ["<p>No cycle was completed: there is nothing to plot.</p>"]
    out = [
        _img(figs["trends"], "What the profile judges, and the load on the structure"),
    ]
    if "fatigue" in figs:
        out.append(_img(figs["fatigue"], "Fatigue quantities per cycle"))
    if "load-cycles" in figs:
        out.append(_img(figs["load-cycles"], "The load cycles' peaks and valleys against "
                                             "their targets"))  # fmt: skip
    if "loops" in figs:
        out.append(_img(figs["loops"], "Load-displacement loops of the traced cycles"))
    if "trends-more" in figs:
        out.append(_img(figs["trends-more"], "The other per-cycle statistics that vary"))
    return out


def _fatigue_jobs(run: RunData, run_dir: Path, fig_dir: Path, cycles: list[int]
                  ) -> dict[str, Job]:  # fmt: skip
    """The specimen's load-displacement loops, and a waveform's load cycles against their
    targets (the last cycle the report draws)."""
    jobs: dict[str, Job] = {}
    resolved = run.manifest.resolved_profile
    if not len(run.table):
        return jobs
    if resolved.get("bench.structure.kind") == "specimen":  # a rigid wall has no loop
        traces = {c: run.record.trace(c, ["y_meas_m", "contact_force_n"])
                  for c in run.record.traced_cycles()}  # fmt: skip
        if traces:
            from .fatigue_plots import hysteresis_figure

            jobs["campaign-loops"] = (hysteresis_figure, (traces, fig_dir / "campaign-loops.png",
                                                          run.contact_label))  # fmt: skip
    if resolved.get("references.force.waveform.shape") and cycles:
        from .load_cycle_plots import load_cycles_figure

        last = cycles[-1]
        jobs["campaign-load-cycles"] = (load_cycles_figure, (
            run.record.trace(last), last, run_dir, fig_dir / "campaign-load-cycles.png",
            run.manifest.plant == "simulated"))  # fmt: skip
    return jobs


def build_report(
    run_dir: Path, out_dir: Path | None = None, progress: Progress | None = None
) -> dict[str, Path]:
    """Write ``report.html``, ``summary.md`` and ``figures/`` for one run; return the paths
    (``progress`` hears of each figure as it is drawn)."""
    run = load_run(run_dir)
    out_dir = out_dir or run_dir
    fig_dir = writable_dir(out_dir / "figures")
    jobs: dict[str, Job] = {}
    if len(run.table):
        jobs |= {f"campaign-{k}": job for k, job in
                 plots.campaign_jobs(run.table, run.limits, fig_dir).items()}  # fmt: skip
    cycles = report_cycles(run)
    featured, roles = 0, cycle_roles(run, cycles)
    if cycles:
        worst = run.summary.worst.cycle if run.summary.worst else 0
        featured = cycle_compare.featured_cycle(cycles, worst, run.summary.completed_cycles)
        traces = {c: run.record.trace(c) for c in cycles}
        drawn = cycle_plots.cycle_jobs(traces[featured], featured, fig_dir, _u_max(run),
                                       run.contact_label)  # fmt: skip
        jobs |= {f"cycle-{k}": job for k, job in drawn.items()}
        if len(cycles) > 1:
            jobs["compare"] = (cycle_compare.compare_figure, (
                traces, roles, fig_dir / "cycles-compared.png", _u_max(run)))  # fmt: skip
    jobs |= _fatigue_jobs(run, run_dir, fig_dir, cycles)
    drawn = draw(jobs, progress)  # side by side (drawing.py)
    figs = {k.removeprefix("campaign-"): v for k, v in drawn.items() if k.startswith("campaign-")}
    paper = {k: drawn[f"cycle-{k}"] for k in cycle_plots.CYCLE_FIGURES} if cycles else {}
    title = f"fatigue-bench report: {run.manifest.profile}"
    parts = [
        f"<h1>{html.escape(title)}</h1>",
        _record_html(run),
        _verdict_html(run),
        _plant_html(run),
        "<h2>Summary against the acceptance limits and the paper</h2>",
        _summary_table(run),
        "<p>Per-cycle statistics over the campaign; the paper's column is what Brun, "
        "Thomasset and Scavarda measured on their bench (one cycle). The pressure-estimated "
        "force (Eq. 7) is what the paper measured; the true contact force is what the "
        "structure feels.</p>",
        "<h2>The campaign</h2>",
        *_campaign_figures(figs),
        *(_cycle_sections(run, featured, paper, roles, drawn.get("compare")) if cycles else []),
        _provenance(run.manifest.dump()),
        "<h2>Resolved profile</h2><pre>" + html.escape(run.profile_text) + "</pre>",
    ]
    report = out_dir / "report.html"
    report.write_text(_page(title, "".join(parts)))
    md = out_dir / "summary.md"
    md.write_text(summary_markdown(run))
    return {
        "report": report,
        "summary": md,
        **{f"campaign-{k}": v for k, v in figs.items()},
        **{f"cycle-{featured}-{k}": v for k, v in paper.items()},
        **({"cycles-compared": drawn["compare"]} if "compare" in drawn else {}),
    }


def summary_markdown(run: RunData) -> str:
    m = run.manifest.dump()
    status = run.manifest.status
    text = run.verdict[1]
    if status == "completed" and not run.writer and not run.summary.acceptance.get("judged", True):
        text = "Completed: nothing judged (the profile has no acceptance limits)"
    done, planned = run.summary.completed_cycles, run.summary.planned_cycles
    lines = [
        f"## fatigue-bench: {m.get('profile', run.name)} - {text}",
        "",
        f"{done}/{planned} cycles, seed {m.get('seed')}, fatigue-bench "
        f"{m.get('version')}, {m.get('started_utc')} to {m.get('ended_utc')}.",
    ]
    end = run.summary.end
    if end and end.how in ("specimen-failure", "limit-stop"):
        lines.append(f"The test ended at cycle {end.cycle}: {end.reason}.")
    elif done < planned:
        lines.append(f"Partial run: resume with `fatigue-bench run --resume {run.path}`.")
    acc = run.summary.acceptance
    if acc["failing_cycles"]:
        lines.append(
            f"{acc['failing_cycles']} cycles fail the acceptance limits (first: "
            f"{', '.join(map(str, acc['failing_cycle_list'][:10]))})."
        )
    lines += [f"{note[0].upper()}{note[1:]}." for note in run.summary.notes]
    plant = plant_rows(run)
    if plant:
        lines.append(
            "The plant run differs from the card the controller was designed on: "
            + "; ".join(f"{k} {c} -> {p}" + (f" ({ch})" if ch else "") for k, c, p, ch in plant)
            + "."
        )
    paper = bool(run.summary.paper_benchmark)
    lines += [
        "",
        "| statistic | mean | worst (cycle) | limit | failing |" + (" paper |" if paper else ""),
        "|---|---:|---:|---|---:|" + ("---|" if paper else ""),
    ]
    for r in summary_rows(run):
        lim = _limit_text(r["limit"], ">=", "<=")
        lines.append(
            f"| {r['statistic']} ({r['unit']}) | {_fmt(r['mean'])} | "
            f"{_fmt(r['max'])} ({r['worst_cycle']}) | {lim} | "
            f"{_fmt(r['failing'])} |" + (f" {r['paper']} |" if paper else "")
        )
    return "\n".join(lines + _record_markdown(run)) + "\n"


def _record_markdown(run: RunData) -> list[str]:
    """The test record, after the verdict and the statistics (a CI job summary's reader
    wants the verdict first)."""
    record = _test_record(run)
    if not record:
        return []
    rows = [f"| {label} | {text.replace('|', '/')} |" for label, text in _record_rows(record)]
    return ["", "### Test record", "", "| field | value |", "|---|---|", *rows]
