"""``identify``: an experiment on the bench, the model's parameters fitted to it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .app import EXIT_ABORTED, EXIT_FAILED_ACCEPTANCE, app, console, err_console
from .options import PlantOption, SetOption
from .options import settings as parse_settings


@app.command()
def identify(
    profile: Annotated[str, typer.Argument(help="Profile file or bundled name.")] = "brun2000",
    plant: PlantOption = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", help="Folder to write (default: reports/identify-<profile>-<UTC timestamp>)."
        ),
    ] = None,
    settings: SetOption = None,
) -> None:
    """Identify the bench: run an experiment on it (moves at several speeds, a held-out
    move, a gentle press; about 80 s of bench time), fit the model's parameters to what the
    sensors measured, each with its 95 % interval, and write identification.json, bench.yaml
    (a profile that extends PROFILE with the card found: run it to design on it) and
    report.html. Exit 3 when the bench stopped the experiment, 1 when the fit did not
    converge (no bench.yaml then)."""
    from ..campaign.inputs import load_for_run
    from ..store.rundir import new_run_dir

    prof = load_for_run(profile, parse_settings(settings))
    folder = out or new_run_dir(Path(prof.outputs.directory), f"identify-{prof.name}")
    found, paths = identify_into(prof, profile, plant or "simulated", folder)
    if "bench" not in paths:
        raise typer.Exit(EXIT_FAILED_ACCEPTANCE)
    console.print(
        f"card: {paths['bench']} (fatigue-bench run {paths['bench']} designs on it)",
        highlight=False,
    )


def identify_into(prof, spec: str, plant: str, folder: Path):
    """Identify ``prof``'s bench on ``plant`` into ``folder`` (made here), print what was
    found: ``(identification, paths written)``. Exit 3 when the bench stopped it."""
    from ..campaign.backend import BenchUnavailable
    from ..campaign.inputs import load_checked
    from ..identify.experiment import build_experiment
    from ..identify.run import IdentificationStopped, identify_on, write
    from ..outputs.identify_report import write_report
    from ..store.files import make_empty_folder
    from .benches import bench_factory

    build_experiment(prof)  # refused here, before anything moves, if it would not be safe
    factory = bench_factory(plant)
    make_empty_folder(folder, "identification folder", "give another --out")
    console.print(f"identifying {prof.name} on the {plant} bench into {folder}")
    try:
        found = identify_on(prof, factory, plant, folder)
    except BenchUnavailable as exc:
        err_console.print(f"error: {exc}", highlight=False)
        raise typer.Exit(EXIT_ABORTED) from None
    except IdentificationStopped as exc:
        err_console.print(
            f"the bench stopped the experiment after {exc.samples} samples: {exc}; what was "
            f"measured is in {folder / 'experiment.parquet'}; no fit was made",
            highlight=False,
        )
        raise typer.Exit(EXIT_ABORTED) from None
    paths = write(found, spec, load_checked(spec), folder)
    report = write_report(found, folder)
    _print(found)
    console.print(f"report: {report}", highlight=False)
    if "bench" not in paths:
        err_console.print(f"the fit did not converge ({found.fit.message}): no bench.yaml")
    return found, paths


def _print(found) -> None:
    from rich.table import Table

    table = Table("bench key", "card", "estimate", "95 % interval", "change", box=None)
    for e in found.fit.estimates:
        if e.identifiable:
            interval = f"{e.low:.4g} .. {e.high:.4g}"
            change = f"{(e.estimate - e.prior) / e.prior:+.1%}" if e.prior else ""
            table.add_row(e.parameter.key, f"{e.prior:.4g}", f"{e.estimate:.4g}", interval, change)
        else:
            table.add_row(e.parameter.key, f"{e.prior:.4g}", "(card)", "not identifiable", "")
    console.print(table)
    for name, err in found.validation["errors"].items():
        console.print(
            f"  held-out moves, {name} model: position {err['position_mm']:.3g} mm RMS, "
            f"pressures {err['pressure_kpa']:.3g} kPa RMS",
            highlight=False,
        )
