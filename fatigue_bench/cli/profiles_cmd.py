"""``validate``, ``show`` and ``profiles``: look at profiles without running anything."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from ..profile.errors import InputError
from .app import EXIT_BAD_INPUT, app, console, report_input_error
from .options import SetOption
from .options import settings as parse_settings


def _load_cycles(frc) -> str:
    w = frc.waveform
    if w is None:
        return ""
    if w.blocks is not None or w.history is not None:
        return (f" with {w.total_cycles()} {w.shape} load cycles at {w.frequency_hz:g} Hz in "
                f"{w.programme_text()}")  # fmt: skip
    return (f" with {w.cycles} {w.shape} load cycles at {w.frequency_hz:g} Hz down to "
            f"{w.valley_n(frc.plateau_n):g} N")  # fmt: skip


@app.command()
def validate(
    profiles: Annotated[list[str], typer.Argument(help="Profile files or bundled names.")],
    settings: SetOption = None,
    valve: Annotated[
        bool,
        typer.Option(
            "--valve",
            help="Also check that the card's valve can follow the moves, as run does (the "
            "plant run backwards along them: this takes the compiled plant, seconds where "
            "validate alone takes a fraction of one).",
        ),
    ] = False,
) -> None:
    """Check profiles (schema and physics, with any --set keys); print a summary of each."""
    from ..campaign.assembly import profile_notes
    from ..campaign.inputs import load_for_run
    from ..references.motion import DoubleS

    failed = 0
    sets = parse_settings(settings)
    for spec in profiles:
        try:
            prof = load_for_run(spec, sets)
        except InputError as exc:
            report_input_error(exc)
            failed += 1
            continue
        pos, frc = prof.references.position, prof.references.force
        move = DoubleS(pos.start_m, pos.end_m, pos.v_max_m_s, pos.a_max_m_s2, pos.j_max_m_s3)
        s = prof.bench.structure
        console.print(
            f"[green]ok[/] {escape(str(spec))}: '{escape(prof.name)}', "
            f"{prof.campaign.cycles} cycles"
            f"{' in one contact (a segment each)' if prof.campaign.in_contact else ''}, "
            f"move {pos.start_m * 1e3:+.1f} -> {pos.end_m * 1e3:+.1f} mm "
            f"in {move.duration_s:.3f} s, "
            f"plateau {frc.plateau_n:g} N{_load_cycles(frc)} on a {s.kind} structure at "
            f"{s.position_m * 1e3:+.1f} mm, "
            f"switch at {prof.references.switch.threshold_m * 1e3:+.2f} mm, "
            f"T = {prof.control.sample_period_s * 1e3:g} ms, "
            f"{len(prof.acceptance)} acceptance limit(s)",
            highlight=False,
            markup=True,
        )
        for note in profile_notes(prof, valve=valve):
            console.print(f"  [yellow]note[/]: {escape(note)}", highlight=False, markup=True)
    if failed:
        raise typer.Exit(EXIT_BAD_INPUT)


@app.command()
def show(
    profile: Annotated[str, typer.Argument(help="Profile file or bundled name.")],
    settings: SetOption = None,
) -> None:
    """Print the fully resolved profile (and any --set keys) as YAML, every default filled in."""
    from ..campaign.inputs import load_for_run
    from ..profile.dump import dump_profile

    prof = load_for_run(profile, parse_settings(settings))
    typer.echo(dump_profile(prof), nl=False)
    differs = prof.plant_differences()
    if differs:
        typer.echo("# the plant the simulation and the emulator run differs from the card")
        typer.echo("# (bench:, what the controller is designed on) in:")
        for key, (card, plant) in differs.items():
            typer.echo(f"#   {key}: {card!r} on the card, {plant!r} in the plant")


@app.command("profiles")
def list_profiles() -> None:
    """List the bundled profiles with one line each."""
    from ..profile.loader import bundled_profiles
    from ..profile.yaml_source import load as load_yaml

    table = Table("name", "description", box=None)
    for name, path in bundled_profiles().items():
        try:
            data, _ = load_yaml(path)
            desc = str(data.get("description", ""))
        except InputError:
            desc = "(unreadable)"
        table.add_row(name, desc)
    console.print(table)
