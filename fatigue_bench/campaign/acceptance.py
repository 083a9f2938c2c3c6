"""Judging, apart from measuring: acceptance limits evaluated on per-cycle statistics.

A NaN statistic breaks every limit on it, with two exceptions: a statistic only some
benches measure (origin ``bench``: the link's late commands, the simulated specimen's
damage) is NaN where the bench does not measure it, and a window of a test in contact
has no landing, move or switch of its own (``in_contact_part``,
``spec.statistics.NOT_IN_PART``); their limits are not judged there (``judged_cycles``
says on how many cycles they were).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..profile.schema import Limit
from ..spec.statistics import BY_ORIGIN, NOT_IN_PART
from ..store.summary import badness

if TYPE_CHECKING:
    import pandas as pd

_BENCH = frozenset(BY_ORIGIN["bench"])


def not_judged(name: str, values, part=None):
    """Where a NaN of ``name`` is not measured by design (see the module's docstring):
    ``part`` the cycles' ``in_contact_part`` (None: every cycle lands)."""
    nan = np.isnan(np.asarray(values, dtype=float))
    if name in _BENCH:
        return nan
    if part is None:
        return np.zeros_like(nan)
    part = np.asarray(part, dtype=float)
    lacks = np.zeros_like(nan)
    for code, names in NOT_IN_PART.items():
        if name in names:
            lacks |= part == code
    return nan & lacks


def breaks(name: str, lim: Limit, values, part=None):
    """Where ``values`` of statistic ``name`` break ``lim`` (see the module's docstring;
    ``part``: the cycles' ``in_contact_part``, if the table has it)."""
    return lim.breaks(values) & ~not_judged(name, values, part)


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
        if breaks(name, lim, stats[name], stats.get("in_contact_part"))
    ]


def verdict(table: pd.DataFrame | dict[str, np.ndarray], limits: dict[str, Limit]) -> dict:
    """Per limit: how many cycles fail it and which; overall pass/fail (``table``: the
    per-cycle table, or its columns ``cycle`` and those judged).

    ``judged`` is False when the profile has no acceptance limit: nothing was judged,
    which is not the same as every cycle passing."""
    per_limit = {}
    cycles_all = np.asarray(table["cycle"], dtype=np.int64)
    failing = np.zeros(cycles_all.size, dtype=bool)
    part = table["in_contact_part"] if "in_contact_part" in table else None
    for name, lim in limits.items():
        col = np.asarray(table[name], dtype=float)
        bad = breaks(name, lim, col, part)
        failing |= bad
        cycles = cycles_all[bad]
        finite = col[np.isfinite(col)]
        per_limit[name] = {
            "min": lim.min,
            "max": lim.max,
            "action": lim.action,
            "failing_cycles": int(bad.sum()),
            "judged_cycles": int(len(col) - not_judged(name, col, part).sum()),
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
