"""Profiles that are well formed but that this plant cannot run, refused before anything runs."""

from __future__ import annotations

import math

from ..profile.schema import Profile
from .params import RHO0, T0, BenchParams

#: RK4's stability limit on the imaginary axis is 2.83; keep a margin for accuracy.
RK4_MAX_H_OMEGA = 2.0


def fastest_mode_rad_s(bp: BenchParams) -> tuple[float, str]:
    """The fastest plant mode (rad/s) and its name, for the integrator's step limit."""
    modes = {
        "contact with the structure": math.sqrt(bp.structure_stiffness_n_m / bp.mass_kg)
        + bp.structure_damping_n_s_m / bp.mass_kg,
        "end-stop contact": math.sqrt(bp.stop_stiffness_n_m / bp.mass_kg)
        + bp.stop_damping_n_s_m / bp.mass_kg,
    }
    if bp.valve_dynamics:
        modes["valve spool"] = bp.valve_omega_rad_s * max(1.0, 2 * bp.valve_damping)
    # laminar flow near equal pressures, in the smallest chamber (the dead volume)
    phi_l = math.sqrt(
        max(1 - ((bp.laminar_ratio - bp.critical_ratio) / (1 - bp.critical_ratio)) ** 2, 0.0)
    )
    dq_dp = (
        bp.c_max_m3_s_pa * RHO0 * math.sqrt(T0 / bp.temperature_k) * phi_l / (1 - bp.laminar_ratio)
    )
    vmin = min(bp.dead_volume_p_m3, bp.dead_volume_n_m3)
    modes["laminar valve flow in the dead volume"] = bp.krt / vmin * dq_dp
    name = max(modes, key=modes.get)
    return modes[name], name


def check_plant(profile: Profile) -> list[tuple[str, str]]:
    """``[(field path, reason), ...]`` for what the bench cannot do; empty when it can."""
    out: list[tuple[str, str]] = []
    b = profile.bench
    bp = BenchParams.from_bench(b)
    half = b.stroke_m / 2
    ys = b.structure.position_m
    if not -half < ys < half:
        out.append(
            (
                "bench.structure.position_m",
                f"the structure at {ys} m is outside the stroke (-{half}, +{half}) m",
            )
        )
    force = profile.references.force
    f_max = bp.area_p_m2 * (bp.supply_pressure_pa - bp.atmospheric_pressure_pa)
    if force.plateau_n >= f_max:
        out.append(
            (
                "references.force.plateau_n",
                f"{force.plateau_n} N is beyond what the supply can push: at most "
                f"S_P (p_supply - p_atm) = {f_max:.0f} N with chamber N exhausted",
            )
        )
    omega, mode = fastest_mode_rad_s(bp)
    c = profile.control
    h = c.sample_period_s / c.substeps
    if h * omega > RK4_MAX_H_OMEGA:
        need = math.ceil(c.sample_period_s * omega / RK4_MAX_H_OMEGA)
        out.append(
            (
                "control.sample_period_s",
                f"{c.sample_period_s} s with {c.substeps} substep(s) is an RK4 step of {h:.3g} s, "
                f"too long for the fastest plant mode ({mode}, {omega:.0f} rad/s); "
                f"valid: substeps >= {need}, or sample_period_s <= "
                f"{RK4_MAX_H_OMEGA * c.substeps / omega:.3g}",
            )
        )
    return out
