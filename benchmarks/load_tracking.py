"""The load the specimen feels, against what the profile asks for (1000 cycles each).

Prints, in one run, the per-cycle statistics of the true load for the paper's benchmark
(`brun2000`), the compliant specimen under the paper's pressure law (`specimen` with
`control.force.feedback: pressures` and the paper's switch), the specimen under load
control (`specimen`), and the rigid structure under load control (`load-control`), with
the goals beside them and the pressure-estimated force of Eq. 7 for comparison.

    python benchmarks/load_tracking.py            # 1000 cycles each
    python benchmarks/load_tracking.py --cycles 100
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]

RUNS = {
    "brun2000": ["brun2000"],
    "specimen, pressures (the paper's law)": [
        "specimen",
        "--set",
        "control.force.feedback=pressures",
        "--set",
        "references.switch.strategy=desired-position",
        "--set",
        "references.force.wait_s=0.4",
        "--set",
        "control.force.bandwidth_hz=30",
    ],
    "specimen, load control": ["specimen"],
    "load-control (rigid)": ["load-control"],
}
#: goals on every cycle: statistic -> bound (the load issue's, and "control beyond the
#: paper"'s for the rigid landing: 1 % of the 250 N plateau, 2 % on the peak, 10 % landing)
GOALS = {
    "specimen, load control": {
        "load_mae_n": 2.3,
        "load_max_err_n": 12.5,
        "contact_peak_n": 12.5,
        "plateau_err_pct": 0.8,
    },
    "load-control (rigid)": {
        "load_mae_n": 2.5,
        "load_max_err_n": 25.0,
        "contact_peak_n": 25.0,
        "plateau_err_pct": 2.0,
        "pos_mae_mm": 1.6,
        "static_abs_mm": 0.6,
        "u_sat_frac": 0.0,
    },
}
#: goals on the mean over the cycles
MEAN_GOALS = {"load-control (rigid)": {"contact_peak_n": 10.0}}
COLS = [
    "load_mae_n",
    "load_max_err_n",
    "contact_peak_n",
    "plateau_err_pct",
    "force_mae_n",
    "force_max_err_n",
    "pos_mae_mm",
    "static_abs_mm",
    "u_sat_frac",
]


def run(args: list[str], cycles: int, out: Path) -> pd.DataFrame:
    cmd = [
        sys.executable,
        "-m",
        "fatigue_bench",
        "run",
        *args,
        "--cycles",
        str(cycles),
        "--out",
        str(out),
        "--no-report",
        "--quiet",
    ]
    subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    t = pd.read_parquet(out / "cycles.parquet")
    t["plateau_err_pct"] = (t.force_peak_n / 250.0 - 1.0).abs() * 100
    t["static_abs_mm"] = t[["static_err_fwd_mm", "static_err_bwd_mm"]].abs().max(axis=1)
    return t


def main() -> None:
    cycles = int(sys.argv[sys.argv.index("--cycles") + 1]) if "--cycles" in sys.argv else 1000
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(2) as pool:
        futures = {
            k: pool.submit(run, a, cycles, Path(tmp) / f"r{i}")
            for i, (k, a) in enumerate(RUNS.items())
        }
        tables = {k: f.result() for k, f in futures.items()}
    print(
        f"{cycles} cycles each, default seed; mean / worst cycle; (goal) and the cycles over it\n"
    )
    for name, t in tables.items():
        print(name)
        goals = GOALS.get(name, {})
        for c in COLS:
            g = goals.get(c)
            extra = ""
            if g is not None:
                bad = int((t[c] > g + 1e-12).sum())
                met = "met on every cycle" if not bad else f"{bad} cycles over"
                extra = f"   (goal <= {g:g}: {met})"
            mg = MEAN_GOALS.get(name, {}).get(c)
            if mg is not None:
                extra += f"   (mean goal <= {mg:g}: {'met' if t[c].mean() <= mg else 'missed'})"
            print(f"   {c:16s} {t[c].mean():9.3f} / {t[c].max():9.3f}{extra}")
        print()


if __name__ == "__main__":
    main()
