"""Device-executed campaigns on a loaded machine: do they complete?

    python benchmarks/device_under_load.py [--runs 20] [--cycles 2] [--burners N]

Starts N CPU-bound processes (default: one per core), the emulator of ``smoke``, and
runs ``fatigue-bench run smoke --plant udp://...?executes=device --cycles 2`` again and
again beside them. Prints each run's outcome (exit code, cycles, time, the load
average, why it stopped), then how many completed and the cycles lost. The goal (issue
27): 20 of 20 complete, 0 lost cycles.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fatigue_bench", *args], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)  # fmt: skip


def main() -> int:
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--runs", type=int, default=20)
    a.add_argument("--cycles", type=int, default=2)
    a.add_argument("--burners", type=int, default=os.cpu_count() or 2)
    a.add_argument("--profile", default="smoke")
    o = a.parse_args()
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
               for _ in range(o.burners)]  # fmt: skip
    emu = _cli("emulate", o.profile, "--listen", "127.0.0.1:0")
    line = emu.stdout.readline()
    port = int(line.rsplit(":", 1)[1])
    completed = lost = 0
    loads = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(o.runs):
                out = Path(tmp) / f"run{i:02d}"
                t0 = time.monotonic()
                plant = f"udp://127.0.0.1:{port}?executes=device"
                r = _cli("run", o.profile, "--plant", plant, "--cycles", str(o.cycles),
                         "--out", str(out), "--no-report", "--quiet")  # fmt: skip
                stdout, stderr = r.communicate(timeout=1800)
                loads.append(os.getloadavg()[0])
                man = json.loads((out / "manifest.json").read_text())
                done = man["completed_cycles"]
                completed += man["status"] == "completed" and done == o.cycles
                lost += o.cycles - done
                why = man.get("reason") or ""
                print(f"run {i + 1:2d}: exit {r.returncode}, {done}/{o.cycles} cycles, "
                      f"{time.monotonic() - t0:5.1f} s, load {loads[-1]:.1f} {why[:120]}",
                      flush=True)  # fmt: skip
    finally:
        emu.terminate()
        emu.communicate(timeout=60)
        for b in burners:
            b.kill()
    print()
    print(f"{o.burners} CPU-bound processes on {os.cpu_count()} cores, load average "
          f"{min(loads):.1f}-{max(loads):.1f}")  # fmt: skip
    print(f"completed campaigns: {completed}/{o.runs} (goal {o.runs}/{o.runs})")
    print(f"lost cycles: {lost} (goal 0)")
    return 0 if completed == o.runs and lost == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
