"""Wall time of one simulated second of the open-loop plant (median of repeats)."""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import fatigue_bench  # noqa: E402

fatigue_bench.configure_cache()  # numba's cache of this tree, before numba loads
from fatigue_bench.campaign.inputs import load_checked as load_profile  # noqa: E402
from fatigue_bench.plant.params import BenchParams  # noqa: E402
from fatigue_bench.plant.sensors import SensorParams  # noqa: E402
from fatigue_bench.plant.simulate import simulate_open_loop  # noqa: E402


def main(repeats: int = 15):
    prof = load_profile("brun2000")
    bp = BenchParams.from_bench(prof.bench)
    sp = SensorParams.from_profile(prof.bench.sensors)
    u = np.concatenate([3 * np.ones(500), -3 * np.ones(500)])  # one second at 1 kHz
    t0 = time.perf_counter()
    simulate_open_loop(bp, sp, u, 1e-3, 3, -0.1)
    first = time.perf_counter() - t0
    for substeps in (3, 10):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            simulate_open_loop(bp, sp, u, 1e-3, substeps, -0.1)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        print(
            f"one simulated second, {substeps:2d} RK4 substeps/ms: median {med * 1e3:.2f} ms "
            f"wall, {1 / med:.0f}x faster than real time (baseline: the bench itself, 1 s)"
        )
    print(f"first call (loads or compiles the kernel): {first:.2f} s")


if __name__ == "__main__":
    main()
