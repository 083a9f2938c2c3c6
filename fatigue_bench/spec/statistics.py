"""The per-cycle statistics: names, units, definitions and where each comes from.

This catalogue is the schema of a run's per-cycle table (one row per cycle, these columns in
this order); acceptance limits in a profile may name any of them. ``origin`` says who
fills a column, exactly once per cycle:

* ``record``: computed from the cycle's recorded signals (measure/statistics.py);
* ``runner``: computed by the campaign runner across cycles (the reference cycle);
* ``bench``: what only the bench backend knows (the simulated specimen's damage, the
  real-time link's timing); NaN where a backend does not know it.

``signed`` marks a statistic whose sign matters (a static error): its worst cycle is the
one of largest magnitude, and its extreme is reported with its sign.

A new ``record`` statistic is one catalogue entry and one function:
:func:`per_cycle` declares both at once, in the package or in a lab's own (an entry
point in the group ``fatigue_bench.statistics`` names the function; its column comes
after the built-in ones). The function takes the cycle's recorded signals by name
(``control/record.py``: ``p_p_meas_pa``, ``load_meas_n``, ...), its reference and the
measuring settings (``measure/statistics.py``) and returns a float.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

GROUP = "fatigue_bench.statistics"


class Statistic(NamedTuple):
    unit: str
    definition: str
    origin: str = "record"
    signed: bool = False


STATISTICS: dict[str, Statistic] = {
    "cycle": Statistic("-", "Cycle number, from 1", "runner"),
    "pos_mae_mm": Statistic("mm", "Mean |y_d - y_meas| over both moves (position control active)"),
    "pos_max_err_mm": Statistic("mm", "Largest |y_d - y_meas| over both moves"),
    "static_err_fwd_mm": Statistic(
        "mm",
        "y_meas - y_d averaged over the 0.1 s before the force ramp "
        "starts (carriage at rest at the forward end)",
        signed=True,
    ),
    "static_err_bwd_mm": Statistic(
        "mm", "y_meas - y_d averaged over the last 0.1 s of the cycle", signed=True
    ),
    "force_mae_n": Statistic(
        "N", "Mean |F_d - F_est| over the force phase, F_est from pressures (Eq. 7)"
    ),
    "force_max_err_n": Statistic("N", "Largest |F_d - F_est| over the force phase"),
    "load_mae_n": Statistic(
        "N",
        "Mean |F_d - F_load| over the force phase, F_load the load on the structure "
        "(the simulation's truth, or a bench's load cell)",
    ),
    "load_max_err_n": Statistic(
        "N", "Largest |F_d - F_load| over the force phase (peaks between samples included)"
    ),
    "impact_speed_mm_s": Statistic(
        "mm/s", "Carriage speed at the first contact of the cycle (0: none)"
    ),
    "contact_peak_n": Statistic(
        "N",
        "Largest contact force above the reference in the first 0.2 s of "
        "contact, including peaks between control samples",
    ),
    "u_max_v": Statistic("V", "Largest |u| commanded in the cycle"),
    "u_sat_frac": Statistic("-", "Fraction of samples with |u| at the saturation u_max"),
    "u_gov_frac": Statistic(
        "-",
        "Fraction of samples where the position law's governor held |u| at its limit (98 % "
        "of u_max), its reference giving way (0 without the governor)",
    ),
    "switch_du_v": Statistic("V", "Largest |u[k] - u[k-1]| within 20 ms after either switch"),
    "track_du_max_v": Statistic(
        "V",
        "Largest |u[k] - u[k-1]| in ordinary tracking (the moves, away from "
        "the switches): the yardstick for switch_du_v",
    ),
    "force_peak_n": Statistic(
        "N", "Largest measured force of the force phase (load cell if fitted, else Eq. 7)"
    ),
    "force_valley_n": Statistic("N", "Smallest measured force of the force phase"),
    "peak_err_pct": Statistic(
        "%", "Largest miss of a load cycle's measured peak from its target, in % of the "
        "target range (peak - valley); NaN without a waveform"
    ),
    "valley_err_pct": Statistic(
        "%", "Largest miss of a load cycle's measured valley from its target, in % of the "
        "target range"
    ),
    "load_cycle_peak_n": Statistic(
        "N", "Mean measured peak of the cycle's load cycles; NaN without a waveform"
    ),
    "load_cycle_valley_n": Statistic("N", "Mean measured valley of the cycle's load cycles"),
    "peak_settled_err_pct": Statistic(
        "%", "Largest miss of a peak from its target (% of its block's range) once each "
        "block's run has had its settling load cycles (compensation.settle_cycles); NaN "
        "without a waveform or before any has settled"
    ),
    "valley_settled_err_pct": Statistic(
        "%", "Largest miss of a valley from its target, once each block's run has settled"
    ),
    "history_damage_err_pct": Statistic(
        "%", "A variable-amplitude history's: how far the rainflow damage (sum n S^m at "
        "waveform.history.damage_exponent) of the load measured over the approach's turning "
        "points strays from that of the commanded ones; NaN without a history",
        signed=True,
    ),
    "pos_peak_mm": Statistic("mm", "Largest measured position of the cycle"),
    "pos_valley_mm": Statistic("mm", "Smallest measured position of the cycle"),
    "load_mean_n": Statistic(
        "N",
        "Mean of the cycle's load, (peak + valley) / 2 of the load on the structure over the "
        "whole cycle (the simulation's truth, or a bench's load cell)",
    ),
    "load_amplitude_n": Statistic("N", "Amplitude of the cycle's load, (peak - valley) / 2"),
    "load_r_ratio": Statistic(
        "-", "R ratio of the cycle's load, valley / peak (0: a load that returns to zero)"
    ),
    "loop_energy_mj": Statistic(
        "mJ",
        "Area of the cycle's load-displacement loop, the integral of the load over the "
        "measured position: the work the bench leaves in the specimen in one cycle (its "
        "hysteresis energy; 0 for a purely elastic specimen)",
    ),
    "miner_damage": Statistic(
        "-",
        "Miner's damage so far against the profile's S-N curve, from the rainflow count of "
        "the load history up to the end of the cycle (NaN without an S-N curve)",
        "runner",
    ),
    "stiffness_n_mm": Statistic(
        "N/mm",
        "Specimen stiffness measured in the cycle: slope of the measured "
        "force against the measured position over the force ramp-up, 20-80 % "
        "of the plateau (NaN when the encoder cannot see a deflection: below 5 encoder "
        "steps, or a fit that explains less than 90 % of the force's variance)",
    ),
    "in_contact_part": Statistic(
        "-", "A test in contact: which window the cycle is (1 the landing's, 2 between, 3 the "
        "release's; 0 a cycle that lands and releases): a statistic its window cannot have "
        "(spec.statistics.NOT_IN_PART) is NaN there and not judged", "runner"
    ),
    "stiffness_ratio": Statistic(
        "-", "stiffness_n_mm against that of the reference cycle", "runner"
    ),
    "damage": Statistic(
        "-",
        "Damage of the simulated specimen after the cycle (the simulation's "
        "truth, 0 for a rigid structure; NaN on a real bench)",
        "bench",
    ),
    "jitter_p50_us": Statistic(
        "us",
        "Real-time link: median |period - T| between sensor frames (NaN in simulation)",
        "bench",
    ),
    "jitter_p99_us": Statistic("us", "Real-time link: 99th percentile of |period - T|", "bench"),
    "jitter_max_us": Statistic("us", "Real-time link: largest |period - T|", "bench"),
    "lost_frames": Statistic(
        "-",
        "Real-time link: sensor frames never received in the cycle (their samples ran on "
        "the signals held)",
        "bench",
    ),
    "late_commands": Statistic(
        "-", "Real-time link: periods in which the device had no command in time", "bench"
    ),
    "foreign_frames": Statistic(
        "-",
        "Real-time link: datagrams the host received that are not frames of its session "
        "(another session, a MAC that does not hold, a sample number the clock rules out)",
        "bench",
    ),
    "duplicate_frames": Statistic(
        "-", "Real-time link: sensor frames received again (or older than 100 samples)", "bench"
    ),
    "reordered_frames": Statistic(
        "-", "Real-time link: sensor frames that came after a later one (not answered)", "bench"
    ),
    "ignored_by_device": Statistic(
        "-",
        "Real-time link: datagrams the device ignored (not from the session's host, not of "
        "its session, or refused HELLOs)",
        "bench",
    ),
    "t_switch_force_s": Statistic("s", "Instant of the position -> force switch within the cycle"),
    "t_switch_position_s": Statistic(
        "s", "Instant of the force -> position switch within the cycle"
    ),
}

#: the record statistics declared with :func:`per_cycle`, by name: their functions
COMPUTED: dict[str, Callable[..., float]] = {}


def per_cycle(name: str, unit: str, definition: str, signed: bool = False):
    """Declare a record statistic and the function that computes it (a decorator)."""

    def declare(function: Callable[..., float]) -> Callable[..., float]:
        if name in STATISTICS and COMPUTED.get(name) is not function:
            raise ValueError(f"a per-cycle statistic named {name!r} exists already")
        STATISTICS[name] = Statistic(unit, definition, "record", signed)
        COMPUTED[name] = function
        return function

    return declare


def _plugins() -> None:
    """The statistics of installed plug-ins: loading each entry point declares it."""
    from importlib.metadata import entry_points

    for ep in entry_points(group=GROUP):
        ep.load()


_plugins()

#: what each window of a test in contact cannot measure (``in_contact_part`` 1, 2, 3): no
#: landing but in the first, no move's end but in the first (forward) and last (backward),
#: no switch of its own between
NOT_IN_PART = {
    1: ("static_err_bwd_mm", "t_switch_position_s"),
    2: ("pos_mae_mm", "pos_max_err_mm", "static_err_fwd_mm", "static_err_bwd_mm",
        "impact_speed_mm_s", "contact_peak_n", "t_switch_force_s", "t_switch_position_s",
        "track_du_max_v"),
    3: ("static_err_fwd_mm", "impact_speed_mm_s", "contact_peak_n", "t_switch_force_s"),
}  # fmt: skip

#: the columns each origin fills
BY_ORIGIN: dict[str, tuple[str, ...]] = {
    o: tuple(k for k, s in STATISTICS.items() if s.origin == o)
    for o in ("record", "runner", "bench")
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
    "u_gov_frac",
    "switch_du_v",
]


def shown(judged) -> list[str]:
    """The statistics a run's tables show: the headline, then every other statistic the
    profile judges (in the catalogue's order), so that the one that failed is never left
    out of a table."""
    extra = set(judged) - set(HEADLINE)
    return [*HEADLINE, *(name for name in STATISTICS if name in extra)]


#: what the paper measured on its bench, in each statistic's unit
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


def unit(name: str) -> str:
    return STATISTICS[name].unit
