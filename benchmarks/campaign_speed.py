"""Speed of the main job, measured (never asserted in the tests).

1. The full ``profiles/brun2000.yaml`` (1000 cycles, about 5,400 s of bench time) through
   the CLI, writing everything: median wall time of warm runs, cycles/s and the
   real-time factor against the bench itself; the cold first run (compilation
   included) separately; the time from the command to its first completed cycle.
2. A straightforward ``scipy.integrate.solve_ivp`` implementation of the same
   closed loop (the same compiled controller step, sampled every period; the plant
   integrated by Radau between samples under the held command, dry friction as a
   hybrid system with events) on a few cycles: the speed ratio per cycle and the
   per-cycle statistics of both.
3. Peak memory (max RSS) of 100-cycle and 10,000-cycle runs.

Usage: ``python benchmarks/campaign_speed.py [--quick]`` (``--quick``: fewer repeats,
no 10,000-cycle run).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fatigue_bench.campaign.inputs import load_checked as load_profile  # noqa: E402
from fatigue_bench.campaign.loop import CycleLoop, measuring  # noqa: E402
from fatigue_bench.campaign.simulated import SimulatedBench  # noqa: E402
from fatigue_bench.campaign.statistics import cycle_statistics  # noqa: E402
from fatigue_bench.control.controller import Controller  # noqa: E402
from tests.support.reference_loop import reference_cycle  # noqa: E402

CLI = [sys.executable, "-m", "fatigue_bench"]


def timed_run(args: list[str], env=None) -> tuple[float, float]:
    """(wall time of the command, time until its first cycle row appeared)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            [*CLI, "run", *args, "--out", str(out), "--quiet"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
        first = float("nan")
        csv = out / "cycles.csv"
        while proc.poll() is None:
            if np.isnan(first) and csv.exists() and csv.stat().st_size > 400:
                first = time.perf_counter() - t0
            time.sleep(0.005)
        wall = time.perf_counter() - t0
        if proc.returncode not in (0, 1):
            raise SystemExit(f"run failed with exit code {proc.returncode}")
        return wall, first


def peak_rss_mb(args: list[str]) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        code = (
            "import resource, sys; from fatigue_bench.cli.app import main\n"
            "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
        )
        r = subprocess.run(
            [sys.executable, "-c", code, "run", *args, "--out", str(Path(tmp) / "run"), "--quiet"],
            capture_output=True,
            text=True,
        )
        return int(r.stdout.strip().splitlines()[-1]) / 1024


def compare_with_solve_ivp(cycles: int) -> None:
    prof = load_profile("brun2000")
    CycleLoop(prof, SimulatedBench(prof)).run_cycle(1)  # warm the compiled kernel
    ours = CycleLoop(prof, SimulatedBench(prof))
    theirs, theirs_ctl = SimulatedBench(prof), Controller(prof)
    print(
        f"\n2. The same closed loop with solve_ivp (Radau, rtol 1e-8) between samples, "
        f"{cycles} cycles"
    )
    keys = (
        "pos_mae_mm",
        "pos_max_err_mm",
        "static_err_fwd_mm",
        "force_mae_n",
        "force_max_err_n",
        "load_mae_n",
        "impact_speed_mm_s",
        "contact_peak_n",
        "u_max_v",
    )
    print(
        f"{'cycle':>5} {'ours s':>8} {'ivp s':>8} {'ratio':>7}   "
        + "  ".join(f"{k:>17}" for k in keys)
    )
    for n in range(1, cycles + 1):
        t0 = time.perf_counter()
        a = ours.run_cycle(n)
        t_ours = time.perf_counter() - t0
        t0 = time.perf_counter()
        rec = reference_cycle(theirs, theirs_ctl, n)
        t_ivp = time.perf_counter() - t0
        b = cycle_statistics(rec, theirs_ctl.reference, measuring(prof, theirs))
        print(
            f"{n:5d} {t_ours:8.4f} {t_ivp:8.2f} {t_ivp / t_ours:7.0f}x  "
            + "  ".join(f"{a[k]:8.3f}/{b[k]:<8.3f}" for k in keys)
        )
    print("   (each statistic: fixed-step kernel / solve_ivp loop)")


def main() -> None:
    quick = "--quick" in sys.argv
    repeats = 2 if quick else 3
    bench_s = Controller(load_profile("brun2000")).reference.duration_s * 1000
    print(
        "1. fatigue-bench run (profiles/brun2000.yaml, 1000 cycles, "
        f"{bench_s:.0f} s of bench time, writing everything)"
    )
    with tempfile.TemporaryDirectory() as cache:
        import os

        cold, cold_first = timed_run(["--no-report"], env={**os.environ, "NUMBA_CACHE_DIR": cache})
    runs = [timed_run(["--no-report"]) for _ in range(repeats)]
    wall = statistics.median(r[0] for r in runs)
    first = statistics.median(r[1] for r in runs)
    print(
        f"   warm, --no-report: median {wall:.2f} s wall over {repeats} runs "
        f"({', '.join(f'{r[0]:.2f}' for r in runs)}), {1000 / wall:.0f} cycles/s, "
        f"real-time factor {bench_s / wall:.0f}x (target >= 540x, i.e. <= 10 s)"
    )
    print(f"   warm: first cycle completed {first:.2f} s after the command (target <= 2 s)")
    print(
        f"   cold (compiling into an empty cache): {cold:.2f} s wall, first cycle after "
        f"{cold_first:.2f} s"
    )
    with_report = statistics.median(timed_run([])[0] for _ in range(repeats))
    print(f"   warm, default (figures and report.html drawn at the end): {with_report:.2f} s")
    compare_with_solve_ivp(2 if quick else 3)
    print("\n3. Peak memory (max RSS of the whole process)")
    m100 = peak_rss_mb(["smoke", "--cycles", "100", "--no-report"])
    print(f"   100 cycles: {m100:.0f} MB")
    if not quick:
        m10k = peak_rss_mb(["smoke", "--cycles", "10000", "--no-report"])
        print(f"   10,000 cycles: {m10k:.0f} MB (ratio {m10k / m100:.2f} against 100 cycles)")


if __name__ == "__main__":
    main()
