"""``simulate``: open-loop response of the bench to a voltage sequence from a CSV file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..profile import InputError
from .app import app, console

#: an input longer than this is worth a word (s)
LONG_INPUT_S = 60.0


@app.command()
def simulate(
    profile: Annotated[str, typer.Argument(help="Profile file or bundled name (the bench).")],
    input_csv: Annotated[Path, typer.Option("--input", help="CSV with columns t_s,u_v.")],
    out: Annotated[Path, typer.Option("--out", help="Output CSV file.")],
    y0_m: Annotated[
        float | None,
        typer.Option("--y0-m", help="Start position (m); default: the profile's start position."),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite --out if it exists.")] = False,
) -> None:
    """Open-loop response to a held voltage sequence, from rest, chambers at u = 0 equilibrium."""
    from ..campaign.inputs import load_checked
    from ..plant.params import BenchParams
    from ..plant.sensors import SensorParams
    from ..plant.simulate import hold_input, simulate_open_loop
    from ..profile.input_csv import read_voltage_csv

    if out.is_dir():
        raise InputError.single(str(out), "is a directory; give the output CSV file name")
    if out.exists() and not force:
        raise InputError.single(
            str(out), "exists already: give another --out, or --force to overwrite it"
        )
    prof = load_checked(profile)
    y0 = prof.references.position.start_m if y0_m is None else y0_m
    plant = prof.true_bench()
    half = plant.stroke_m / 2
    if not -half <= y0 <= half:
        raise InputError.single(
            "--y0-m", f"{y0} m is outside the stroke; valid: -{half} .. +{half} m"
        )
    t_in, u_in = read_voltage_csv(input_csv, plant.valve.u_max_v)
    if t_in[-1] > LONG_INPUT_S:  # a column of milliseconds, say
        console.print(
            f"note: {input_csv} runs to t = {t_in[-1]:g} s ({t_in[-1] / 60:.0f} min of bench "
            f"time, {t_in[-1] / prof.control.sample_period_s:.3g} samples): column t_s is in "
            "seconds",
            highlight=False,
        )
    dt = prof.control.sample_period_s
    u = hold_input(t_in, u_in, dt)
    df = simulate_open_loop(
        BenchParams.from_bench(plant),
        SensorParams.from_profile(plant.sensors),
        u,
        dt,
        prof.control.substeps,
        y0,
        seed=prof.campaign.seed,
    )
    try:
        df.to_csv(out, index=False, float_format="%.9g")
    except OSError as exc:
        raise InputError.single(str(out), f"cannot be written: {exc.strerror or exc}") from None
    console.print(f"wrote {len(df)} samples ({df.t_s.iloc[-1]:.3f} s) to {out}", highlight=False)
