"""The paper's benchmark beaten on its own bench: `brun2000-plus` against `brun2000`.

Runs, 1000 cycles each at the default seed on the simulated bench: `brun2000` (the paper's
method), `brun2000` with the force-end release alone, `brun2000-plus` (that release and a
learnt feed-forward), and two studies of what bounds the goals it misses: `brun2000-plus`
with noise-free pressure transducers (how much of the Eq. 7 force error is the sensors'
noise) and `brun2000-plus` landed by the soft-landing creep on the load cell, with the
1 s wait, the creep from the move's end, its pressure filter and the load damping
`load-control` gives it, and without learning, which does not combine with a creep yet
(what a soft landing costs the Eq. 7 force).
Prints each statistic's mean and worst cycle, the paper's figure, and every goal beside
the cycles that miss it.

    python benchmarks/beyond_paper.py               # 1000 cycles each
    python benchmarks/beyond_paper.py --cycles 100
"""

from __future__ import annotations

import math
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd
from scipy.stats import norm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import fatigue_bench  # noqa: E402

fatigue_bench.configure_cache()  # numba's cache of this tree, before numba loads
from benchmarks.load_tracking import run  # noqa: E402
from fatigue_bench.campaign.acceptance import verdict  # noqa: E402
from fatigue_bench.campaign.inputs import load_checked  # noqa: E402
from fatigue_bench.spec.statistics import PAPER as SPEC_PAPER  # noqa: E402

RUNS = {
    "brun2000 (the paper's method)": ["brun2000"],
    "brun2000, release force-end": ["brun2000", "--set", "references.switch.release=force-end"],
    "brun2000-plus": ["brun2000-plus"],
    "brun2000-plus, noise-free pressures": [
        "brun2000-plus", "--set", "bench.sensors.pressure_noise_pa=0",
    ],
    "brun2000-plus, soft landing on the load cell": [
        "brun2000-plus", "--set", "control.learning.enabled=false",
        "--set", "references.switch.strategy=soft-landing",
        "--set", "control.force.feedback=load-cell", "--set", "control.force.load_proportional=0",
        "--set", "references.switch.approach_lead_m=1e-5", "--set", "references.force.wait_s=1.0",
        "--set", "references.switch.threshold_m=0.22699",
        "--set", "control.observer.approach_pressure_filter_hz=0.5",
        "--set", "control.force.load_damping_n_s_m=500",
    ],
}  # fmt: skip
PLUS = "brun2000-plus"
#: the issue's goals for brun2000-plus, on every cycle
GOALS = {
    "pos_mae_mm": 0.3,
    "static_abs_mm": 0.05,
    "force_max_err_n": 7.0,
    "u_sat_frac": 0.0,
    "contact_peak_n": 25.0,
}
#: the paper's measured figures, as the run tables show them; the larger of the two ends
#: (+0.4 and -0.6 mm) for the static error
PAPER = {**SPEC_PAPER, "static_abs_mm": "0.6"}
COLS = ["pos_mae_mm", "pos_max_err_mm", "static_abs_mm", "force_mae_n", "force_max_err_n",
        "u_max_v", "u_sat_frac", "impact_speed_mm_s", "contact_peak_n",
        "load_max_err_n"]  # fmt: skip


def noise_share(t: pd.DataFrame, bound: float) -> tuple[float, float]:
    """The pressure transducers' noise alone on the Eq. 7 force (its standard deviation,
    N) and the share of cycles in which it exceeds ``bound`` over the force phase, were
    the tracking perfect (the card's noise, the run's force-phase length)."""
    from fatigue_bench.plant.params import BenchParams

    prof = load_checked(PLUS)
    bp = BenchParams.from_bench(prof.bench)
    sigma = prof.bench.sensors.pressure_noise_pa * math.hypot(bp.area_p_m2, bp.area_n_m2)
    n = float((t.t_switch_position_s - t.t_switch_force_s).median() / prof.control.sample_period_s)
    p_sample = 2.0 * norm.sf(bound / sigma)
    return sigma, 1.0 - (1.0 - p_sample) ** n


def main() -> None:
    cycles = int(sys.argv[sys.argv.index("--cycles") + 1]) if "--cycles" in sys.argv else 1000
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(2) as pool:
        futures = {k: pool.submit(run, a, cycles, Path(tmp) / f"r{i}")
                   for i, (k, a) in enumerate(RUNS.items())}  # fmt: skip
        tables = {k: f.result() for k, f in futures.items()}
    print(f"{cycles} cycles each, default seed; mean / worst cycle [the paper's figure]\n")
    limits = load_checked("brun2000").acceptance  # the paper's
    for name, t in tables.items():
        failing = verdict(t, limits)["failing_cycles"]
        print(f"{name}   ({failing} cycles fail the paper's limits)")
        for c in COLS:
            paper = f"   [{PAPER[c]}]" if c in PAPER else ""
            print(f"   {c:16s} {t[c].mean():9.3f} / {t[c].max():9.3f}{paper}")
        print()
    plus = tables[PLUS]
    for c, g in GOALS.items():
        over = plus[plus[c] > g + 1e-12]
        bad = len(over)
        pairs = zip(over.cycle[:6], over[c][:6], strict=True)
        first = ", ".join(f"{n} ({v:.3g})" for n, v in pairs)
        said = "met" if not bad else f"missed: {bad} of {len(plus)} cycles over ({first}...)"
        print(f"goal: {PLUS} {c} <= {g:g} on every cycle: {said} (worst {plus[c].max():.4g})")
    sigma, share = noise_share(plus, GOALS["force_max_err_n"])
    quiet = tables["brun2000-plus, noise-free pressures"].force_max_err_n
    print(f"  bound: the pressure transducers' noise alone is {sigma:.2f} N (1 sd) on the Eq. 7 "
          f"force; over a force phase it exceeds {GOALS['force_max_err_n']:g} N in "
          f"{100 * share:.1f} % of cycles with perfect tracking (~{share * len(plus):.0f} of "
          f"{len(plus)}); noise-free, the Eq. 7 force max error is {quiet.mean():.2f} mean, "
          f"{quiet.max():.2f} worst")  # fmt: skip
    soft = tables["brun2000-plus, soft landing on the load cell"]
    print(
        f"  bound: landed softly (contact peak {soft.contact_peak_n.mean():.1f} mean, "
        f"{soft.contact_peak_n.max():.1f} worst), the Eq. 7 force max error is "
        f"{soft.force_max_err_n.mean():.1f} mean, {soft.force_max_err_n.max():.1f} worst: "
        "while the carriage creeps the pneumatic force holds friction, F_d is the baseline"
    )


if __name__ == "__main__":
    main()
