"""The rigid landing on benches the card does not know (issue 30's goal on the robustness plants).

Reads a finished ``fatigue-bench sweep --study studies/landing-robustness.yaml`` (load-control
on the 60 plants of the robustness study, designed on the card and on each plant's
identification, 100 cycles each) and prints, for each design, how many plants meet each
goal of the rigid landing on every one of their cycles:

- every landing at most 25 N (10 % of the plateau);
- the mean contact peak at most 10 N;
- the load MAE at most 1 % of the plateau;
- the peak load within 2 % of the plateau.

Beside them: the landings above 25 N per plant (median, 90th percentile), and the failures
against the plant's breakaway excess ``F_s - F_c`` (the force a carriage that breaks away
has left over to accelerate on to the structure), the measured bound where a goal is missed.

Usage: ``python benchmarks/landing_robustness.py SWEEP_DIR``
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

PLATEAU_N = 250.0
SHARE_GOAL = 0.95
EXCESS_SPLIT_N = 12.0  # F_s - F_c: the default card's is 10 N


def _cycles(sweep_dir: Path, vid: str) -> pd.DataFrame:
    from fatigue_bench.store.rundir import RunFolder

    run = RunFolder.open(sweep_dir / "variants" / vid).read(finished=True)
    return run.table(["contact_peak_n", "load_mae_n", "force_peak_n"])


def plant_rows(sweep_dir: Path) -> pd.DataFrame:
    """One row per variant that ran: its plant's friction and its landing goals."""
    table = pd.read_parquet(sweep_dir / "variants.parquet")
    if "design" not in table:
        table["design"] = "card"
    ran = table[table["status"].isin(["completed", "failed-acceptance"])]
    rows = []
    for _, v in ran.iterrows():
        c = _cycles(sweep_dir, v["id"])
        peak = (c["force_peak_n"] / PLATEAU_N - 1.0).abs()
        rows.append({
            "id": v["id"], "design": v["design"],
            "excess_n": v["plant.friction.static_n"] - v["plant.friction.coulomb_n"],
            "over_25": int((c["contact_peak_n"] > 0.1 * PLATEAU_N).sum()),
            "cycles": len(c),
            "every_25": bool((c["contact_peak_n"] <= 0.1 * PLATEAU_N).all()),
            "mean_10": bool(c["contact_peak_n"].mean() <= 10.0),
            "mae_1pct": bool((c["load_mae_n"] <= 0.01 * PLATEAU_N).all()),
            "peak_2pct": bool((peak <= 0.02).all()),
            "worst_n": float(c["contact_peak_n"].max()),
            "mean_n": float(c["contact_peak_n"].mean()),
        })  # fmt: skip
    return pd.DataFrame(rows)


def report(sweep_dir: Path) -> None:
    rows = plant_rows(sweep_dir)
    table = pd.read_parquet(sweep_dir / "variants.parquet")
    invalid = int((table["status"] == "invalid").sum())
    print(f"landing study {sweep_dir}: {table['draw'].nunique()} plants drawn, "
          f"{len(table)} variants, {invalid} invalid (no bench: static below Coulomb)")  # fmt: skip
    goals = (("every_25", "every landing <= 25 N"), ("mean_10", "mean contact peak <= 10 N"),
             ("mae_1pct", "load MAE <= 1 % (every cycle)"),
             ("peak_2pct", "peak load within 2 % (every cycle)"))  # fmt: skip
    for design, g in rows.groupby("design", sort=False):
        n = len(g)
        print(f"\ndesigned on the {design} ({n} plants)")
        for key, label in goals:
            share = g[key].mean()
            print(f"   {label:38s} {int(g[key].sum()):3d}/{n:<3d} {share:5.0%}")
        three = g["mean_10"] & g["mae_1pct"] & g["peak_2pct"]
        four = three & g["every_25"]
        print(f"   {'mean, MAE and peak together':38s} {int(three.sum()):3d}/{n:<3d} "
              f"{three.mean():5.0%}")  # fmt: skip
        verdict = "held" if four.mean() >= SHARE_GOAL else "MISSED"
        print(f"   {'all four (the goal: 95 %)':38s} {int(four.sum()):3d}/{n:<3d} "
              f"{four.mean():5.0%}   {verdict}")  # fmt: skip
        over = g["over_25"] / g["cycles"] * 100
        print(f"   landings above 25 N per 100 cycles: median {np.median(over):.0f}, "
              f"90th percentile {np.percentile(over, 90):.0f}, none on {int((over == 0).sum())} "
              "plants")  # fmt: skip
        for name, part in (("<=", g[g["excess_n"] <= EXCESS_SPLIT_N]),
                           (">", g[g["excess_n"] > EXCESS_SPLIT_N])):  # fmt: skip
            if len(part) == 0:
                continue
            both = part["mean_10"] & part["mae_1pct"] & part["peak_2pct"]
            print(f"   F_s - F_c {name} {EXCESS_SPLIT_N:.0f} N: {len(part):2d} plants, mean, MAE "
                  f"and peak on {int(both.sum())}, every landing <= 25 N on "
                  f"{int(part['every_25'].sum())}; landings above 25 N per 100: median "
                  f"{np.median(part['over_25'] / part['cycles'] * 100):.0f}")  # fmt: skip
        rho = np.corrcoef(g["excess_n"], g["over_25"])[0, 1] if n > 2 else float("nan")
        print(f"   landings above 25 N against F_s - F_c: correlation {rho:.2f}")


def main() -> None:
    if len(sys.argv) != 2:
        sys.exit(__doc__.rsplit("Usage: ", 1)[1].strip())
    import fatigue_bench

    fatigue_bench.configure_cache()
    report(Path(sys.argv[1]))


if __name__ == "__main__":
    main()
