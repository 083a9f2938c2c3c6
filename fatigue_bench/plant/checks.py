"""Profiles that are well formed but that this plant cannot run, refused before anything runs."""

from __future__ import annotations

import math

from ..profile.bench_schema import Bench
from ..profile.control_schema import Control
from ..profile.force_schema import ForceReference
from .params import BenchParams

#: RK4's stability limit on the imaginary axis is 2.83; keep a margin for accuracy.
RK4_MAX_H_OMEGA = 2.0


def fastest_mode_rad_s(bp: BenchParams) -> tuple[float, str]:
    """The fastest plant mode (rad/s) the free-motion step must resolve, and its name.

    The integrator chooses its own steps for the contacts, the pressure equations and
    stick and slip, and the valve lag is exact (``plant/integrator.py``); what is left to
    the fixed free-motion step is the carriage on its air springs, stiffest at a stroke
    end with both chambers at supply pressure."""
    k_air = 0.0
    for area, v0 in ((bp.area_p_m2, bp.dead_volume_p_m3), (bp.area_n_m2, bp.dead_volume_n_m3)):
        k_air += bp.polytropic_index * bp.supply_pressure_pa * area**2 / v0
    return math.sqrt(k_air / bp.mass_kg), "the carriage on its air springs at a stroke end"


def check_plant(b: Bench, force: ForceReference, c: Control) -> list[tuple[str, str]]:
    """``[(field path, reason), ...]`` for what the bench cannot do (push the force
    plateau, be stepped at the control period); empty when it can."""
    out: list[tuple[str, str]] = []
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
