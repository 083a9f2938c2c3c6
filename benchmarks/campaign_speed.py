"""Speed where users wait (issue 34), against the code before that work, in the same run.

Each figure is measured on both trees, interleaved so that both see the same load of this
shared machine, and printed as medians beside its goal and the ratio:

1. The compiled cycle kernel, per cycle, in process, for ``brun2000``, ``specimen`` and
   ``load-control`` as bundled; goal: the fatigue profiles' cycle at most 1.3 times the
   paper's. Beside it the same from the command: ``run --no-report`` of 350 cycles minus
   50, over 300.
2. The landing on the first three cycles of ``specimen`` and ``load-control`` against the
   closed loop with ``solve_ivp`` (LSODA) between the samples, at rtol 1e-10 and 1e-11:
   the landing speed and the contact peak (goal: within 2 %). The two tolerances of the
   reference are printed side by side, for what the reference itself can tell.
3. ``run brun2000 --no-report``, 1000 cycles, warm (goal: at most 4.0 s).
4. The report of 1000 cycles: the default run's wall time minus the ``--no-report``
   run's (goal: at most 2.0 s).
5. ``--help`` and ``validate smoke`` (goals: 0.3 s and 0.5 s).
6. ``sweep --study studies/sn-curve.yaml``, warm (goal: at most 20 s on 2 cores), with
   the fits it prints.

The baseline is commit ``BASELINE`` from ``git archive``, run with the same interpreter
and dependencies (``PYTHONPATH``), each tree with its own compile cache.

Usage: ``python benchmarks/campaign_speed.py [--repeats N] [--quick]`` (``--quick``: no
reference loop, no study).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from baseline import baseline_tree, tree_env  # benchmarks/baseline.py

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "9147ea8"  # main when the work of issue 34 began
PROFILES = ("brun2000", "specimen", "load-control")
FATIGUE = ("specimen", "load-control")
LANDING = ("impact_speed_mm_s", "contact_peak_n")

KERNEL = """
import json, statistics, sys, time
import fatigue_bench

fatigue_bench.configure_cache()  # numba's cache of this tree, before numba loads
import fatigue_bench.sim.simulated as sim
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.campaign.loop import CycleLoop
out = {}
for name in sys.argv[1:]:
    p = load_checked(name)
    loop = CycleLoop(p, sim.SimulatedBench(p)); loop.run_cycle(1)
    spent, kernel = [], sim.run_cycle
    def timed(*a):
        t0 = time.perf_counter(); kernel(*a); spent.append(time.perf_counter() - t0)
    sim.run_cycle = timed
    for n in range(2, 102):
        loop.run_cycle(n)
    sim.run_cycle = kernel
    out[name] = statistics.median(spent)
print(json.dumps(out))
"""

FIRST_CYCLES = """
import json, sys
import fatigue_bench

fatigue_bench.configure_cache()
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.campaign.loop import CycleLoop
from fatigue_bench.sim.simulated import SimulatedBench
out = {}
for name in sys.argv[1:]:
    p = load_checked(name)
    loop = CycleLoop(p, SimulatedBench(p))
    out[name] = [{k: float(v) for k, v in loop.run_cycle(n).items()} for n in (1, 2, 3)]
print(json.dumps(out))
"""

REFERENCE = """
import json, sys
import fatigue_bench

fatigue_bench.configure_cache()
from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.measure.statistics import cycle_statistics
from fatigue_bench.sim.simulated import SimulatedBench
from tests.support.reference_loop import reference_cycle
name, rtol = sys.argv[1], float(sys.argv[2])
p = load_checked(name)
bench, ctl = SimulatedBench(p), assembly.controller(p)
rows = []
for n in (1, 2, 3):
    rec = reference_cycle(bench, ctl, n, rtol=rtol)
    st = cycle_statistics(rec, ctl.reference, assembly.measuring(p, bench.knows_truth))
    rows.append({k: float(st[k]) for k in ("impact_speed_mm_s", "contact_peak_n")})
print(json.dumps(rows))
"""


def child(code: Path, cache: Path, script: str, *args: str) -> dict | list:
    r = subprocess.run([sys.executable, "-c", script, *args], env=tree_env(code, cache),
                       cwd=code, capture_output=True, text=True)  # fmt: skip
    if r.returncode != 0:
        raise SystemExit(f"a child in {code} failed ({r.returncode}):\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def wall(code: Path, cache: Path, args: list[str]) -> float:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "fatigue_bench", *args], env=tree_env(code, cache),
                       cwd=code, capture_output=True, text=True)  # fmt: skip
    if r.returncode not in (0, 1):
        raise SystemExit(f"{args} failed in {code} ({r.returncode}):\n{r.stderr}")
    return time.perf_counter() - t0


def run_wall(code: Path, cache: Path, out: Path, args: list[str]) -> float:
    return wall(code, cache, ["run", *args, "--out", str(out), "--quiet"])


def row(name: str, base: float, today: float, goal: str, met: bool, unit: str = "s") -> None:
    ratio = base / today if today else float("nan")
    print(f"{name:46} {base:8.3f} {unit:2} {today:8.3f} {unit:2} {ratio:6.2f}x  {goal:24} "
          f"{'met' if met else 'MISSED'}")  # fmt: skip


def measure(trees: dict, caches: dict, tmp: Path, repeats: int) -> dict:
    t = {k: {} for k in trees}
    for i in range(repeats):  # interleaved
        for k, code in trees.items():
            c, add = caches[k], (lambda m, v, k=k: t[k].setdefault(m, []).append(v))
            for name, s in child(code, c, KERNEL, *PROFILES).items():
                add(f"kernel {name}", s)
            for name in PROFILES:
                short = run_wall(code, c, tmp / f"s-{k}-{name}-{i}",
                                 [name, "--cycles", "50", "--no-report"])  # fmt: skip
                long = run_wall(code, c, tmp / f"l-{k}-{name}-{i}",
                                [name, "--cycles", "350", "--no-report"])  # fmt: skip
                add(f"command {name}", (long - short) / 300)
            add("run", run_wall(code, c, tmp / f"r-{k}-{i}", ["--no-report"]))
            add("report", run_wall(code, c, tmp / f"p-{k}-{i}", []))
            add("help", wall(code, c, ["--help"]))
            add("validate", wall(code, c, ["validate", "smoke"]))
    return {k: {m: statistics.median(v) for m, v in d.items()} for k, d in t.items()}


def print_cycles(b: dict, d: dict) -> None:
    print("1. a cycle's time (kernel in process / the command's, 350 cycles less 50)")
    for name in PROFILES:
        for how in ("kernel", "command"):
            key = f"{how} {name}"
            ratio = d[key] / d[f"{how} brun2000"]
            goal = f"<= 1.3x brun2000 ({ratio:.2f}x)" if name in FATIGUE else "(the yardstick)"
            met = ratio <= 1.3 if name in FATIGUE else True
            row(f"   {name}, {how}", b[key] * 1e3, d[key] * 1e3, goal, met, "ms")
    print("   (baseline ratios to brun2000: "
          + ", ".join(f"{n} {b[f'kernel {n}'] / b['kernel brun2000']:.2f}x" for n in FATIGUE)
          + ", kernel)")  # fmt: skip


def print_landings(trees: dict, caches: dict) -> None:
    print("\n2. the first three landings against solve_ivp (LSODA), rtol 1e-10 | 1e-11")
    ours = {k: child(code, caches[k], FIRST_CYCLES, *FATIGUE) for k, code in trees.items()}
    for name in FATIGUE:
        refs = {rt: child(ROOT, caches["today"], REFERENCE, name, rt) for rt in ("1e-10", "1e-11")}
        for n in range(3):
            for key in LANDING:
                r10, r11 = refs["1e-10"][n][key], refs["1e-11"][n][key]
                spread = 100 * abs(r10 - r11) / abs(r11)
                cells = []
                for k in trees:
                    v = ours[k][name][n][key]
                    cells.append(f"{k} {v:8.4f} ({100 * (v - r11) / r11:+6.2f} %)")
                met = abs(ours["today"][name][n][key] - r11) <= 0.02 * abs(r11)
                print(f"   {name:12} cycle {n + 1} {key:18} ref {r10:8.4f} | {r11:8.4f} "
                      f"(spread {spread:5.2f} %)  " + "  ".join(cells)
                      + f"  {'met' if met else 'MISSED'}")  # fmt: skip


def print_study(trees: dict, caches: dict, tmp: Path) -> None:
    print("\n6. sweep --study studies/sn-curve.yaml, warm (goal <= 20 s)")
    for k, code in trees.items():
        out = tmp / f"study-{k}"
        args = ["sweep", "--study", "studies/sn-curve.yaml", "--quiet"]
        wall(code, caches[k], [*args, "--out", str(out) + "-warm"])  # compile, warm
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "fatigue_bench", *args, "--out", str(out)],
                           env=tree_env(code, caches[k]), cwd=code, capture_output=True,
                           text=True)  # fmt: skip
        spent = time.perf_counter() - t0
        keep = ("ASTM E739", "maximum likelihood", "Miner's sum")
        fits = [" ".join(ln.split()) for ln in r.stdout.splitlines() if ln.strip().startswith(keep)
                or "fail their acceptance" in ln]  # fmt: skip
        print(f"   {k:8} {spent:6.1f} s (rc {r.returncode})")
        for line in fits:
            print(f"      {line}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    sys.stdout.reconfigure(line_buffering=True)
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        trees = {"baseline": baseline_tree(tmp, BASELINE), "today": ROOT}
        caches = {k: tmp / f"numba-{k}" for k in trees}
        for k, code in trees.items():  # compile each once: the warm figures
            for name in PROFILES:
                run_wall(code, caches[k], tmp / f"warm-{k}-{name}", [name, "--cycles", "2"])
        med = measure(trees, caches, tmp, args.repeats)
        b, d = med["baseline"], med["today"]
        print(f"campaign speed, medians of {args.repeats} (baseline: {BASELINE}, same "
              "interpreter, interleaved)")  # fmt: skip
        print(f"{'':46} {'baseline':>11} {'today':>11} {'ratio':>7}  goal")
        print_cycles(b, d)
        if not args.quick:
            print_landings(trees, caches)
        print()
        row("3. run brun2000 --no-report, 1000 cycles", b["run"], d["run"], "<= 4.0 s",
            d["run"] <= 4.0)  # fmt: skip
        rep_b, rep_d = b["report"] - b["run"], d["report"] - d["run"]
        row("4. the report of 1000 cycles (extra)", rep_b, rep_d, "<= 2.0 s", rep_d <= 2.0)
        row("5. --help", b["help"], d["help"], "<= 0.3 s", d["help"] <= 0.3)
        row("   validate smoke", b["validate"], d["validate"], "<= 0.5 s", d["validate"] <= 0.5)
        if not args.quick:
            print_study(trees, caches, tmp)


if __name__ == "__main__":
    main()
