"""``report`` and ``plot``: figures and reports from stored run folders, without re-running."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..profile import InputError
from .app import app, console
from .options import JunitOption


@app.command()
def report(
    run_dirs: Annotated[list[Path], typer.Argument(help="One run folder, or several to compare.")],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Folder for the report (default: "
            "the run folder; for a comparison, "
            "./comparison-report).",
        ),
    ] = None,
    junit: JunitOption = None,
    export: Annotated[
        Path | None,
        typer.Option(
            "--export",
            metavar="FILE",
            help="Also write the run's per-cycle table to FILE as CSV for a lab's tools: "
            "a row of names, a row of units, then one row per cycle.",
        ),
    ] = None,
) -> None:
    """Rebuild report.html and summary.md of a run, or compare several runs; on a sweep
    folder, rebuild the sweep's report and print its S-N fits (a study of specimens)."""
    from ..outputs.report import build_comparison, build_report

    for option, given in (("--junit", junit), ("--export", export)):
        if given is not None and len(run_dirs) != 1:
            raise InputError.single(option, "is of one run: give one run folder")
    if len(run_dirs) == 1 and (run_dirs[0] / "sweep.json").is_file():
        from .sweep_flow import report_sweep

        report_sweep(run_dirs[0])
        return
    said: list[str] = []
    if len(run_dirs) == 1:
        from .run_display import drawing_progress

        with drawing_progress(said) as progress:
            paths = build_report(run_dirs[0], out, progress)
        if junit is not None:
            from ..outputs.junit import write_junit

            console.print(f"wrote {write_junit(run_dirs[0], junit)}", highlight=False)
        if export is not None:
            from ..outputs.export import export_csv

            try:
                path, rows = export_csv(run_dirs[0], export)
            except OSError as exc:
                raise InputError.single(
                    "--export", f"{export}: cannot be written ({exc.strerror or exc})"
                ) from None
            console.print(f"wrote {path} ({rows} cycles, a units row)", highlight=False)
    else:
        paths = build_comparison(run_dirs, out or Path("comparison-report"))
    drawn = f" ({said[0]})" if said else ""
    console.print(
        f"wrote {paths['report']} and {paths['summary']}{drawn}", highlight=False, soft_wrap=True
    )


@app.command()
def plot(
    run_dir: Annotated[Path, typer.Argument(help="A run folder.")],
    cycle: Annotated[int, typer.Option("--cycle", help="A cycle with a stored trace.")],
    out: Annotated[
        Path | None, typer.Option("--out", help="PNG file (default: RUN_DIR/figures/cycle-N.png).")
    ] = None,
) -> None:
    """Draw one cycle's tracking, errors and control signal into one PNG."""
    from ..outputs.cycle_plots import cycle_overview
    from ..outputs.run_data import _u_max, load_run, writable_dir

    run = load_run(run_dir)
    kept = run.record.traced_cycles()
    if cycle not in kept:
        raise InputError.single(
            "--cycle",
            f"cycle {cycle} has no stored trace in {run_dir}; "
            f"valid: {', '.join(map(str, kept)) or 'none'} (list more "
            "cycles in campaign.trace_cycles)",
        )
    path = out or run_dir / "figures" / f"cycle-{cycle:06d}.png"
    if path.suffix.lower() != ".png":
        raise InputError.single(str(path), "must be a .png file")
    writable_dir(path.parent)
    cycle_overview(run.record.trace(cycle), cycle, path, _u_max(run), run.contact_label)
    console.print(f"wrote {path}", highlight=False, soft_wrap=True)
