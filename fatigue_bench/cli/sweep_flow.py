"""The steps of ``sweep`` after parsing: run the variants with a display, report, judge."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from ..outputs.sweep_report import value_text
from ..sweep import runs as sw
from ..sweep.plan import SweepPlan
from .app import EXIT_ABORTED, console, err_console


def run_sweep(p: SweepPlan, scheduler: str, workers: int, quiet: bool) -> int:
    """Run the sweep ``p``; print its outcome; the exit code."""
    from ..outputs.sweep_report import build_sweep_report

    folder, spec, keys, metric = p.folder, p.spec, p.keys, p.metric
    console.print(
        f"sweep of {len(spec.variants)} variants x {spec.cycles} cycles on "
        f"{scheduler}{f' ({workers} workers)' if scheduler == 'processes' else ''} into {folder}",
        highlight=False,
    )
    try:
        if quiet:
            table = sw.execute(folder, spec, scheduler, workers)
        else:
            table = _execute_with_display(folder, spec, scheduler, workers, keys, metric)
    except KeyboardInterrupt:
        _interrupted(folder)
    if stopped := sw.interrupted(table):
        _interrupted(folder, f" ({stopped} of {len(table)} variants stopped or not started)")
    verdict = sw.judge(table, metric)
    page = build_sweep_report(folder, table, keys, metric)
    console.print(
        f"{verdict.ran} of {len(table)} variants ran; table: {folder / 'variants.parquet'}; "
        f"report: {page}",
        highlight=False,
    )
    for _, r in table[~table["status"].isin(sw.DONE)].iterrows():
        console.print(f"  {r['id']}: {r['status']}: {r['reason']}", highlight=False)
    failing = int((table["status"] == "failed-acceptance").sum())
    if failing:
        console.print(f"  {failing} variant(s) fail their acceptance limits", highlight=False)
    if verdict.best is not None:
        b = verdict.best
        console.print(
            f"  smallest {metric} among the passing variants: {b[metric]:.4g} at "
            + ", ".join(f"{k} = {value_text(b[k])}" for k in keys)
            + f" ({b['id']})",
            highlight=False,
        )
    elif verdict.ran:
        console.print("  no variant passes its acceptance limits", highlight=False)
    print_arms(table)
    print_sn_fits(folder, table)
    p.lock.release()
    return verdict.exit_code


def print_arms(table) -> None:
    """Each profile and design of the sweep: the share of its plants that pass."""
    from ..outputs.sweep_report import arm_summary, arm_text

    for a in arm_summary(table):
        stats = "; ".join(f"{c} median {m:.3g}, p95 {p:.3g}" for c, (m, p, _) in a["stats"].items()
                          if c != "failing_cycles")  # fmt: skip
        cannot = a["cannot_follow"]
        apart = a["variants"] - a["ran"] - cannot
        console.print(
            f"  {arm_text(a)}: {a['passed']} of {a['ran']} pass ({a['share']:.0%})"
            + (
                f"; {cannot} plant(s) cannot follow the moves, counted apart "
                f"({a['cannot_follow_passed']} passed anyway)"
                if cannot
                else ""
            )
            + (f", {apart} could not run" if apart else "")
            + (f"; {stats}" if stats else ""),
            highlight=False,
        )


def report_sweep(folder: Path) -> None:
    """``report SWEEP_DIR``: the sweep's report drawn again from its table, and its fits."""
    import pandas as pd

    from ..outputs.sweep_report import build_sweep_report
    from ..profile.errors import InputError

    spec = sw.read_spec(folder)
    table_path = folder / "variants.parquet"
    if not table_path.is_file():
        raise InputError.single(
            str(folder),
            "has no variants.parquet yet: the sweep has not ended; continue it with "
            f"'fatigue-bench sweep --resume {folder}'",
        )
    table = pd.read_parquet(table_path)
    keys = sorted({k for v in spec.variants for k in v["params"]})
    page = build_sweep_report(folder, table, keys, spec.metric or "force_max_err_n_max")
    console.print(f"wrote {page}", highlight=False, soft_wrap=True)
    print_arms(table)
    print_sn_fits(folder, table)


def print_sn_fits(folder: Path, table) -> None:
    """The S-N fit table of a sweep whose variants are specimens tested to the end."""
    from ..outputs.sn_report import fit_table_text
    from ..outputs.sweep_report import sweep_sn_study

    study = sweep_sn_study(folder, table)
    if study is not None:
        console.print(fit_table_text(study), highlight=False, soft_wrap=True)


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
            params = ", ".join(f"{k.rsplit('.', 1)[-1]}={value_text(row.get(k))}" for k in keys)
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
