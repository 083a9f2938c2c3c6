"""``sweep``: many campaigns over a grid or a random dispersion, on dask."""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer

from .app import app
from .options import parse_assignment

CORES = os.cpu_count() or 1
_Profile = Annotated[str | None, typer.Argument(help="Base profile (file or bundled name).")]
_Vary = Annotated[
    list[str] | None,
    typer.Option(
        "--vary",
        metavar="KEY=VALUES",
        help="KEY=V1,V2,... or KEY=START:STOP:STEP (a dotted profile key); repeat for a grid.",
    ),
]
_Samples = Annotated[
    int,
    typer.Option("--samples", min=1, help="Random variants per grid point (with --disperse)."),
]
_Disperse = Annotated[
    list[str] | None,
    typer.Option(
        "--disperse",
        metavar="KEY=+-X%",
        help="KEY=+-X%: draw KEY uniformly within X % of its value; KEY=+-X: within X "
        "of it, in its own unit (+-0.002 on a position in m); KEY=lognormal(S): "
        "ln(KEY) normal with standard deviation S, the value as median.",
    ),
]
_Cycles = Annotated[int | None, typer.Option("--cycles", min=1, help="Cycles per variant.")]
_Out = Annotated[
    Path | None,
    typer.Option("--out", help="Sweep folder (default: reports/sweep-<profile>-<UTC timestamp>)."),
]
_Scheduler = Annotated[
    str,
    typer.Option(
        "--scheduler",
        help="processes (this machine) or the address of a dask scheduler, tcp://HOST:PORT.",
    ),
]
_Workers = Annotated[
    int, typer.Option("--workers", min=1, help="Local processes (default: all cores).")
]
_Study = Annotated[
    Path | None,
    typer.Option(
        "--study", help="A study file (YAML: profile, cycles, vary, disperse, samples, metric)."
    ),
]
_Metric = Annotated[
    str | None,
    typer.Option(
        "--metric",
        help="The statistic the variants are ranked by, e.g. force_max_err_n_max (default: "
        "the worst cycle's error the profile judges: the force's, else the load's).",
    ),
]
_Resume = Annotated[
    Path | None,
    typer.Option("--resume", help="Continue this sweep folder; completed variants are skipped."),
]
_Quiet = Annotated[
    bool,
    typer.Option("--quiet", help="No progress display; print the outcome only."),
]


@app.command()
def sweep(
    profile: _Profile = None,
    vary: _Vary = None,
    samples: _Samples = 1,
    disperse: _Disperse = None,
    cycles: _Cycles = None,
    out: _Out = None,
    scheduler: _Scheduler = "processes",
    workers: _Workers = CORES,
    study: _Study = None,
    metric: _Metric = None,
    resume: _Resume = None,
    quiet: _Quiet = False,
) -> None:
    """Run a sweep of variants of a profile and compare them."""
    from ..sweep.plan import SweepRequest, plan, reopen
    from .sweep_flow import run_sweep

    command = shlex.join(["fatigue-bench", *sys.argv[1:]])
    if resume is not None:
        sweep_plan = reopen(resume, metric, command)
    else:
        request = SweepRequest(
            profile,
            dict(parse_assignment("--vary", v) for v in vary or []),
            dict(parse_assignment("--disperse", d) for d in disperse or []),
            samples,
            cycles,
            out,
            study,
            metric,
        )
        sweep_plan = plan(request, command)
    raise typer.Exit(run_sweep(sweep_plan, scheduler, workers, quiet))
