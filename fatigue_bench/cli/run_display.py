"""What ``run`` shows: a two-line progress display, then the outcome and its table."""

from __future__ import annotations

import contextlib
import math
import shlex
import time

from rich import box
from rich.console import Group
from rich.live import Live
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table
from rich.text import Text

from .._cache import is_warm
from ..campaign.finish import ABORTED, FAILED_ACCEPTANCE, INTERRUPTED, RunOutcome
from ..campaign.session import Session
from ..outputs.watch import rate_text
from ..profile.schema import Profile
from ..spec.statistics import PAPER, STATISTICS, shown
from ..store.rundir import RunFolder
from .app import console, err_console


def _g(value: float) -> str:
    return (
        "n/a"
        if value is None or (isinstance(value, float) and math.isnan(value))
        else f"{value:.3g}"
    )


class _StatusLine:
    """A line under the progress bar that the display redraws with it."""

    def __init__(self) -> None:
        self.text = Text("")

    def __rich__(self) -> Text:
        return self.text


def run_with_display(session: Session, quiet: bool, should_stop) -> RunOutcome:
    if quiet:
        return session.run(should_stop)
    prof = session.runner.profile
    unit = STATISTICS[prof.campaign.worst_statistic].unit
    judged = bool(prof.acceptance)
    # two lines, each within 80 columns: the progress, then the running worst and verdict
    bar = Progress(
        TextColumn(f"[bold]{escape(prof.name[:24])}[/]"),
        BarColumn(bar_width=30),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeRemainingColumn(),
        console=err_console,
    )
    status = _StatusLine()
    if not is_warm() and session.runner.bench.kind == "simulated":
        status.text = Text("  compiling the simulation (first run only, up to a minute)")
        if not err_console.is_terminal:  # a log or a pipe: said now, not at the end
            err_console.print(status.text, highlight=False)
    with Live(Group(bar, status), console=err_console, refresh_per_second=10, transient=False):
        task = bar.add_task("cycles", total=session.runner.planned, rate="")
        bar.update(task, completed=session.done_before)
        last = {"t": 0.0}

        def on_cycle(p):
            now = time.perf_counter()
            if now - last["t"] < 0.1 and p.done < p.planned:
                return
            last["t"] = now
            rate = rate_text((p.done - p.first_cycle + 1) / max(now - p.started, 1e-9))
            if not judged:
                acc = "nothing judged"
            else:
                acc = "[green]all pass[/]" if not p.failing else f"[red]{p.failing} failing[/]"
            bar.update(task, completed=p.done, rate=rate)
            status.text = Text.from_markup(
                f"  worst {p.worst_name} {_g(p.worst_value)} {unit} (cycle {p.worst_cycle}), {acc}"
            )

        outcome = session.run(should_stop, on_cycle)
        bar.update(task, completed=outcome.completed)
    if not err_console.is_terminal:  # a terminal gets its line break from the display
        err_console.line()
    return outcome


def _headline(o: RunOutcome, judged: bool) -> str:
    if o.status == "completed" and not judged:
        return "[yellow]completed: nothing judged (the profile has no acceptance limits)[/]"
    return {
        "completed": "[green]completed: every cycle passed[/]",
        FAILED_ACCEPTANCE: "[red]completed, but failed acceptance[/]",
        INTERRUPTED: "[yellow]interrupted[/]",
        ABORTED: "[red]aborted[/]",
    }[o.status]


def _table(o: RunOutcome, paper: bool, prof: Profile) -> Table:
    stats = o.summary.statistics
    t = Table(
        title="Per-cycle statistics over the campaign",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
    )
    t.add_column("statistic", no_wrap=True)
    for col in ("mean", "worst", "at #", "limit", "fail", *(["paper"] if paper else [])):
        t.add_column(col, justify="right", no_wrap=True)
    for name in shown(prof.acceptance):
        s = stats.get(name, {})
        if not s.get("count"):
            continue
        lim = prof.acceptance.get(name)
        fail = o.verdict["limits"].get(name, {}).get("failing_cycles", "")
        t.add_row(
            name,
            f"{s['mean']:.3g}",
            f"{s['worst']:.3g}",
            str(s["cycle_of_worst"]),
            "" if lim is None else lim.text(),
            Text(str(fail), style="red" if fail else ""),
            *([PAPER.get(name, "")] if paper else []),
        )
    return t


def _link_line(s: dict) -> str:
    """What the real-time link did over the run ('' on a bench without one)."""
    jit = s.get("jitter_p99_us", {})
    if not jit.get("count"):
        return ""

    def total(name: str) -> float:
        d = s.get(name, {})  # a bench that does not count it (a driver has no frames): 0
        return d["mean"] * d["count"] if d.get("count") else 0.0

    frames = "lost_frames" in s and bool(s["lost_frames"].get("count"))
    line = (
        f"  real-time {'link' if frames else 'loop'}: p99 jitter {jit['max']:.0f} us at worst "
        f"(median {s['jitter_p50_us']['mean']:.0f} us), {total('late_commands'):.0f} late "
        "commands" + (f", {total('lost_frames'):.0f} lost frames" if frames else "")
    )
    odd = [
        f"{total(name):.0f} {what}"
        for name, what in (
            ("foreign_frames", "foreign"),
            ("duplicate_frames", "duplicate"),
            ("reordered_frames", "reordered"),
        )
        if name in s and total(name)
    ]
    if odd:
        line += f"; the host counted {', '.join(odd)} frames"
    if "ignored_by_device" in s and total("ignored_by_device"):
        line += (
            f"; the device ignored {total('ignored_by_device'):.0f} datagrams not of the session"
        )
    return line


def report_outcome(o: RunOutcome, prof: Profile, quiet: bool) -> None:
    console.print(
        f"{_headline(o, bool(prof.acceptance))} - {o.completed}/{o.planned} cycles in "
        f"{escape(str(o.folder))}",
        highlight=False,
        markup=True,
    )
    if o.reason:
        console.print(f"  {o.reason}", highlight=False)
    s = o.summary.statistics
    link = _link_line(s)
    if link:
        console.print(link, highlight=False)
    end = o.summary.end
    if end is not None and end.how in ("specimen-failure", "limit-stop"):
        console.print(f"  the test ended at cycle {end.cycle}: {end.reason}", highlight=False)
    for note in o.summary.notes:
        console.print(f"  {note}", highlight=False)
    if not quiet and o.completed:
        console.print(_table(o, o.summary.paper_benchmark, prof))
    if o.status == FAILED_ACCEPTANCE:
        lst = o.verdict["failing_cycle_list"]
        more = "" if len(lst) >= o.verdict["failing_cycles"] else " ..."
        console.print(
            f"  failing cycles: {', '.join(map(str, lst[:20]))}{more} "
            f"(all in {RunFolder(o.folder).summary_path})",
            highlight=False,
        )
    if o.status in (INTERRUPTED, ABORTED):
        console.print(
            f"  every completed cycle is kept; resume with:\n"
            f"    fatigue-bench run --resume {shlex.quote(str(o.folder))}",
            highlight=False,
        )


@contextlib.contextmanager
def drawing_progress(said: list[str]):
    """A report being drawn, with its progress: on a terminal, a bar of the figures drawn
    so far (gone when done); elsewhere, silent. Yields the callback the drawing tells;
    ``said`` receives the closing words ("12 figures in 3.1 s")."""
    t0, seen = time.monotonic(), [0]

    def tell(done: int, total: int) -> None:
        seen[0] = total
        if bar is not None:
            bar.update(task, completed=done, total=total)

    bar = task = None
    if err_console.is_terminal:
        bar = Progress(TextColumn("  drawing the report"), BarColumn(), MofNCompleteColumn(),
                       TextColumn("figures"), console=err_console, transient=True)  # fmt: skip
        task = bar.add_task("figures", total=None)
    with bar if bar is not None else contextlib.nullcontext():
        yield tell
    said.append(f"{seen[0]} figures in {time.monotonic() - t0:.1f} s")
