"""Judging, apart from measuring: acceptance limits evaluated on per-cycle statistics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from ..profile.schema import Limit


@dataclass(frozen=True)
class Violation:
    cycle: int
    statistic: str
    value: float
    limit: str  # "max 1.6" / "min -0.6"


def cycle_violations(stats: dict, limits: dict[str, Limit]) -> list[Violation]:
    """The limits one cycle breaks (a NaN statistic breaks every limit on it)."""
    out = []
    for name, lim in limits.items():
        v = stats[name]
        if lim.max is not None and (math.isnan(v) or v > lim.max):
            out.append(Violation(int(stats["cycle"]), name, v, f"max {lim.max:g}"))
        if lim.min is not None and (math.isnan(v) or v < lim.min):
            out.append(Violation(int(stats["cycle"]), name, v, f"min {lim.min:g}"))
    return out


def verdict(table: pd.DataFrame, limits: dict[str, Limit]) -> dict:
    """Per limit: how many cycles fail it and which; overall pass/fail."""
    per_limit = {}
    failing: set[int] = set()
    for name, lim in limits.items():
        col = table[name]
        bad = col.isna()
        if lim.max is not None:
            bad |= col > lim.max
        if lim.min is not None:
            bad |= col < lim.min
        cycles = table.loc[bad, "cycle"].astype(int).tolist()
        failing.update(cycles)
        per_limit[name] = {
            "min": lim.min,
            "max": lim.max,
            "failing_cycles": len(cycles),
            "first_failing": cycles[:50],
            "worst_value": None
            if col.empty
            else float(col.max() if lim.max is not None else col.min()),
        }
    return {
        "passed": not failing,
        "failing_cycles": len(failing),
        "failing_cycle_list": sorted(failing)[:200],
        "limits": per_limit,
    }
