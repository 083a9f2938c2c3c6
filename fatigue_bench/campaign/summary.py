"""Campaign aggregates from the per-cycle table."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .columns import STATISTICS

PERCENTILES = (50, 95, 99)


def aggregates(table: pd.DataFrame) -> dict:
    out = {}
    for name in STATISTICS:
        if name == "cycle" or name not in table:
            continue
        col = table[name].to_numpy(dtype=float)
        finite = col[np.isfinite(col)]
        if finite.size == 0:
            out[name] = {"count": 0}
            continue
        k_max = int(np.nanargmax(col))
        out[name] = {
            "count": int(finite.size),
            "mean": float(finite.mean()),
            "std": float(finite.std()),
            "min": float(finite.min()),
            "max": float(finite.max()),
            **{f"p{p}": float(np.percentile(finite, p)) for p in PERCENTILES},
            "cycle_of_max": int(table["cycle"].iloc[k_max]),
        }
    return out
