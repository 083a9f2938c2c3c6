"""Does the real-time link hold 1 kHz? Measured (never asserted in the tests).

Runs of ``tests/data/link-smoke.yaml`` over UDP against ``fatigue-bench emulate`` on
loopback, one cycle each (5400 samples), beside a CPU-bound simulated campaign (the
machine has 2 cores: emulator, host and the load compete), in three ways:

1. **baseline**: the host loop of commit 2ab403c (protocol v1: the per-sample path in
   the interpreter), from ``git archive`` into a temporary folder;
2. **host-executed**: today's host loop (compiled, outside the interpreter);
3. **device-executed**: ``?executes=device`` (the device runs the controller step).

For each it prints the median and the worst run of the late commands per cycle (and
their share of the samples), the p99 and largest period jitter, the lost frames, and how
many runs aborted; then the ratios of the medians of late commands and p99 jitter
against the baseline.

Usage: ``python benchmarks/link_timing.py [--runs N] [--quiet-machine]`` (default 5
runs per way; ``--quiet-machine``: without the CPU-bound load).
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
from baseline import baseline_tree, tree_env  # benchmarks/baseline.py

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "2ab403c"
PROFILE = ROOT / "tests" / "data" / "link-smoke.yaml"


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_run(code: Path, plant_query: str, tmp: Path, i: int) -> dict:
    """One cycle over the link with the package in ``code``; its cycle row (or the abort)."""
    env = tree_env(code, tmp / "numba" / code.name)
    cli = [sys.executable, "-m", "fatigue_bench"]
    port = free_port()
    serve = [*cli, "emulate", "smoke", "--listen", f"127.0.0.1:{port}", "--watchdog-periods", "500"]
    emu = subprocess.Popen(serve, cwd=tmp, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)  # fmt: skip
    try:
        emu.stdout.readline()  # listening
        out = tmp / f"{code.name}{plant_query.replace('?', '-').replace('=', '-')}-{i}"
        r = subprocess.run([*cli, "run", str(PROFILE), "--cycles", "1", "--plant",
                            f"udp://127.0.0.1:{port}{plant_query}", "--out", str(out),
                            "--no-report", "--quiet"], cwd=tmp, env=env, capture_output=True,
                           text=True, timeout=300)  # fmt: skip
    finally:
        emu.kill()
        emu.communicate(timeout=30)
    rows = out / "cycles.parquet"
    if r.returncode == 3 or not rows.exists():
        return {"aborted": 1}
    row = pd.read_parquet(rows).iloc[0]
    return {"aborted": 0, "late": row.late_commands, "p99": row.jitter_p99_us,
            "max": row.jitter_max_us, "lost": row.lost_frames}  # fmt: skip


def load() -> subprocess.Popen:
    """A CPU-bound simulated campaign, on and on."""
    script = ("import subprocess, sys, tempfile\n"
              "while True:\n"
              "    with tempfile.TemporaryDirectory() as d:\n"
              "        subprocess.run([sys.executable, '-m', 'fatigue_bench', 'run', "
              "'brun2000', '--no-report', '--quiet', '--out', d + '/r'])\n")  # fmt: skip
    return subprocess.Popen([sys.executable, "-c", script], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip


def summary(name: str, runs: list[dict]) -> dict:
    done = [r for r in runs if not r["aborted"]]
    keys = ("late", "p99", "max", "lost")
    med = {k: statistics.median(r[k] for r in done) if done else float("nan") for k in keys}
    worst = {k: max(r[k] for r in done) if done else float("nan") for k in keys}
    for what, m in (("median", med), ("worst run", worst)):
        print(
            f"{name:<16} {what:<9}  late {m['late']:6.1f} /cycle ({m['late'] / 5400:7.3%})"
            f"  p99 {m['p99']:6.0f} us  max {m['max']:6.0f} us  lost {m['lost']:4.0f}"
            + (f"  aborted {len(runs) - len(done)}/{len(runs)}" if what == "median" else "")
        )
    return med


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--quiet-machine", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        ways = [("baseline", baseline_tree(tmp, BASELINE), ""), ("host-executed", ROOT, ""),
                ("device-executed", ROOT, "?executes=device")]  # fmt: skip
        for _, code, query in ways:  # compile (or load) once, outside the measurement
            one_run(code, query, tmp, -1)
        hog = None if args.quiet_machine else load()
        time.sleep(2)
        try:
            results = {name: [] for name, _, _ in ways}
            for i in range(args.runs):  # interleaved: the machine's moods hit every way
                for name, code, query in ways:
                    results[name].append(one_run(code, query, tmp, i))
            loadavg = os.getloadavg()[0]
        finally:
            if hog:
                hog.kill()
        beside = "quiet machine" if args.quiet_machine else "beside a CPU-bound campaign"
        print(
            f"one cycle of {PROFILE.name} (5400 samples at 1 kHz) per run, {args.runs} runs "
            f"per way, {beside} (load average {loadavg:.1f}, {os.cpu_count()} cores)"
        )
        med = {name: summary(name, runs) for name, runs in results.items()}
        base = med["baseline"]
        for name in ("host-executed", "device-executed"):
            m = med[name]
            late = m["late"] / base["late"] if base["late"] else float("nan")
            p99 = m["p99"] / base["p99"] if base["p99"] else float("nan")
            print(f"{name} / baseline: late commands x{late:.3f}, p99 jitter x{p99:.3f}")


if __name__ == "__main__":
    main()
