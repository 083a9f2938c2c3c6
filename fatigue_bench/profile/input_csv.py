"""Read a user's voltage sequence (CSV ``t_s,u_v``) with errors that name the line."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .errors import InputError, Problem
from .yaml_source import read_text

#: the largest voltage sequence read (about three million samples)
MAX_CSV_BYTES = 64 * 1024 * 1024


def read_voltage_csv(path: Path, u_max_v: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """``(t_s, u_v)`` arrays; times start at or after 0 and strictly increase, and
    ``|u_v| <= u_max_v`` (the valve's saturation: a bench's amplifier clips beyond it)."""
    label = str(path)
    text = read_text(path, label, MAX_CSV_BYTES)
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise InputError.single(label, "is empty; expected a header t_s,u_v and one row a sample")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in ("t_s", "u_v") if c not in header]
    if missing:
        raise InputError.single(
            label,
            f"missing column(s) {', '.join(missing)} in the header "
            f"{header}; valid: a header with t_s and u_v",
            line=1,
            column=1,
        )
    it, iu = header.index("t_s"), header.index("u_v")
    t, u, problems = [], [], []
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            tv, uv = float(row[it]), float(row[iu])
            if not (math.isfinite(tv) and math.isfinite(uv)):
                raise ValueError
        except (ValueError, IndexError):
            problems.append(
                Problem(label, f"row {row} is not two finite numbers t_s,u_v", "", n, 1)
            )
            continue
        if t and tv <= t[-1]:
            problems.append(
                Problem(label, f"t_s = {tv} does not increase (previous {t[-1]})", "t_s", n, 1)
            )
        if abs(uv) > u_max_v:
            problems.append(
                Problem(
                    label,
                    f"u_v = {uv} V is beyond the valve's saturation; valid: "
                    f"-{u_max_v:g} <= u_v <= {u_max_v:g} V (bench.valve.u_max_v)",
                    "u_v",
                    n,
                    1,
                )
            )
        t.append(tv)
        u.append(uv)
        if len(problems) >= 10:
            break
    if problems:
        raise InputError(problems)
    if not t:
        raise InputError.single(label, "has a header but no samples", line=1, column=1)
    if t[0] < 0:
        raise InputError.single(label, f"t_s starts at {t[0]} s; valid: times >= 0", "t_s", 2, 1)
    return np.array(t), np.array(u)
