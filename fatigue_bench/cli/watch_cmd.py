"""``watch``: a live view of a run in progress, from its folder alone."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from ..profile import InputError
from .app import EXIT_ABORTED, EXIT_FAILED_ACCEPTANCE, EXIT_OK, app, console

_RunDir = Annotated[Path, typer.Argument(help="The run folder (of a run going on, or done).")]
_Interval = Annotated[
    float, typer.Option("--interval", min=0.1, help="Seconds between looks at the folder.")
]
_Once = Annotated[bool, typer.Option("--once", help="Show the run as it is now, and end.")]
_Plots = Annotated[
    bool,
    typer.Option("--plots/--no-plots", help="On a terminal, draw the last cycle's load "
                 "against displacement and against time (a run with a load cell)."),
]  # fmt: skip
_Wait = Annotated[
    float,
    typer.Option(
        "--wait",
        min=0.0,
        metavar="SECONDS",
        help="How long to wait for the run's folder to appear (a first run on a new "
        "install compiles for a minute or more before it makes its folder).",
    ),
]


@app.command()
def watch(
    run_dir: _RunDir,
    interval: _Interval = 1.0,
    once: _Once = False,
    wait: _Wait = 300.0,
    plots: _Plots = True,
) -> None:
    """Follow a run from any terminal that sees its folder: progress, verdict, trends, link.

    It only reads the folder (the manifest and the cycle journal) and ends with the run;
    started before the run's folder exists, it waits for it (--wait). A run whose process
    died is shown as crashed. Written to a pipe or a file, it prints a line a cycle. The
    exit code is the run's: 0 passed, 1 failed acceptance, 3 aborted, interrupted or
    crashed."""
    from rich.live import Live

    from ..outputs.watch import progress_line, read_state, render

    _wait_for_folder(run_dir, 0.0 if once else wait)
    plots = plots and console.is_terminal  # the live trace read only to be drawn
    state = read_state(run_dir, live=plots)
    if once or not state.running:
        console.print(render(state, plots, console.width))
    elif console.is_terminal:
        view = lambda st: render(st, plots, console.width)  # noqa: E731
        with Live(view(state), console=console, refresh_per_second=4) as live:
            while state.running:
                time.sleep(interval)
                state = read_state(run_dir, state, plots)
                live.update(view(state))
    else:  # a pipe or a file: a line whenever a cycle is done, then the whole view
        shown = None
        while state.running:
            if (state.done, state.held is None) != shown:  # a cycle done, a hold begun or over
                console.print(progress_line(state), highlight=False, soft_wrap=True)
                shown = (state.done, state.held is None)
            time.sleep(interval)
            state = read_state(run_dir, state)
        console.print(render(state))
    if state.status in ("aborted", "interrupted", "crashed"):
        raise typer.Exit(EXIT_ABORTED)
    raise typer.Exit(EXIT_FAILED_ACCEPTANCE if state.failing else EXIT_OK)


def _wait_for_folder(run_dir: Path, wait_s: float) -> None:
    """Until ``run_dir`` is a run folder, for at most ``wait_s`` while it is yet to be made
    (missing, or empty); InputError then, or at once for a folder that is not a run's."""
    from ..store.record import is_run_folder
    from ..store.rundir import RunFolder

    end = time.monotonic() + wait_s
    said = False
    while not is_run_folder(run_dir):
        coming = not run_dir.exists() or (
            run_dir.is_dir()
            and (
                {p.name for p in run_dir.iterdir()} <= {"run.lock"}
                or RunFolder(run_dir).lock.writer_alive() is True
            )
        )  # a run makes it, takes its lock, then writes its files, the manifest last
        if time.monotonic() >= end or not coming:
            raise InputError.single(
                str(run_dir),
                "is not a run folder (no manifest): give the --out of a run"
                + (f" (waited {wait_s:g} s for it to appear)" if wait_s else ""),
            )
        if not said:
            console.print(f"waiting for {run_dir} to appear", highlight=False)
            said = True
        time.sleep(0.2)
