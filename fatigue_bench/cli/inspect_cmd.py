"""``inspect``: state what the inspection of a run's specimen found (where the failure
began, how it failed, by whom), for the test record."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..profile import InputError
from .app import app, console


@app.command()
def inspect(
    run_dir: Annotated[Path, typer.Argument(help="The folder of a finished run.")],
    failure_location: Annotated[str | None, typer.Option(
        "--failure-location", metavar="TEXT",
        help="Where the failure began (the fillet, 2 mm from the grip)")] = None,
    failure_mode: Annotated[str | None, typer.Option(
        "--failure-mode", metavar="TEXT",
        help="How it failed, as found (a fatigue crack, beach marks)")] = None,
    by: Annotated[str | None, typer.Option("--by", metavar="NAME",
                                           help="Who inspected the specimen")] = None,
    note: Annotated[str | None, typer.Option("--note", metavar="TEXT",
                                             help="Anything else the inspection found")] = None,
) -> None:  # fmt: skip
    """State what the inspection of a finished run's specimen found, for the test record
    (kept in RUN_DIR/inspection.json; 'fatigue-bench report RUN_DIR' draws it in). A field
    stated again replaces the last; the others stay."""
    from ..store.inspection import checked_text, write_inspection
    from ..store.rundir import RunFolder, utc_now

    stated = {("failure_location", "--failure-location"): failure_location,
              ("failure_mode_found", "--failure-mode"): failure_mode,
              ("inspected_by", "--by"): by, ("inspection_notes", "--note"): note}  # fmt: skip
    given = {k: checked_text(option, v) for (k, option), v in stated.items() if v is not None}
    if not given:
        raise InputError.single("inspect", "state at least one of --failure-location, "
                                "--failure-mode, --by, --note")  # fmt: skip
    manifest = RunFolder.open(run_dir).read().manifest
    if manifest.status == "running":
        raise InputError.single(str(run_dir), "is still running: inspect its specimen once "
                                "the run has ended")  # fmt: skip
    now = write_inspection(run_dir, {**given, "inspected_utc": utc_now()})
    console.print(f"inspection of {run_dir}: " + "; ".join(f"{k} = {v}" for k, v in now.items()),
                  markup=False, highlight=False)  # fmt: skip
    console.print(f"'fatigue-bench report {run_dir}' draws it into the test record",
                  markup=False, highlight=False)  # fmt: skip
