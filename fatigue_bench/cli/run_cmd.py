"""``run``: the main job. A campaign of cycles into a run folder, with progress and a verdict."""

from __future__ import annotations

import shlex
import signal
import sys
import time
from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.console import Group
from rich.live import Live
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table
from rich.text import Text

from ..campaign.columns import HEADLINE, PAPER, STATISTICS
from ..campaign.rundir import RunFolder, new_run_dir
from ..campaign.runner import ABORTED, FAILED_ACCEPTANCE, INTERRUPTED, CampaignRunner, RunOutcome
from ..campaign.sweep import parse_assignment
from ..profile import InputError, load_profile
from ..profile.loader import apply_overrides
from ..profile.schema import Profile
from .app import (
    EXIT_ABORTED,
    EXIT_FAILED_ACCEPTANCE,
    EXIT_OK,
    app,
    console,
    err_console,
    parse_host_port,
)


def _with_overrides(profile: Profile, cycles: int | None, seed: int | None) -> Profile:
    camp = profile.campaign.model_copy(
        update={k: v for k, v in (("cycles", cycles), ("seed", seed)) if v is not None}
    )
    return profile.model_copy(update={"campaign": camp})


def _settings(items: list[str]) -> dict:
    """``--set KEY=VALUE`` options as {key: value}, each value read as a YAML scalar."""
    import yaml

    out = {}
    for text in items:
        key, value = parse_assignment("--set", text, "references.switch.threshold_m=0.2265")
        try:
            out[key] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise InputError.single(
                "--set", f"'{text}': the value is not a YAML scalar (a number, true/false, text)"
            ) from None
    return out


@app.command()
def run(
    profile: Annotated[
        str | None,
        typer.Argument(
            help="Profile file or bundled name (default: brun2000, the paper's benchmark)."
        ),
    ] = None,
    cycles: Annotated[
        int | None,
        typer.Option("--cycles", min=1, help="Number of cycles (overrides the profile)."),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", help="Run folder to create (default: reports/<profile>-<UTC timestamp>)."
        ),
    ] = None,
    seed: Annotated[
        int | None,
        typer.Option("--seed", min=0, help="Seed of the sensor noise (overrides the profile)."),
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option(
            "--resume", help="Continue the run in this folder from its last completed cycle."
        ),
    ] = None,
    quiet: Annotated[
        bool, typer.Option("--quiet", help="No progress display; print the verdict only.")
    ] = False,
    plant: Annotated[
        str | None,
        typer.Option(
            "--plant",
            help="simulated (the default), or udp://HOST:PORT for a bench (or "
            "'fatigue-bench emulate') behind the hardware link; a resumed run "
            "goes on on its own plant.",
        ),
    ] = None,
    no_report: Annotated[
        bool,
        typer.Option(
            "--no-report",
            help="Do not draw the figures and report.html at "
            "the end (outputs.report: false does the same).",
        ),
    ] = False,
    settings: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="KEY=VALUE: set a dotted profile key for this run, e.g. "
            "references.switch.threshold_m=0.2265 (repeatable; stored in the run's profile.yaml).",
        ),
    ] = None,
) -> None:
    """Run a fatigue campaign (on the simulated bench unless --plant) and judge every cycle."""
    if resume is not None:
        if profile is not None or seed is not None or out is not None or settings:
            raise InputError.single(
                "--resume",
                "takes the run's own profile.yaml, seed and "
                "folder: give no PROFILE, --seed, --set or --out with it",
            )
        folder = RunFolder.open(resume)
        manifest = folder.read_manifest()
        ran_on = manifest.get("plant", "simulated")
        if plant is None:
            plant = ran_on
        elif _plant_kind(plant) != _plant_kind(ran_on):
            raise InputError.single(
                "--plant",
                f"'{plant}': {resume} ran on '{ran_on}'; a run resumes on the same kind "
                f"of bench (leave --plant out, or give another address of the same kind)",
            )
        prof = load_profile(resume / "profile.yaml")
        prof = _with_overrides(prof, cycles, None)
        ended = manifest.get("end") or {}
        if ended.get("how") in ("specimen-failure", "limit-stop"):
            raise InputError.single(
                str(resume),
                f"ended at cycle {ended['cycle']} ({ended['reason']}): nothing to resume",
            )
        done = folder.completed_cycles()
        planned = prof.campaign.cycles
        if done >= planned:
            raise InputError.single(
                str(resume),
                f"is already complete ({done} of {planned} cycles): nothing to "
                "resume; give --cycles N with N > {done} to extend it".replace("{done}", str(done)),
            )
    else:
        prof = load_profile(profile or "brun2000")
        if settings:
            prof = apply_overrides(prof, _settings(settings), label="--set")
        prof = _with_overrides(prof, cycles, seed)
        target = out if out is not None else new_run_dir(Path(prof.outputs.directory), prof.name)
        folder = RunFolder.create(target)
        planned = prof.campaign.cycles
    plant = plant or "simulated"
    if not quiet and resume is None:
        from ..plant.design_report import switch_warning

        note = switch_warning(prof)
        if note:
            err_console.print(f"[yellow]note[/]: {escape(note)}", highlight=False, markup=True)
    command = shlex.join(["fatigue-bench", *sys.argv[1:]])
    factory = _bench_factory(plant)
    runner = CampaignRunner(
        prof,
        folder,
        planned,
        resume=resume is not None,
        command=command,
        bench_factory=factory,
        plant=plant,
    )

    stop = {"flag": False}

    def _on_signal(signum, _frame):
        stop["flag"] = True

    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        outcome = _run_with_display(runner, prof, planned, quiet, lambda: stop["flag"])
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    _report(outcome, prof, quiet)
    if prof.outputs.report and not no_report and outcome.completed:
        from ..outputs.report import build_report

        try:
            paths = build_report(outcome.folder)
            console.print(f"  report: {paths['report']}", highlight=False, soft_wrap=True)
        except KeyboardInterrupt:
            err_console.print(
                f"  report skipped (interrupted); the data is intact: draw it "
                f"with 'fatigue-bench report {outcome.folder}'",
                highlight=False,
            )
            raise typer.Exit(EXIT_ABORTED) from None
        except Exception as exc:  # noqa: BLE001  (the data is safe; say so and go on)
            err_console.print(
                f"  the report could not be drawn ({type(exc).__name__}: {exc}); "
                f"the data is intact: rebuild it with 'fatigue-bench report "
                f"{outcome.folder}'",
                highlight=False,
            )
    if outcome.status in (INTERRUPTED, ABORTED):
        raise typer.Exit(EXIT_ABORTED)
    if outcome.status == FAILED_ACCEPTANCE:
        raise typer.Exit(EXIT_FAILED_ACCEPTANCE)
    raise typer.Exit(EXIT_OK)


def _plant_kind(plant: str) -> str:
    """simulated, udp, or a plug-in's name: what must match for a run to resume."""
    if plant == "simulated":
        return plant
    return "udp" if plant.startswith("udp://") else plant.partition(":")[0]


def _bench_factory(plant: str):
    from ..campaign.engine import SimulatedBench

    if plant == "simulated":
        return SimulatedBench
    if plant.startswith("udp://"):
        from ..link.host import LinkedBench

        host, port = parse_host_port("--plant", plant, "udp://127.0.0.1:5555", "udp://")
        return lambda prof: LinkedBench(prof, host, port)
    from ..campaign.backend import plugin_factory

    name, _, argument = plant.partition(":")
    return plugin_factory(name, argument)


def _run_with_display(
    runner: CampaignRunner, prof: Profile, planned: int, quiet: bool, should_stop
) -> RunOutcome:
    if quiet:
        return runner.run(should_stop)
    unit = STATISTICS[prof.campaign.worst_statistic][0]
    # two lines, each within 80 columns: the progress, then the running worst and verdict
    bar = Progress(
        TextColumn(f"[bold]{escape(prof.name)}[/]"),
        BarColumn(bar_width=30),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeRemainingColumn(),
        console=err_console,
    )
    status = _StatusLine()
    with Live(Group(bar, status), console=err_console, refresh_per_second=10, transient=False):
        task = bar.add_task("cycles", total=planned, rate="")
        last = {"t": 0.0}

        def on_cycle(p):
            now = time.perf_counter()
            if now - last["t"] < 0.1 and p.done < p.planned:
                return
            last["t"] = now
            rate = (p.done - p.first_cycle + 1) / max(now - p.started, 1e-9)
            acc = "[green]all pass[/]" if not p.failing else f"[red]{p.failing} failing[/]"
            bar.update(task, completed=p.done, rate=f"{rate:.0f} cycles/s")
            status.text = Text.from_markup(
                f"  worst {p.worst_name} {p.worst_value:.3g} {unit} (cycle {p.worst_cycle}), {acc}"
            )

        bar.update(task, completed=runner_done(runner))
        outcome = runner.run(should_stop, on_cycle)
        bar.update(task, completed=outcome.completed)
    if not err_console.is_terminal:  # a terminal gets its line break from the display
        err_console.line()
    return outcome


class _StatusLine:
    """A line under the progress bar that the display redraws with it."""

    def __init__(self) -> None:
        self.text = Text("")

    def __rich__(self) -> Text:
        return self.text


def runner_done(runner: CampaignRunner) -> int:
    return runner.folder.completed_cycles() if runner.resume else 0


def _report(o: RunOutcome, prof: Profile, quiet: bool) -> None:
    head = {
        "completed": "[green]completed: every cycle passed[/]",
        FAILED_ACCEPTANCE: "[red]completed, but failed acceptance[/]",
        INTERRUPTED: "[yellow]interrupted[/]",
        ABORTED: "[red]aborted[/]",
    }[o.status]
    console.print(
        f"{head} - {o.completed}/{o.planned} cycles in {escape(str(o.folder))}",
        highlight=False,
        markup=True,
    )
    if o.reason:
        console.print(f"  {o.reason}", highlight=False)
    jit = o.summary["statistics"].get("jitter_p99_us", {})
    if jit.get("count"):
        s = o.summary["statistics"]
        console.print(
            f"  real-time link: p99 jitter {jit['max']:.0f} us at worst (median "
            f"{s['jitter_p50_us']['mean']:.0f} us), {s['late_commands']['mean'] * o.completed:.0f} "  # noqa: E501
            f"late commands, {s['lost_frames']['mean'] * o.completed:.0f} lost frames",
            highlight=False,
        )
    end = o.summary.get("end", {})
    if end.get("how") == "run-out" and end.get("cycle") == o.planned:
        pass
    elif end.get("how") in ("specimen-failure", "limit-stop"):
        console.print(f"  the test ended at cycle {end['cycle']}: {end['reason']}", highlight=False)
    if not quiet and o.completed:
        stats = o.summary["statistics"]
        t = Table(
            title="Per-cycle statistics over the campaign",
            title_justify="left",
            box=box.SIMPLE_HEAD,
            pad_edge=False,
        )
        t.add_column("statistic", no_wrap=True)
        for col in ("mean", "max", "at #", "limit", "fail", "paper"):
            t.add_column(col, justify="right", no_wrap=True)
        for name in HEADLINE:
            s = stats.get(name, {})
            if not s.get("count"):
                continue
            lim = prof.acceptance.get(name)
            lim_s = (
                ""
                if lim is None
                else " ".join(
                    x
                    for x in (
                        f">={lim.min:g}" if lim.min is not None else "",
                        f"<={lim.max:g}" if lim.max is not None else "",
                    )
                    if x
                )
            )
            fail = o.verdict["limits"].get(name, {}).get("failing_cycles", "")
            t.add_row(
                f"{name}",
                f"{s['mean']:.3g}",
                f"{s['max']:.3g}",
                str(s["cycle_of_max"]),
                lim_s,
                Text(str(fail), style="red" if fail else ""),
                PAPER.get(name, ""),
            )
        console.print(t)
    if o.status == FAILED_ACCEPTANCE:
        lst = o.verdict["failing_cycle_list"]
        more = "" if len(lst) >= o.verdict["failing_cycles"] else " ..."
        console.print(
            f"  failing cycles: {', '.join(map(str, lst[:20]))}{more} "
            f"(all in {o.folder / 'summary.json'})",
            highlight=False,
        )
    if o.status in (INTERRUPTED, ABORTED):
        console.print(
            f"  every completed cycle is kept; resume with:\n"
            f"    fatigue-bench run --resume {shlex.quote(str(o.folder))}",
            highlight=False,
        )
