"""Profiles the controller cannot run, refused before anything runs (no numba loaded here)."""

from __future__ import annotations

from .config import ControlConfig
from .strategy_table import STRATEGIES


def check_control(cfg: ControlConfig) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    name = cfg.cycle.switch.strategy
    if name not in STRATEGIES:
        out.append(
            (
                "references.switch.strategy",
                f"'{name}' is not a switching strategy; valid: "
                + "; ".join(f"{k} ({v.doc})" for k, v in STRATEGIES.items()),
            )
        )
    load_cell = cfg.load_cell
    if cfg.law.force.feedback == "load-cell" and not load_cell:
        out.append(
            (
                "control.force.feedback",
                "load-cell feedback needs a load cell: set bench.sensors.load_cell: true, or "
                "control.force.feedback: pressures",
            )
        )
    if name == "soft-landing" and cfg.law.force.feedback != "load-cell":
        out.append(
            (
                "references.switch.strategy",
                "soft-landing starts the load phase at the sensed contact, which only the "
                "load loop follows: set control.force.feedback: load-cell",
            )
        )
    out += _load_phase_problems(cfg)
    c = cfg.law
    if c.sample_period_s > 0.02:
        out.append(
            (
                "control.sample_period_s",
                f"{c.sample_period_s} s is too slow to control a bench whose valve acts in "
                "milliseconds; valid: at most 0.02 s (1 ms is the paper's)",
            )
        )
    return out


def _load_phase_problems(cfg: ControlConfig) -> list[tuple[str, str]]:
    """A test in contact and a history need the load phase that starts at the sensed
    contact; a test in contact needs load cycles, two cycles at least and no learning."""
    out: list[tuple[str, str]] = []
    name = cfg.cycle.switch.strategy
    w = cfg.cycle.force.waveform
    timed = name in ("soft-landing", "contact") and cfg.law.force.feedback == "load-cell"
    if cfg.cycle.in_contact_cycles and not timed:
        out.append(
            (
                "campaign.in_contact",
                "a test in contact runs its load cycles in the load phase that starts at the "
                "sensed contact: set references.switch.strategy: soft-landing (or contact) "
                "with control.force.feedback: load-cell",
            )
        )
    if cfg.cycle.in_contact_cycles and (w is None or w.history is not None):
        out.append(
            (
                "campaign.in_contact",
                "a test in contact needs load cycles to run between its approach and its "
                "release: give references.force.waveform (a constant amplitude or blocks; "
                "a history runs per approach)",
            )
        )
    if cfg.cycle.in_contact_cycles == 1:
        out.append(("campaign.in_contact", "a test in contact lands in its first cycle and "
                    "releases in its last: give campaign.cycles of at least 2"))  # fmt: skip
    if cfg.cycle.in_contact_cycles and cfg.law.learning.enabled:
        out.append(("campaign.in_contact", "a test in contact repeats no cycle to learn from: "
                    "set control.learning.enabled: false"))  # fmt: skip
    if w is not None and w.history is not None and not timed:
        out.append(
            (
                "references.force.waveform.history",
                "a history runs its next turning points each approach, in the load phase "
                "that starts at the sensed contact: set references.switch.strategy: "
                "soft-landing (or contact) with control.force.feedback: load-cell",
            )
        )
    return out
