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
    "t_switch_force_s": ("s", "Instant of the position -> force switch within the cycle"),
    "t_switch_position_s": ("s", "Instant of the force -> position switch within the cycle"),
}
