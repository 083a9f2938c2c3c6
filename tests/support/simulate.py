"""Cycles on the simulated bench in memory, without a run folder: a table of their
statistics and the loop that ran them (to go on, or to snapshot)."""

import pandas as pd

from fatigue_bench.campaign.loop import CycleLoop
from fatigue_bench.profile.schema import Profile
from fatigue_bench.sim.simulated import SimulatedBench


def simulate(profile: Profile, cycles: int, first: int = 1, loop: CycleLoop | None = None):
    """Cycles ``first .. first + cycles - 1`` on the simulated bench, in memory: a table
    of their statistics (and the loop, to go on or to snapshot)."""
    loop = loop or CycleLoop(profile, SimulatedBench(profile))
    rows = [loop.run_cycle(n) for n in range(first, first + cycles)]
    return pd.DataFrame(rows), loop
