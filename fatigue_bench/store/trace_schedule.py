"""Which cycles keep full traces: first, last, 1-2-5 per decade, listed ones (and the worst)."""

from __future__ import annotations


def log_cycles(total: int) -> set[int]:
    """1, 2, 5, 10, 20, 50, ... up to ``total``."""
    out, decade = set(), 1
    while decade <= total:
        out.update(m * decade for m in (1, 2, 5) if m * decade <= total)
        decade *= 10
    return out


def traced_cycles(total: int, schedule: str, extra: list[int], every: int = 0) -> set[int]:
    chosen = set(extra)
    if every:
        chosen |= set(range(every, total + 1, every))
    if schedule == "log":
        chosen |= log_cycles(total) | {1, total}
    return {c for c in chosen if 1 <= c <= total}
