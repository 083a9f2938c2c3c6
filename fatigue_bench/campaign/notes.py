"""What a verdict must also say: the load a structure felt when the limits do not judge it,
and whether the paper's figures are the yardstick (only for the paper's own benchmark)."""

from __future__ import annotations

import functools
import math

from ..profile.loader import load_profile
from ..profile.schema import Profile

#: the statistics of the load on the structure
LOAD_STATISTICS = ("load_mae_n", "load_max_err_n", "contact_peak_n")


@functools.cache
def _paper() -> dict:
    p = load_profile("brun2000")
    return {k: getattr(p, k).model_dump() for k in ("bench", "references", "control")}


def is_paper_benchmark(profile: Profile) -> bool:
    """The paper's bench, references and controller (cycles, seed and outputs may differ)."""
    return all(getattr(profile, k).model_dump() == v for k, v in _paper().items())


def load_notes(profile: Profile, statistics: dict) -> list[str]:
    """When no acceptance limit judges the load on the structure, what it was."""
    if any(name in profile.acceptance for name in LOAD_STATISTICS):
        return []
    peak = statistics.get("force_peak_n", {})
    if not peak.get("count") or not math.isfinite(peak.get("max", math.nan)):
        return []
    plateau = profile.references.force.plateau_n
    over = 100.0 * (peak["max"] / plateau - 1.0)
    judged = "the paper's limits do not judge it" if profile.acceptance else "nothing judges it"
    return [
        f"the structure felt up to {peak['max']:.0f} N (cycle {peak['cycle_of_max']}) against a "
        f"{plateau:g} N plateau ({over:+.0f} %); {judged}"
    ]
