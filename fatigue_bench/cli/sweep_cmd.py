"""``sweep``: many campaigns over a grid or a random dispersion, on dask."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Annotated

import typer

from ..profile import InputError
from .app import EXIT_ABORTED, app, console, err_console
from .options import parse_assignment


@app.command()
def sweep(
    profile: Annotated[
        str | None, typer.Argument(help="Base profile (file or bundled name).")
    ] = None,
    vary: Annotated[
        list[str] | None,
        typer.Option(
            "--vary",
            help="KEY=V1,V2,... or KEY=START:STOP:STEP (a dotted profile key); repeat for a grid.",
        ),
    ] = None,
    samples: Annotated[
        int,
        typer.Option("--samples", min=1, help="Random variants per grid point (with --disperse)."),
    ] = 1,
    disperse: Annotated[
        list[str] | None,
        typer.Option("--disperse", help="KEY=+-X%: draw KEY uniformly within X % of its value."),
    ] = None,
    cycles: Annotated[
        int | None, typer.Option("--cycles", min=1, help="Cycles per variant.")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", help="Sweep folder (default: reports/sweep-<profile>-<UTC timestamp>)."
        ),
    ] = None,
    scheduler: Annotated[
        str,
        typer.Option(
            "--scheduler",
            help="processes (this machine) or the address of a dask scheduler, tcp://HOST:PORT.",
        ),
    ] = "processes",
    workers: Annotated[
        int, typer.Option("--workers", min=1, help="Local processes (default: all cores).")
    ] = os.cpu_count() or 1,
    study: Annotated[
        Path | None,
        typer.Option(
            "--study", help="A study file (YAML: profile, cycles, vary, disperse, samples, metric)."
        ),
    ] = None,
    metric: Annotated[
        str | None,
        typer.Option("--metric", help="The statistic of interest, e.g. force_max_err_n_max."),
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option(
            "--resume", help="Continue this sweep folder; completed variants are skipped."
        ),
    ] = None,
    quiet: Annotated[
        bool,
        typer.Option("--quiet", help="No progress display; print the outcome only."),
    ] = False,
) -> None:
    """Run a sweep of variants of a profile and compare them."""
    from ..campaign import sweep as sw
    from ..campaign.inputs import load_checked
    from ..campaign.rundir import new_run_dir
    from ..campaign.study import Study, load_study
    from ..outputs.sweep_report import build_sweep_report
    from ..spec.statistics import HEADLINE

    st, st_grid, st_disp = load_study(study) if study and resume is None else (Study(), {}, {})
    chosen = metric or st.metric or "force_max_err_n_max"
    metrics = [f"{name}_{agg}" for name in HEADLINE for agg in ("mean", "max")]
    if chosen not in metrics:  # said before the sweep runs, not after
        raise InputError.single(
            "--metric",
            f"'{chosen}' is not a column of the sweep table; valid: {', '.join(metrics)}",
        )
    if resume is not None:
        spec = sw.read_spec(resume)
        folder = resume
    else:
        base = load_checked(profile or st.profile or "brun2000")
        grid = {}
        for item in vary or []:
            key, text = parse_assignment("--vary", item)
            grid[key] = sw.parse_values(key, text)
        for key, values in st_grid.items():
            grid.setdefault(key, values)
        disp = {}
        for item in disperse or []:
            key, text = parse_assignment("--disperse", item)
            disp[key] = sw.parse_dispersion(text)
        for key, frac in st_disp.items():
            disp.setdefault(key, frac)
        n_samples = samples if samples > 1 else st.samples
        if disp and n_samples < 2:
            n_samples = 2
        seed = base.campaign.seed if st.seed is None else st.seed
        ncyc = cycles or st.cycles or base.campaign.cycles
        label = f"--vary or {study}" if study else "--vary"
        variants = sw.build_variants(base, grid, disp, n_samples, seed, label)
        folder = out or new_run_dir(Path(base.outputs.directory), f"sweep-{base.name}")
        if folder.exists() and any(folder.iterdir()):
            raise InputError.single(
                str(folder),
                "already exists and is not empty: a sweep "
                f"folder is never overwritten; continue it with --resume "
                f"{folder}",
            )
        folder.mkdir(parents=True, exist_ok=True)
        spec = sw.SweepSpec(
            base.model_dump(mode="json"),
            ncyc,
            variants,
            {k: list(v) for k, v in grid.items()},
            disp,
            n_samples,
            seed,
        )
        sw.write_spec(folder, spec)
    keys = sorted({k for v in spec.variants for k in v["params"]})
    console.print(
        f"sweep of {len(spec.variants)} variants x {spec.cycles} cycles on "
        f"{scheduler}{f' ({workers} workers)' if scheduler == 'processes' else ''} into {folder}",
        highlight=False,
    )
    try:
        if quiet:
            table = sw.execute(folder, spec, scheduler, workers)
        else:
            table = _execute_with_display(folder, spec, scheduler, workers, keys, chosen)
    except KeyboardInterrupt:
        _interrupted(folder)
    if stopped := sw.interrupted(table):
        _interrupted(folder, f" ({stopped} of {len(table)} variants stopped or not started)")
    page = build_sweep_report(folder, table, keys, chosen)
    ran = table["status"].isin(sw.DONE).sum()
    console.print(
        f"{ran} of {len(table)} variants ran; table: {folder / 'variants.parquet'}; report: {page}",
        highlight=False,
    )
    bad = table[~table["status"].isin(sw.DONE)]
    for _, r in bad.iterrows():
        console.print(f"  {r['id']}: {r['status']}: {r['reason']}", highlight=False)
    if len(table) and ran:
        ok = table[table["status"].isin(sw.DONE)]
        b = ok.loc[ok[chosen].idxmin()]
        console.print(
            f"  smallest {chosen}: {b[chosen]:.4g} at "
            + ", ".join(f"{k} = {b[k]}" for k in keys)
            + f" ({b['id']})",
            highlight=False,
        )


def _interrupted(folder: Path, detail: str = "") -> None:
    err_console.print(
        f"interrupted{detail}: every completed cycle of every variant is kept in {folder}; "
        f"continue with 'fatigue-bench sweep --resume {folder}'",
        highlight=False,
    )
    raise typer.Exit(EXIT_ABORTED)


def _execute_with_display(folder, spec, scheduler, workers, keys, chosen):
    """Run the sweep under a progress bar; one line per variant as it finishes."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from ..campaign import sweep as sw

    bar = Progress(
        TextColumn("[bold]sweep[/]"),
        BarColumn(bar_width=30),
        MofNCompleteColumn(),
        TextColumn("variants"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=err_console,
    )
    started = time.perf_counter()
    with bar:
        task = bar.add_task("variants", total=len(spec.variants))

        def on_variant(row: dict) -> None:
            params = ", ".join(f"{k.rsplit('.', 1)[-1]}={row.get(k)}" for k in keys)
            value = row.get(chosen)
            figure = f"{chosen} {value:.4g}" if isinstance(value, float) else row.get("reason", "")
            bar.console.print(
                f"  {row['id']} {row['status']:<17} {params}  {figure}"[:200],
                highlight=False,
            )
            bar.advance(task)

        table = sw.execute(folder, spec, scheduler, workers, on_variant)
    err_console.print(f"  {len(table)} variants in {time.perf_counter() - started:.1f} s")
    return table
