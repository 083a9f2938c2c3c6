"""Marks on a cycle's figures: where a series leaves the axes, and where it is largest."""

from __future__ import annotations

import numpy as np


def off_scale(ax, t, values, low: float, high: float, color: str) -> None:
    """Say where a series leaves the axes, and how far it goes (an impact spike)."""
    v = np.asarray(values, dtype=float)
    for beyond, edge, va in ((v < low, low, "bottom"), (v > high, high, "top")):
        if np.any(beyond):
            k = int(np.nanargmax(np.abs(np.where(beyond, v, np.nan))))
            y = edge + 0.03 * (high - low) * (1 if va == "bottom" else -1)
            ax.annotate(f"{v[k]:.0f} N at {t[k]:.3f} s (off scale)", xy=(t[k], y),
                        xytext=(6, 0), textcoords="offset points", ha="left", va=va,
                        fontsize=8, color=color)  # fmt: skip


def mark_largest(ax, t, values, unit: str, color: str) -> None:
    """Ring the largest |value| of the series, with its value and time."""
    v = np.asarray(values, dtype=float)
    if not np.isfinite(v).any():
        return
    k = int(np.nanargmax(np.abs(v)))
    lo, hi = ax.get_ylim()
    if not lo <= v[k] <= hi:
        return  # off scale: said by off_scale
    ax.plot(t[k], v[k], "o", mfc="none", mec=color, ms=9, mew=1.2,
            label=f"largest |error| {abs(v[k]):.3g} {unit} at {t[k]:.3f} s")  # fmt: skip
