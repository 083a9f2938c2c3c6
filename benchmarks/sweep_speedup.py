"""Speed-up of a sweep on 2 local workers over 1, against what this machine allows.

* The sweep: 8 variants x 500 cycles of the paper's benchmark, the variants'
  execution on dask's process scheduler (``campaign.sweep.execute``), median of
  repeats, 1 worker then 2.
* The machine's own ceiling: the same compiled cycle kernel run alone, then in
  two processes at once (two shared cores need not give 2x).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import fatigue_bench  # noqa: E402

fatigue_bench.configure_cache()  # numba's cache of this tree, before numba loads
from fatigue_bench.campaign.inputs import load_checked as load_profile  # noqa: E402
from fatigue_bench.sweep import runs as sw  # noqa: E402
from fatigue_bench.sweep.values import parse_values  # noqa: E402

KERNEL = """
import time, statistics
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.campaign.loop import CycleLoop
from fatigue_bench.sim.simulated import SimulatedBench
p = load_checked("brun2000")
b = CycleLoop(p, SimulatedBench(p)); b.run_cycle(1)
t = []
for n in range(2, 152):
    b.run_cycle(n)
    t.append(time.perf_counter())
print(statistics.median(b - a for a, b in zip(t, t[1:])))
"""


def kernel_ms(parallel: int) -> float:
    procs = [
        subprocess.Popen([sys.executable, "-c", KERNEL], stdout=subprocess.PIPE, text=True)
        for _ in range(parallel)
    ]
    return statistics.mean(float(p.communicate()[0]) for p in procs) * 1e3


def sweep_seconds(workers: int) -> float:
    base = load_profile("smoke")
    variants = sw.build_variants(
        base,
        {"references.switch.threshold_m": parse_values("t", "0.2263:0.2270:0.0001")},
        {},
        1,
        0,
    )
    spec = sw.SweepSpec(base.model_dump(mode="json"), 500, variants, {}, {}, 1, 0)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        sw.execute(Path(tmp), spec, "processes", workers)
        return time.perf_counter() - t0


def main(repeats: int = 2) -> None:
    sweep_seconds(2)  # warm the compile cache
    one = statistics.median(sweep_seconds(1) for _ in range(repeats))
    two = statistics.median(sweep_seconds(2) for _ in range(repeats))
    alone, pair = kernel_ms(1), kernel_ms(2)
    ceiling = 2 * alone / pair
    print(
        f"machine: one cycle takes {alone:.2f} ms alone, {pair:.2f} ms with two processes "
        f"at once: two workers can give at most {ceiling:.2f}x here"
    )
    print(
        f"sweep of 8 variants x 500 cycles: 1 worker {one:.2f} s, 2 workers {two:.2f} s "
        f"(medians of {repeats}): speed-up {one / two:.2f}x, {one / two / ceiling:.0%} of "
        "the machine's ceiling (ideal 2x on 2 free cores)"
    )


if __name__ == "__main__":
    main()
