"""The per-cycle statistics: names, units and definitions (one row per cycle).

This catalogue is the schema of ``cycles.parquet``; acceptance limits in a
profile may name any of these columns.
"""

from __future__ import annotations

#: name -> (unit, definition)
STATISTICS: dict[str, tuple[str, str]] = {
    "cycle": ("-", "Cycle number, from 1"),
    "pos_mae_mm": ("mm", "Mean |y_d - y_meas| over both moves (position control active)"),
    "pos_max_err_mm": ("mm", "Largest |y_d - y_meas| over both moves"),
    "static_err_fwd_mm": (
        "mm",
        "y_meas - y_d averaged over the 0.1 s before the force ramp "
        "starts (carriage at rest at the forward end)",
    ),
    "static_err_bwd_mm": ("mm", "y_meas - y_d averaged over the last 0.1 s of the cycle"),
    "force_mae_n": ("N", "Mean |F_d - F_est| over the force phase, F_est from pressures (Eq. 7)"),
    "force_max_err_n": ("N", "Largest |F_d - F_est| over the force phase"),
    "load_mae_n": ("N", "Mean |F_d - F_contact| over the force phase, true contact force"),
    "load_max_err_n": (
        "N",
        "Largest |F_d - F_contact| over the force phase (peaks between samples included)",
    ),
    "impact_speed_mm_s": ("mm/s", "Carriage speed at the first contact of the cycle (0: none)"),
    "contact_peak_n": (
        "N",
        "Largest contact force above the reference in the first 0.2 s of "
        "contact, including peaks between control samples",
    ),
    "u_max_v": ("V", "Largest |u| commanded in the cycle"),
    "u_sat_frac": ("-", "Fraction of samples with |u| at the saturation u_max"),
    "switch_du_v": ("V", "Largest |u[k] - u[k-1]| within 20 ms after either switch"),
    "track_du_max_v": (
        "V",
        "Largest |u[k] - u[k-1]| in ordinary tracking (the moves, away from "
        "the switches): the yardstick for switch_du_v",
    ),
    "force_peak_n": (
        "N",
        "Largest measured force of the force phase (load cell if fitted, else Eq. 7)",
    ),
    "force_valley_n": ("N", "Smallest measured force of the force phase"),
    "pos_peak_mm": ("mm", "Largest measured position of the cycle"),
    "pos_valley_mm": ("mm", "Smallest measured position of the cycle"),
    "stiffness_n_mm": (
        "N/mm",
        "Specimen stiffness measured in the cycle: slope of the measured "
        "force against the measured position over the force ramp-up, 20-80 % "
        "of the plateau (NaN when the encoder cannot see a deflection: below 5 encoder "
        "steps, or a fit that explains less than 90 % of the force's variance)",
    ),
    "stiffness_ratio": ("-", "stiffness_n_mm against that of the reference cycle"),
    "damage": (
        "-",
        "Damage of the simulated specimen after the cycle (the simulation's "
        "truth, 0 for a rigid structure)",
    ),
    "jitter_p50_us": (
        "us",
        "Real-time link: median |period - T| between sensor frames (NaN in simulation)",
    ),
    "jitter_p99_us": ("us", "Real-time link: 99th percentile of |period - T|"),
    "jitter_max_us": ("us", "Real-time link: largest |period - T|"),
    "lost_frames": ("-", "Real-time link: sensor frames never received in the cycle"),
    "late_commands": ("-", "Real-time link: commands the device received too late"),
    "t_switch_force_s": ("s", "Instant of the position -> force switch within the cycle"),
    "t_switch_position_s": ("s", "Instant of the force -> position switch within the cycle"),
}


#: the statistics a run's closing table and report lead with, in this order
HEADLINE = [
    "pos_mae_mm",
    "pos_max_err_mm",
    "static_err_fwd_mm",
    "static_err_bwd_mm",
    "force_mae_n",
    "force_max_err_n",
    "load_mae_n",
    "load_max_err_n",
    "impact_speed_mm_s",
    "contact_peak_n",
    "u_max_v",
    "u_sat_frac",
    "switch_du_v",
]

#: what the paper measured on its bench (BENCH.md section 5), in each statistic's unit
PAPER = {
    "pos_mae_mm": "1.6",
    "static_err_fwd_mm": "+0.4",
    "static_err_bwd_mm": "-0.6",
    "pos_max_err_mm": "38",
    "force_mae_n": "3.5",
    "force_max_err_n": "~14",
    "u_sat_frac": "0",
    "switch_du_v": "no jump",
    "contact_peak_n": "not seen",
}
