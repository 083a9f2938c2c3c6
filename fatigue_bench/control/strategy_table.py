"""The switching strategies by name: what a profile may ask for, and the code the compiled
supervisor dispatches on (:func:`fatigue_bench.control.strategies.supervise`).

Kept apart from the compiled functions so that checking a profile does not load numba.
"""

from __future__ import annotations

from typing import NamedTuple


class StrategyInfo(NamedTuple):
    code: float
    doc: str


STRATEGIES: dict[str, StrategyInfo] = {
    "desired-position": StrategyInfo(
        0.0, "the paper's: switch to force control when y_d crosses threshold_m"
    ),
    "contact": StrategyInfo(
        1.0,
        "from threshold_m, creep on to the structure in position control at "
        "approach_speed_m_s and switch on sensed contact",
    ),
    "soft-landing": StrategyInfo(
        2.0,
        "creep on to the structure like contact; the load phase (ramp up, hold, ramp down) "
        "starts at the sensed contact from the load sensed then, within wait_s of threshold_m "
        "(needs control.force.feedback: load-cell)",
    ),
}


def strategy_code(name: str) -> float:
    """The compiled code of a strategy's name; a ValueError naming the valid ones."""
    try:
        return STRATEGIES[name].code
    except KeyError:
        raise ValueError(
            f"unknown switching strategy '{name}'; valid: {', '.join(STRATEGIES)}"
        ) from None
