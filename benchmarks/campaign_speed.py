"""Speed of the main job against the code before the integrator work, in the same run.

Each figure is measured on both trees, interleaved so that both see the same load of
this shared machine, and printed as medians beside its goal (issue 19) and the ratio:

1. ``run brun2000 --no-report --quiet``, 1000 cycles, warm: the wall time of the command
   (goal: at most 2.5 s), and the compiled cycle kernel alone, per cycle, in process
   (goal: at least 2.4x faster than the baseline's kernel).
2. The report of 1000 cycles: the default run's wall time minus the ``--no-report`` run's
   (goal: at most 1.5 s more).
3. A fresh environment's first ``run smoke``, compile included, into an empty compile
   cache (goal: at most 6 s).
4. How soon the command answers (``benchmarks/startup.py``): ``--help`` (0.3 s),
   ``validate smoke`` (0.5 s), the first cycle of a warm ``run smoke`` (0.6 s).
5. The sweep speed-up on 2 workers over 1 (``benchmarks/sweep_speedup.py``; goal 1.9x).
6. The same closed loop with ``solve_ivp`` between the samples (today's tree): speed and
   the per-cycle statistics of both.

The baseline is commit ``BASELINE`` from ``git archive``, run with the same interpreter
and dependencies (``PYTHONPATH``), each tree with its own compile cache.

Usage: ``python benchmarks/campaign_speed.py [--repeats N] [--quick]`` (``--quick``: no
sweep, no solve_ivp loop).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from baseline import baseline_tree, tree_env  # benchmarks/baseline.py

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "5e01d11"  # main when issue 19 was filed
sys.path.insert(0, str(ROOT))

KERNEL = """
import time, statistics
try:
    import fatigue_bench.sim.simulated as sim
except ImportError:  # a tree from before sim/ (the baseline)
    import fatigue_bench.campaign.simulated as sim
import fatigue_bench

fatigue_bench.configure_cache()  # numba's cache of this tree, before numba loads
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.campaign.loop import CycleLoop
p = load_checked("brun2000")
loop = CycleLoop(p, sim.SimulatedBench(p)); loop.run_cycle(1)
spent, kernel = [], sim.run_cycle
def timed(*a):
    t0 = time.perf_counter(); kernel(*a); spent.append(time.perf_counter() - t0)
sim.run_cycle = timed
for n in range(2, 202):
    loop.run_cycle(n)
print(statistics.median(spent))
"""


def run_wall(code: Path, cache: Path, out: Path, args: list[str]) -> float:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "fatigue_bench", "run", *args, "--out", str(out),
                        "--quiet"], env=tree_env(code, cache), cwd=code, capture_output=True,
                       text=True)  # fmt: skip
    if r.returncode not in (0, 1):
        raise SystemExit(f"run {args} failed in {code} ({r.returncode}):\n{r.stderr}")
    return time.perf_counter() - t0


def kernel_s(code: Path, cache: Path) -> float:
    r = subprocess.run([sys.executable, "-c", KERNEL], env=tree_env(code, cache), cwd=code,
                       capture_output=True, text=True, check=True)  # fmt: skip
    return float(r.stdout.strip().splitlines()[-1])


def row(name: str, base: float, today: float, goal: str, met: bool, unit: str = "s") -> None:
    ratio = base / today if today else float("nan")
    print(f"{name:44} {base:9.3f}{unit} {today:9.3f}{unit} {ratio:7.2f}x  {goal:22} "
          f"{'met' if met else 'MISSED'}")  # fmt: skip


def compare_with_solve_ivp(cycles: int) -> None:
    from fatigue_bench.campaign import assembly
    from fatigue_bench.campaign.inputs import load_checked
    from fatigue_bench.campaign.loop import CycleLoop
    from fatigue_bench.measure.statistics import cycle_statistics
    from fatigue_bench.sim.simulated import SimulatedBench
    from tests.support.reference_loop import reference_cycle

    prof = load_checked("brun2000")
    ours = CycleLoop(prof, SimulatedBench(prof))
    theirs, theirs_ctl = SimulatedBench(prof), assembly.controller(prof)
    keys = ("pos_mae_mm", "static_err_fwd_mm", "force_mae_n", "force_max_err_n",
            "load_mae_n", "impact_speed_mm_s", "contact_peak_n")  # fmt: skip
    print(f"\n6. The same closed loop with solve_ivp (Radau, rtol 1e-8) between samples, "
          f"{cycles} cycles (each statistic: ours / solve_ivp)")  # fmt: skip
    print(f"{'cycle':>5} {'ours s':>8} {'ivp s':>7} {'ratio':>6}  " + "  ".join(keys))
    for n in range(1, cycles + 1):
        t0 = time.perf_counter()
        a = ours.run_cycle(n)
        t_ours = time.perf_counter() - t0
        t0 = time.perf_counter()
        rec = reference_cycle(theirs, theirs_ctl, n, method="Radau")
        t_ivp = time.perf_counter() - t0
        b = cycle_statistics(
            rec, theirs_ctl.reference, assembly.measuring(prof, theirs.knows_truth)
        )
        print(f"{n:5d} {t_ours:8.4f} {t_ivp:7.1f} {t_ivp / t_ours:5.0f}x  "
              + "  ".join(f"{a[k]:.3f}/{b[k]:.3f}" for k in keys))  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    sys.stdout.reconfigure(line_buffering=True)
    n = args.repeats
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        trees = {"baseline": baseline_tree(tmp, BASELINE), "today": ROOT}
        caches = {k: tmp / f"numba-{k}" for k in trees}
        t = {k: {m: [] for m in ("run", "report", "kernel", "cold")} for k in trees}
        for k, code in trees.items():  # compile each once: the warm figures
            run_wall(code, caches[k], tmp / f"warm-{k}", ["smoke", "--no-report"])
        for i in range(n):  # interleaved
            for k, code in trees.items():
                c = caches[k]
                t[k]["run"].append(run_wall(code, c, tmp / f"r-{k}-{i}", ["--no-report"]))
                t[k]["report"].append(run_wall(code, c, tmp / f"p-{k}-{i}", []))
                t[k]["kernel"].append(kernel_s(code, c))
                cold = tmp / f"cold-{k}-{i}"  # an empty compile cache: a fresh environment
                t[k]["cold"].append(run_wall(code, cold, tmp / f"c-{k}-{i}", ["smoke"]))
    med = {k: {m: statistics.median(v) for m, v in d.items()} for k, d in t.items()}
    b, d = med["baseline"], med["today"]
    print(f"campaign speed, medians of {n} (baseline: {BASELINE}, same interpreter, "
          "interleaved)")  # fmt: skip
    print(f"{'':44} {'baseline':>10} {'today':>10} {'ratio':>8}  {'goal':22}")
    row("1. run brun2000 --no-report, 1000 cycles", b["run"], d["run"], "<= 2.5 s",
        d["run"] <= 2.5)  # fmt: skip
    row("   the compiled cycle kernel, per cycle", b["kernel"] * 1e3, d["kernel"] * 1e3,
        ">= 2.4x the baseline's", b["kernel"] / d["kernel"] >= 2.4, "ms")  # fmt: skip
    rep_b, rep_d = b["report"] - b["run"], d["report"] - d["run"]
    row("2. the report of 1000 cycles (extra)", rep_b, rep_d, "<= 1.5 s", rep_d <= 1.5)
    row("3. first run smoke, empty compile cache", b["cold"], d["cold"], "<= 6 s",
        d["cold"] <= 6.0)  # fmt: skip
    print(f"   (1000 cycles are {1000 / d['run']:.0f} cycles/s today, "
          f"{1000 / b['run']:.0f} before)")  # fmt: skip
    print("\n4. ", end="", flush=True)
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "startup.py"), "--repeats",
                    str(max(n, 3))], check=True)  # fmt: skip
    if args.quick:
        return
    print("\n5. sweep speed-up (goal >= 1.9x on 2 workers)", flush=True)
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sweep_speedup.py")], check=True)
    compare_with_solve_ivp(2)


if __name__ == "__main__":
    main()
