"""Reject profiles that are well formed but physically impossible, before anything runs."""

from __future__ import annotations

import math

from ..plant.params import RHO0, T0, BenchParams
from ..references.motion import min_distance_for_velocity, reachable_velocity
from .schema import Profile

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


def check_physics(profile: Profile) -> list[tuple[str, str]]:
    """``[(field path, reason), ...]``; empty when the profile can run."""
    out: list[tuple[str, str]] = []
    b = profile.bench
    bp = BenchParams.from_bench(b)
    half = b.stroke_m / 2
    pos = profile.references.position
    force = profile.references.force
    sw = profile.references.switch
    ys = b.structure.position_m

    if not -half < ys < half:
        out.append(
            (
                "bench.structure.position_m",
                f"the structure at {ys} m is outside the stroke (-{half}, +{half}) m",
            )
        )
    for key in ("start_m", "end_m"):
        val = getattr(pos, key)
        if not -half < val < half:
            out.append(
                (
                    f"references.position.{key}",
                    f"{val} m is beyond the stroke: valid positions lie strictly between "
                    f"-{half} and +{half} m (stroke_m = {b.stroke_m})",
                )
            )
    if pos.end_m <= pos.start_m:
        out.append(
            (
                "references.position.end_m",
                f"the forward move goes towards +y, to the structure: end_m ({pos.end_m}) "
                f"must be larger than start_m ({pos.start_m})",
            )
        )
    elif pos.end_m > ys:
        out.append(
            (
                "references.position.end_m",
                f"end_m ({pos.end_m} m) is beyond the structure at {ys} m: the position loop "
                "would press into the structure; end the move at or before it",
            )
        )
    dist = pos.end_m - pos.start_m
    if dist > 0 and dist < min_distance_for_velocity(pos.v_max_m_s, pos.a_max_m_s2, pos.j_max_m_s3):
        vr = reachable_velocity(dist, pos.a_max_m_s2, pos.j_max_m_s3)
        out.append(
            (
                "references.position.v_max_m_s",
                f"a move of {dist:.4g} m cannot reach {pos.v_max_m_s} m/s with a_max_m_s2 = "
                f"{pos.a_max_m_s2} and j_max_m_s3 = {pos.j_max_m_s3:.4g}; valid: "
                f"v_max_m_s <= {vr:.4g}, or raise a_max/j_max",
            )
        )
    if not pos.start_m < sw.threshold_m <= pos.end_m:
        out.append(
            (
                "references.switch.threshold_m",
                f"{sw.threshold_m} m is outside the move: the desired position never crosses it; "
                f"valid: start_m < threshold_m <= end_m ({pos.start_m} .. {pos.end_m})",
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
    if c.sample_period_s > 0.02:
        out.append(
            (
                "control.sample_period_s",
                f"{c.sample_period_s} s is too slow to control a bench whose valve acts in "
                "milliseconds; valid: at most 0.02 s (1 ms is the paper's)",
            )
        )
    for i, cyc in enumerate(profile.campaign.trace_cycles):
        if cyc > profile.campaign.cycles:
            out.append(
                (
                    f"campaign.trace_cycles.{i}",
                    f"cycle {cyc} is beyond the campaign's {profile.campaign.cycles} cycles",
                )
            )
    return out
