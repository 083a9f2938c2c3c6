"""Write the bundled variable-amplitude history, profiles/histories/va-10000.csv: 10,000
turning points about a mean of 130 N, each half load cycle's amplitude drawn from a
Rayleigh distribution (sigma 45 N, the amplitudes of a narrow-band Gaussian load) and
kept within 10-250 N, seeded: the file is the same on every machine.

    python benchmarks/make_history.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "profiles" / "histories" / "va-10000.csv"
POINTS, MEAN_N, SIGMA_N, LOW_N, HIGH_N, SEED = 10_000, 130.0, 45.0, 10.0, 250.0, 2026


def history() -> np.ndarray:
    rng = np.random.default_rng(SEED)
    amplitude = rng.rayleigh(SIGMA_N, POINTS)
    sign = np.where(np.arange(POINTS) % 2 == 0, -1.0, 1.0)  # from a valley
    return np.round(np.clip(MEAN_N + sign * amplitude, LOW_N, HIGH_N), 1)


def main() -> None:
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text("load_n\n" + "".join(f"{x:.1f}\n" for x in history()))
    print(f"wrote {OUT} ({POINTS} turning points)")


if __name__ == "__main__":
    main()
