"""``run``: the main job. A campaign of cycles into a run folder, with progress and a verdict."""

from __future__ import annotations

import shlex
import signal
import sys
from pathlib import Path
from typing import Annotated

import typer

from .app import EXIT_ABORTED, EXIT_FAILED_ACCEPTANCE, EXIT_OK, app, console
from .options import JunitOption, PlantOption, SetOption

_STOP = {"flag": False}


_Profile = Annotated[
    str | None,
    typer.Argument(help="Profile file or bundled name (default: brun2000, the paper's benchmark)."),
]
_Cycles = Annotated[
    int | None, typer.Option("--cycles", help="Number of cycles (overrides the profile).")
]
_Out = Annotated[
    Path | None,
    typer.Option(
        "--out", help="Run folder to create (default: reports/<profile>-<UTC timestamp>)."
    ),
]
_Seed = Annotated[
    int | None, typer.Option("--seed", help="Seed of the sensor noise (overrides the profile).")
]
_Resume = Annotated[
    Path | None,
    typer.Option(
        "--resume",
        help="Continue the run in this folder from its last completed cycle (or finish it).",
    ),
]
_Identify = Annotated[
    bool,
    typer.Option(
        "--identify",
        help="Identify the bench first (fatigue-bench identify, into a folder beside the "
        "run's) and design the controller on what was found.",
    ),
]
_Quiet = Annotated[
    bool, typer.Option("--quiet", help="No progress display; print the verdict only.")
]
_OnEnd = Annotated[
    str | None,
    typer.Option(
        "--on-end",
        metavar="COMMAND",
        help="Run COMMAND (through the shell) when the run ends, however it ends, with "
        "FATIGUE_BENCH_STATUS, _EXIT_CODE, _RUN_DIR, _SUMMARY, _FAILED_LIMITS and more in "
        "its environment: a lab's mail or chat script.",
    ),
]
_NoReport = Annotated[
    bool,
    typer.Option(
        "--no-report",
        help="Do not draw the figures and report.html at the end "
        "(outputs.report: false does the same).",
    ),
]


def _drop_stale_report(folder: Path) -> None:
    """A run that draws no report of its own leaves none of an earlier state behind (one
    drawn before a resume, or while the run went on): it would say the wrong thing."""
    stale = [n for n in ("report.html", "summary.md") if (folder / n).is_file()]
    for name in stale:
        (folder / name).unlink()
    if stale:
        console.print(
            f"  removed {' and '.join(stale)}, drawn before the run's end (out of date); "
            f"draw the report with: fatigue-bench report {folder}",
            highlight=False,
            soft_wrap=True,
        )


@app.command()
def run(
    profile: _Profile = None,
    cycles: _Cycles = None,
    out: _Out = None,
    seed: _Seed = None,
    resume: _Resume = None,
    quiet: _Quiet = False,
    plant: PlantOption = None,
    no_report: _NoReport = False,
    settings: SetOption = None,
    junit: JunitOption = None,
    identify: _Identify = False,
    on_end: _OnEnd = None,
) -> None:
    """Run a fatigue campaign (on the simulated bench unless --plant) and judge every cycle."""
    if plant in (None, "simulated"):  # on an empty compile cache: before the imports
        from ..sim.aside import compile_aside

        compile_aside()
    from .run_flow import draw_report, open_session, preload_report, run_session, write_junit_for

    command = shlex.join(["fatigue-bench", *sys.argv[1:]])
    session, prof = open_session(
        profile, cycles, out, seed, resume, plant, settings, command, identify
    )
    if prof.outputs.report and not no_report:
        preload_report()
    old = {
        s: signal.signal(s, lambda *_: _STOP.update(flag=True))
        for s in (signal.SIGINT, signal.SIGTERM)
    }
    try:  # a Ctrl-C before the report (the run's end, the JUnit file) only sets the flag
        outcome = run_session(session, prof, quiet, lambda: _STOP["flag"])
        if junit is not None:
            write_junit_for(outcome.folder, junit)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    code = {"interrupted": EXIT_ABORTED, "aborted": EXIT_ABORTED,
            "failed-acceptance": EXIT_FAILED_ACCEPTANCE}.get(outcome.status, EXIT_OK)  # fmt: skip
    try:
        if prof.outputs.report and not no_report and outcome.completed:
            draw_report(outcome.folder, interrupted=outcome.status == "interrupted")
        else:
            _drop_stale_report(outcome.folder)
    except typer.Exit as exc:  # the report skipped with Ctrl-C
        code = exc.exit_code
        raise
    finally:  # told however the run ends
        if on_end:
            from .on_end import run_on_end

            run_on_end(on_end, outcome, prof.name, code)
    raise typer.Exit(code)
