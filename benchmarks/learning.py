"""Cycle-to-cycle learning on the paper's benchmark: errors after 20 cycles, with and without.

Prints each error statistic averaged over cycles 16-20 for the plain controller and
with learning on (control.learning.enabled), and the change.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import fatigue_bench  # noqa: E402

fatigue_bench.configure_cache()  # numba's cache of this tree, before numba loads
from fatigue_bench.campaign.inputs import apply_checked, load_checked  # noqa: E402
from tests.support.simulate import simulate  # noqa: E402

STATS = ["pos_mae_mm", "pos_max_err_mm", "force_mae_n", "force_max_err_n", "load_mae_n", "u_max_v"]


def run(learning: bool, cycles: int = 20) -> pd.DataFrame:
    prof = apply_checked(load_checked("brun2000"), {"control.learning.enabled": learning}, "--set")
    return simulate(prof, cycles)[0]


def main() -> None:
    plain, learnt = run(False), run(True)
    print("brun2000, cycles 16-20 (mean), plain controller against learning on:")
    print(f"{'statistic':18s} {'plain':>9s} {'learning':>9s} {'change':>8s}")
    for s in STATS:
        a, b = plain[s].iloc[15:].mean(), learnt[s].iloc[15:].mean()
        print(f"{s:18s} {a:9.3f} {b:9.3f} {100 * (b / a - 1):+7.1f}%")
    print(
        "pos_mae_mm over the first cycles with learning:",
        ", ".join(f"{v:.3f}" for v in learnt.pos_mae_mm.iloc[:8]),
    )


if __name__ == "__main__":
    main()
