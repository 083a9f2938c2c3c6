"""How soon the command answers: ``--help``, ``validate smoke`` and the first cycle of a
warm ``run smoke``, against the baseline (the code before the lazy imports) in the same
run, interleaved, medians.

The baseline is commit ``BASELINE`` from ``git archive`` in a temporary folder, run with
the same interpreter and dependencies (``PYTHONPATH``). Goals (issue 19): ``--help`` at
most 0.3 s, ``validate smoke`` at most 0.5 s, the first cycle within 0.6 s of the command.

Beside them it measures the floor of any command that runs compiled code: a fresh
interpreter that imports numpy and numba and calls one cached one-line ``@njit``
function. Before its first cycle a run also pays its own imports and the controller's
design, so the first cycle cannot come sooner than this floor.

Usage: ``python benchmarks/startup.py [--repeats N]``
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
BASELINE = "5e01d11"  # main before the lazy imports
GOALS = {"--help": 0.3, "validate smoke": 0.5, "first cycle of run smoke": 0.6}


def wall(code: Path, args: list[str], cache: Path) -> float:
    env = tree_env(code, cache)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "fatigue_bench", *args], env=env, cwd=code,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)  # fmt: skip
    return time.perf_counter() - t0


def first_cycle(code: Path, cache: Path, out: Path) -> float:
    """Seconds from the command to the first cycle's row in cycles.csv (warm cache)."""
    env = tree_env(code, cache)
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "fatigue_bench", "run", "smoke", "--out", str(out), "--quiet",
         "--no-report"], env=env, cwd=code, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)  # fmt: skip
    csv, seen = out / "cycles.csv", float("nan")
    while proc.poll() is None:
        if seen != seen and csv.exists() and len(csv.read_bytes().splitlines()) > 1:
            seen = time.perf_counter() - t0
        time.sleep(0.002)
    return seen


FLOOR = """
import numpy as np
from numba import njit

@njit(cache=True)
def total(x):
    return x.sum()

total(np.ones(3))
"""


def numba_floor(tmp: Path) -> float:
    """Seconds of a fresh interpreter that calls one cached ``@njit`` function (warm)."""
    script = tmp / "floor.py"  # a file: numba caches only functions with a source file
    script.write_text(FLOOR)
    env = {**tree_env(tmp, tmp / "numba-floor")}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, str(script)], env=env, check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    n = ap.parse_args().repeats
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        trees = {"baseline": baseline_tree(tmp, BASELINE), "today": ROOT}
        caches = {k: tmp / f"numba-{k}" for k in trees}
        for k, code in trees.items():  # compile each once: the figures are warm ones
            first_cycle(code, caches[k], tmp / f"warm-{k}")
        times: dict[str, dict[str, list[float]]] = {k: {g: [] for g in GOALS} for k in trees}
        numba_floor(tmp)  # compiles it once
        floor = []
        for i in range(n):  # interleaved: both see the same load
            floor.append(numba_floor(tmp))
            for k, code in trees.items():
                times[k]["--help"].append(wall(code, ["--help"], caches[k]))
                times[k]["validate smoke"].append(wall(code, ["validate", "smoke"], caches[k]))
                times[k]["first cycle of run smoke"].append(
                    first_cycle(code, caches[k], tmp / f"run-{k}-{i}"))  # fmt: skip
    print(f"startup, medians of {n} (baseline: {BASELINE}, same interpreter, interleaved)")
    print(f"{'':28} {'baseline':>9} {'today':>9} {'ratio':>7} {'goal':>7}")
    for g, goal in GOALS.items():
        b, t = statistics.median(times["baseline"][g]), statistics.median(times["today"][g])
        met = "met" if t <= goal else "MISSED"
        print(f"{g:28} {b:8.3f}s {t:8.3f}s {t / b:6.2f}x {goal:6.1f}s  {met}")
    print(f"the floor of compiled code: numpy + numba + one cached function, "
          f"{statistics.median(floor):.3f} s")  # fmt: skip


if __name__ == "__main__":
    main()
