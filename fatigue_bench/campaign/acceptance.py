"""Judging, apart from measuring: acceptance limits evaluated on per-cycle statistics.

A NaN statistic breaks every limit on it, with one exception: a statistic only some
benches measure (origin ``bench``: the link's late commands, the simulated specimen's
damage) is NaN where the bench does not measure it, and its limits are not judged
there (``judged_cycles`` says on how many cycles they were).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..profile.schema import Limit
from ..spec.statistics import BY_ORIGIN
from ..store.summary import badness

if TYPE_CHECKING:
    import pandas as pd

_BENCH = frozenset(BY_ORIGIN["bench"])


def breaks(name: str, lim: Limit, values):
    """Where ``values`` of statistic ``name`` break ``lim`` (see the module's docstring)."""
    bad = lim.breaks(values)
    if name in _BENCH:
        bad = bad & ~np.isnan(np.asarray(values, dtype=float))
    return bad


@dataclass(frozen=True)
class Violation:
    cycle: int
    statistic: str
    value: float
    limit: str  # "<=1.6" / ">=-0.6 <=0.6"


def cycle_violations(stats: dict, limits: dict[str, Limit]) -> list[Violation]:
    """The limits one cycle breaks (see the module's docstring for NaN)."""
    return [
        Violation(int(stats["cycle"]), name, stats[name], lim.text())
        for name, lim in limits.items()
        if breaks(name, lim, stats[name])
    ]


def verdict(table: pd.DataFrame | dict[str, np.ndarray], limits: dict[str, Limit]) -> dict:
    """Per limit: how many cycles fail it and which; overall pass/fail (``table``: the
    per-cycle table, or its columns ``cycle`` and those judged).

    ``judged`` is False when the profile has no acceptance limit: nothing was judged,
    which is not the same as every cycle passing."""
    per_limit = {}
    cycles_all = np.asarray(table["cycle"], dtype=np.int64)
    failing = np.zeros(cycles_all.size, dtype=bool)
    for name, lim in limits.items():
        col = np.asarray(table[name], dtype=float)
        bad = breaks(name, lim, col)
        failing |= bad
        cycles = cycles_all[bad]
        finite = col[np.isfinite(col)]
        per_limit[name] = {
            "min": lim.min,
            "max": lim.max,
            "action": lim.action,
            "failing_cycles": int(bad.sum()),
            "judged_cycles": int(len(col) - (np.isnan(col).sum() if name in _BENCH else 0)),
            "first_failing": cycles[:50].tolist(),
            "worst_value": None
            if finite.size == 0
            else float(finite[np.argmax(badness(finite, lim.min, lim.max))]),
        }
    failing_list = cycles_all[failing]
    return {
        "judged": bool(limits),
        "passed": not failing.any(),
        "failing_cycles": int(failing.sum()),
        "failing_cycle_list": failing_list[:200].tolist(),
        "limits": per_limit,
    }
