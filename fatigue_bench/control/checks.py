"""Profiles the controller cannot run, refused before anything runs (no numba loaded here)."""

from __future__ import annotations

from ..profile.schema import Profile
from .strategy_table import STRATEGIES


def check_control(profile: Profile) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    name = profile.references.switch.strategy
    if name not in STRATEGIES:
        out.append(
            (
                "references.switch.strategy",
                f"'{name}' is not a switching strategy; valid: "
                + "; ".join(f"{k} ({v.doc})" for k, v in STRATEGIES.items()),
            )
        )
    load_cell = profile.bench.sensors.load_cell
    if profile.control.force.feedback == "load-cell" and not load_cell:
        out.append(
            (
                "control.force.feedback",
                "load-cell feedback needs a load cell: set bench.sensors.load_cell: true, or "
                "control.force.feedback: pressures",
            )
        )
    if name == "soft-landing" and profile.control.force.feedback != "load-cell":
        out.append(
            (
                "references.switch.strategy",
                "soft-landing starts the load phase at the sensed contact, which only the "
                "load loop follows: set control.force.feedback: load-cell",
            )
        )
    c = profile.control
    if c.sample_period_s > 0.02:
        out.append(
            (
                "control.sample_period_s",
                f"{c.sample_period_s} s is too slow to control a bench whose valve acts in "
                "milliseconds; valid: at most 0.02 s (1 ms is the paper's)",
            )
        )
    return out
