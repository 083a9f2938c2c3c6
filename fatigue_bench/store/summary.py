"""Campaign aggregates of the per-cycle table, one column at a time (memory: one column)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..spec.statistics import STATISTICS
from .arrow import arrow, column_of

if TYPE_CHECKING:
    import pandas as pd

PERCENTILES = (50, 95, 99)


def badness(col: np.ndarray, low: float | None, high: float | None) -> np.ndarray:
    """How far each value lies beyond a limit ``[low, high]`` (either may be None):
    positive outside, the margin left (negative) inside. The worst value of a judged
    statistic is the one of largest badness: for a lower bound, the furthest below it."""
    hi = col - high if high is not None else np.full(col.shape, -np.inf)
    lo = low - col if low is not None else np.full(col.shape, -np.inf)
    return np.maximum(hi, lo)


def column_aggregates(name: str, col: np.ndarray, cycles: np.ndarray,
                      limit: tuple[float | None, float | None] | None = None) -> dict:  # fmt: skip
    """Count, mean, std, min, max, percentiles and the worst cycle of one statistic.

    ``worst`` is, for a statistic the profile judges (``limit``: its min and max), the
    value furthest beyond the limit (or nearest to it, when none breaks it); else the
    largest value, or for a signed statistic (a static error) the value of largest
    magnitude, with its sign; ``cycle_of_worst`` is its cycle."""
    finite = np.isfinite(col)
    if not finite.any():
        return {"count": 0}
    vals = col[finite]
    if limit is not None:
        score = np.where(finite, badness(col, *limit), -np.inf)
    else:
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


def aggregates(table: pd.DataFrame, limits: dict | None = None) -> dict:
    """The aggregates of every statistic (``limits``: ``name -> (min, max)`` of those the
    profile judges)."""
    cycles, limits = table["cycle"].to_numpy(), limits or {}
    return {
        name: column_aggregates(
            name, table[name].to_numpy(dtype=float), cycles, limits.get(name)
        )  # fmt: skip
        for name in STATISTICS
        if name != "cycle" and name in table
    }


def aggregates_of_file(path: Path, limits: dict | None = None) -> dict:
    """:func:`aggregates` of a cycles.parquet, read one column at a time."""
    limits = limits or {}
    pf = arrow()[1].ParquetFile(path)
    cycles = column_of(pf.read(columns=["cycle"]), "cycle")
    out = {}
    for name in STATISTICS:
        if name == "cycle" or name not in pf.schema_arrow.names:
            continue
        col = column_of(pf.read(columns=[name]), name).astype(float)
        out[name] = column_aggregates(name, col, cycles, limits.get(name))
    return out
