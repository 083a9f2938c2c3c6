"""``design``: the linearised model of the bench and the controller gains."""

from __future__ import annotations

import json
import math
from typing import Annotated

import typer
from rich import box
from rich.table import Table

from .app import app, console


@app.command()
def design(
    profile: Annotated[str, typer.Argument(help="Profile file or bundled name.")] = "brun2000",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Print the linearised model (paper Eq. 2-5, 11-12) and the controller gains."""
    from ..campaign import assembly
    from ..campaign.inputs import load_checked
    from ..control.design_report import design_report

    prof = load_checked(profile)
    rep = design_report(
        assembly.control_config(prof), assembly.bench_card(prof), assembly.sensors(prof)
    )
    if as_json:
        typer.echo(json.dumps(rep, indent=2))
        return
    for table in (_position_table(rep), _force_table(rep), _gains_table(rep)):
        if table is not None:
            console.print(table)
    console.print(_switch_text(rep["switch"]), highlight=False)
    console.print(_load_text(rep["load_loop"]), highlight=False)
    feas = rep["feasibility"]
    console.print(
        f"Valve: {feas['text'][0].upper()}{feas['text'][1:]} (on this card, with any design).",
        style=None if feas["follows"] else "bold red",
        highlight=False,
    )


def _load_text(lo: dict) -> str:
    if lo["feedback"] != "load-cell":
        return (
            "Force loop (pressures): the paper's Eq. 16, the pressure-estimated force of Eq. 7 "
            f"follows F_d; the load phase {lo['load_phase']}."
        )
    slow = min(abs(complex(*p)) for p in lo["poles_rad_s"])
    return (
        f"Force loop (load-cell): an outer loop on the measured load around Eq. 16's pressure "
        f"loop, K_i = {lo['k_i_per_s']:.3g} 1/s, K_p = {lo['k_p']:g}, damping "
        f"{lo['damping_n_s_m']:g} N s/m, Stribeck friction fed forward; on the linear model its "
        f"slowest pole is at {slow:.3g} rad/s and its least damped has a damping ratio of "
        f"{lo['min_damping_ratio']:.2f}. The load phase {lo['load_phase']} "
        f"({lo['strategy']})."
    )


def _position_table(rep: dict) -> Table:
    pos = Table(
        title=f"Position model at y = {rep['design_position_m'] * 1e3:+.1f} mm, u = 0 "
        "(paper Eq. 2-5)",
        show_header=True,
    )
    pos.add_column("quantity")
    pos.add_column("value", justify="right")
    pos.add_column("unit")
    rows = [
        ("p_P equilibrium", rep["p_p_eq_pa"] / 1e5, "bar"),
        ("p_N equilibrium", rep["p_n_eq_pa"] / 1e5, "bar"),
        ("C_p (P, N)", f"{rep['c_p_p']:.4g}, {rep['c_p_n']:.4g}", "kg/(s Pa)"),
        ("G_u (P, N)", f"{rep['g_u_p']:.4g}, {rep['g_u_n']:.4g}", "kg/(s V)"),
        ("tau_P", rep["tau_p_s"], "s"),
        ("tau_N", rep["tau_n_s"], "s"),
        ("omega_cyl", rep["omega_cyl_rad_s"], "rad/s"),
        (
            "omega_ol",
            f"{rep['omega_ol_rad_s']:.4g} ({rep['omega_ol_rad_s'] / 2 / math.pi:.3g} Hz)",
            "rad/s",
        ),
        ("zeta_ol", rep["zeta_ol"], "-"),
        ("b", rep["b_m_s3_v"], "m/s^3/V"),
    ]
    for name, val, unit in rows:
        pos.add_row(name, val if isinstance(val, str) else f"{val:.4g}", unit)
    return pos


def _force_table(rep: dict) -> Table:
    frc = Table(
        title="Force model at rest on the structure (Eq. 6-7, 11-12); G/C in bar/V",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
    )
    for col in (
        "F_d N",
        "u_d V",
        "p_Pd bar",
        "p_Nd bar",
        "tau_P s",
        "tau_N s",
        "G_P/C_P",
        "G_N/C_N",
    ):
        frc.add_column(col, justify="right", no_wrap=True)
    for pt in rep["force_points"]:
        frc.add_row(
            f"{pt['force_n']:.0f}",
            f"{pt['u_v']:+.4f}",
            f"{pt['p_p_pa'] / 1e5:.4f}",
            f"{pt['p_n_pa'] / 1e5:.4f}",
            f"{pt['tau_p_s']:.3g}",
            f"{pt['tau_n_s']:.3g}",
            f"{pt['g_r_p_pa_v'] / 1e5:.4g}",
            f"{pt['g_r_n_pa_v'] / 1e5:.4g}",
        )
    return frc


def _gains_table(rep: dict) -> Table | None:
    gains = rep.get("gains")
    if not gains:
        return None
    g = Table(title="Controller gains")
    g.add_column("gain")
    g.add_column("value", justify="right")
    g.add_column("unit")
    for name, (val, unit) in gains.items():
        g.add_row(name, f"{val:.5g}", unit)
    return g


def _switch_text(sw: dict) -> str:
    where = (
        f"y_d reaches {sw['threshold_m'] * 1e3:.2f} mm at t = {sw['t_switch_s']:.3f} s, "
        f"{sw['gap_to_structure_m'] * 1e3:.2f} mm from the structure"
    )
    neutral = f"y_d = {sw['force_neutral_threshold_m'] * 1e3:.2f} mm"
    follow = sw.get("force_to_follow_n")
    if sw["strategy"] in ("contact", "soft-landing") or follow is None:
        return (
            f"Switch to force control ({sw['strategy']}): {where}; position control creeps on "
            "from there until the contact is sensed. Following the reference takes no "
            f"pneumatic force (M a_d + friction = 0) at {neutral}."
        )
    return (
        f"Switch to force control (desired-position): {where}; following the reference there "
        f"takes {follow:+.1f} N of pneumatic force (M a_d + friction), the force error at the "
        f"switching instant. That force crosses zero at {neutral}."
    )
