"""Step-size study of the fixed-step plant against a tight solve_ivp reference.

Open-loop sequence: move forward at 3 V, press on the rigid structure at 0.5 V,
release at -2 V, run back to the end stop at -4 V (5.1 s). For each count of free-motion
steps per 1 ms control period, print the largest deviation of position, pressures and
velocity from Radau at rtol 1e-10, with and without dry friction.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import fatigue_bench  # noqa: E402

fatigue_bench.configure_cache()  # numba's cache of this tree, before numba loads
from fatigue_bench.campaign.inputs import load_checked as load_profile  # noqa: E402
from fatigue_bench.plant.integrator import advance  # noqa: E402
from fatigue_bench.plant.params import BenchParams  # noqa: E402
from fatigue_bench.plant.simulate import rest_state  # noqa: E402
from tests.support.reference_plant import reference_response  # noqa: E402

DT = 1e-3
SEQ = np.concatenate(
    [np.zeros(100), 3 * np.ones(1400), 0.5 * np.ones(500), -2 * np.ones(600), -4 * np.ones(1000)]
)


def fixed(bp, n):
    p, x = bp.to_array(), rest_state(bp, -0.227)
    out = np.empty((len(SEQ), 6))
    for k in range(len(SEQ)):
        out[k] = x
        advance(x, SEQ[k], p, DT, n)
    return out


def main():
    base = BenchParams.from_bench(load_profile("brun2000").bench)
    print("substeps  friction   max|dy| mm  max|dp_P| Pa  max|dp_N| Pa  max|dv| mm/s")
    for label, bp in (("dry", base), ("viscous", base.with_(coulomb_n=0.0, static_n=0.0))):
        t0 = time.perf_counter()
        ref = reference_response(rest_state(bp, -0.227), SEQ, bp.to_array(), DT, rtol=1e-10)
        t_ref = time.perf_counter() - t0
        for n in (1, 2, 3, 5, 10, 20):
            d = np.abs(fixed(bp, n) - ref).max(axis=0)
            print(
                f"{n:8d}  {label:8s} {d[3] * 1e3:11.4f}  {d[0]:12.1f}  {d[1]:12.1f}  "
                f"{d[2] * 1e3:11.2f}"
            )
        print(f"          (solve_ivp reference took {t_ref:.2f} s)")
    print(
        "Pressure sensor noise is 1000 Pa (1 sigma), the encoder resolution 0.01 mm. The\n"
        "substeps are the free motion's RK4 steps a period; contacts, stick and slip and the\n"
        "pressure equations choose their own, and events (zero speed, breakaway, contact\n"
        "edges, the spool's null) are located, as the reference locates them. Default: 1\n"
        "step a period, already well below the encoder resolution and the pressure noise."
    )


if __name__ == "__main__":
    main()
