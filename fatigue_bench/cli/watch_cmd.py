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


@app.command()
def watch(run_dir: _RunDir, interval: _Interval = 1.0, once: _Once = False) -> None:
    """Follow a run from any terminal that sees its folder: progress, verdict, trends, link.

    It only reads the folder (the manifest and the cycle journal) and ends with the run.
    The exit code is the run's: 0 passed, 1 failed acceptance, 3 aborted or interrupted."""
    from rich.live import Live

    from ..outputs.watch import read_state, render
    from ..store.record import is_run_folder

    if not is_run_folder(run_dir):
        raise InputError.single(
            str(run_dir), "is not a run folder (no manifest): give the --out of a run"
        )
    state = read_state(run_dir)
    if once or not state.running:
        console.print(render(state))
    else:
        with Live(render(state), console=console, refresh_per_second=4) as live:
            while state.running:
                time.sleep(interval)
                state = read_state(run_dir, state)
                live.update(render(state))
    if state.status in ("aborted", "interrupted"):
        raise typer.Exit(EXIT_ABORTED)
    raise typer.Exit(EXIT_FAILED_ACCEPTANCE if state.failing else EXIT_OK)
