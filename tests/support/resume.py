"""Stop a campaign after some cycles, go on from its snapshot in a new loop: the table
must be the uninterrupted one, to the last bit."""

from __future__ import annotations

import pandas as pd

from fatigue_bench.campaign.loop import CycleLoop
from fatigue_bench.sim.simulated import SimulatedBench

from .simulate import simulate


def assert_resumes_bit_for_bit(profile, first: int, total: int) -> None:
    full, _ = simulate(profile, total)
    head, loop = simulate(profile, first)
    fresh = CycleLoop(profile, SimulatedBench(profile))
    fresh.restore(loop.snapshot())
    rest, _ = simulate(profile, total - first, first=first + 1, loop=fresh)
    # exact equality, NaN (a rigid structure's stiffness) equal to NaN
    pd.testing.assert_frame_equal(
        pd.concat([head, rest], ignore_index=True), full, check_exact=True
    )
