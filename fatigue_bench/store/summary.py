"""Campaign aggregates of the per-cycle table, one column at a time (memory: one column)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from ..spec.statistics import STATISTICS

PERCENTILES = (50, 95, 99)


def column_aggregates(name: str, col: np.ndarray, cycles: np.ndarray) -> dict:
    """Count, mean, std, min, max, percentiles and the worst cycle of one statistic.

    ``worst`` is the largest value, or for a signed statistic (a static error) the value
    of largest magnitude, with its sign; ``cycle_of_worst`` is its cycle."""
    finite = np.isfinite(col)
    if not finite.any():
        return {"count": 0}
    vals = col[finite]
    score = np.where(finite, np.abs(col) if STATISTICS[name].signed else col, -np.inf)
    k_max = int(np.nanargmax(np.where(finite, col, -np.inf)))
    k_worst = int(np.argmax(score))
    return {
        "count": int(vals.size),
        "mean": float(vals.mean()),
        "std": float(vals.std()),
        "min": float(vals.min()),
        "max": float(vals.max()),
        **{f"p{p}": float(np.percentile(vals, p)) for p in PERCENTILES},
        "cycle_of_max": int(cycles[k_max]),
        "worst": float(col[k_worst]),
        "cycle_of_worst": int(cycles[k_worst]),
    }


def aggregates(table: pd.DataFrame) -> dict:
    cycles = table["cycle"].to_numpy()
    return {
        name: column_aggregates(name, table[name].to_numpy(dtype=float), cycles)
        for name in STATISTICS
        if name != "cycle" and name in table
    }


def aggregates_of_file(path: Path) -> dict:
    """:func:`aggregates` of a cycles.parquet, read one column at a time."""
    pf = pq.ParquetFile(path)
    cycles = pf.read(columns=["cycle"]).column(0).to_numpy()
    out = {}
    for name in STATISTICS:
        if name == "cycle" or name not in pf.schema_arrow.names:
            continue
        col = pf.read(columns=[name]).column(0).to_numpy().astype(float)
        out[name] = column_aggregates(name, col, cycles)
    return out
