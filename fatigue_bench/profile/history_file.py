"""A variable-amplitude load history from a file: turning points, or a time series reduced
to its turning points, read with errors that name the file and line.

A profile names the file (``references.force.waveform.history.file``, relative to the
profile that states it); the loader reads it once and writes its turning points into the
profile (``points_n``, with the file's SHA-256), so that a run folder, a sweep's variant
or a resume holds the very history that ran, whatever becomes of the file.

The history is a loop (a lab repeats a history until failure): its turning points
alternate, start at a valley and are even in number, so that every approach's share of
them runs valley, peak, ..., peak (``history_loop``).
"""

from __future__ import annotations

import csv
import hashlib
import math
from pathlib import Path

import numpy as np

from .errors import InputError, Problem
from .yaml_source import Key, Marks, read_text

#: the largest history file read (about a million rows)
MAX_HISTORY_BYTES = 32 * 1024 * 1024
#: the most turning points a history holds
MAX_POINTS = 1_000_000


def history_loop(points: np.ndarray) -> np.ndarray:
    """``points`` as a loop of alternating turning points that starts at a valley and is
    even in number: repeats merged, points that do not reverse dropped (the wrap from the
    last point to the first included), rotated to the first valley."""
    p = np.asarray(points, dtype=float)
    p = p[np.r_[True, np.diff(p) != 0.0]] if p.size else p
    if p.size > 1 and p[0] == p[-1]:
        p = p[:-1]
    changed = True
    while changed and p.size >= 3:  # drop what does not reverse, around the loop
        before, after = np.roll(p, 1), np.roll(p, -1)
        keep = (p - before) * (after - p) < 0.0
        changed = not keep.all()
        p = p[keep]
    if p.size < 2:
        return np.zeros(0)
    first_valley = 0 if p[0] < p[1] else 1
    return np.roll(p, -first_valley)


def _rows(text: str, label: str, columns: tuple[str, ...]) -> list[tuple[int, list[str]]]:
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise InputError.single(label, f"is empty; expected a header {','.join(columns)} and "
                                       "one row a point")  # fmt: skip
    header = [h.strip() for h in rows[0]]
    missing = [c for c in columns if c not in header]
    if missing:
        raise InputError.single(label, f"missing column(s) {', '.join(missing)} in the header "
                                f"{header}; valid: a header with {', '.join(columns)}",
                                line=1, column=1)  # fmt: skip
    at = [header.index(c) for c in columns]
    return [(n, [row[i] if i < len(row) else "" for i in at])
            for n, row in enumerate(rows[1:], start=2)
            if row and any(c.strip() for c in row)]  # fmt: skip


def read_history(path: Path, label: str, kind: str, classes: int) -> np.ndarray:
    """The turning points (N above the baseline) of the history file ``path``: a column
    ``load_n`` of turning points, or columns ``t_s,load_n`` of a time series (reduced to
    its reversals in ``classes`` load classes by fatpack, which keeps the load cell's
    noise and a sampled sine's flat tops from counting as reversals)."""
    columns = ("load_n",) if kind == "turning-points" else ("t_s", "load_n")
    rows = _rows(read_text(path, label, MAX_HISTORY_BYTES), label, columns)
    values, problems = [], []
    for n, cells in rows:
        try:
            v = [float(c) for c in cells]
            if not all(math.isfinite(x) for x in v):
                raise ValueError
        except ValueError:
            problems.append(Problem(label, f"row {cells} is not {len(columns)} finite "
                                    f"number(s) {','.join(columns)}", "", n, 1))  # fmt: skip
        else:
            if kind == "time-series" and values and v[0] <= values[-1][0]:
                problems.append(Problem(label, f"t_s = {v[0]} does not increase (previous "
                                        f"{values[-1][0]})", "t_s", n, 1))  # fmt: skip
            if v[-1] < 0.0:
                problems.append(Problem(label, f"load_n = {v[-1]} N is below 0 N; valid: loads "
                                        "from 0 N (the bench pushes: below it the carriage "
                                        "leaves the structure)", "load_n", n, 1))  # fmt: skip
            values.append(v)
        if len(problems) >= 10:
            break
    if problems:
        raise InputError(problems)
    if len(values) > MAX_POINTS:
        raise InputError.single(label, f"holds {len(values)} rows; valid: at most {MAX_POINTS}")
    load = np.array([v[-1] for v in values])
    if kind == "time-series" and load.size >= 2 and np.ptp(load) > 0:
        import fatpack

        load = np.asarray(fatpack.find_reversals(load, k=classes)[0], dtype=float)
    loop = history_loop(load)
    if loop.size < 2:
        raise InputError.single(label, f"has no load reversal in its {len(values)} row(s): a "
                                "history needs at least one peak and one valley", line=1,
                                column=1)  # fmt: skip
    return loop


def _at(data: dict, key: Key):
    for k in key:
        if not isinstance(data, dict) or k not in data:
            return None
        data = data[k]
    return data


HISTORY_KEY: Key = ("references", "force", "waveform", "history")


def inline_history(data: dict, marks: Marks, path: Path, label: str) -> None:
    """Read the history file a profile's own ``waveform.history.file`` names (relative to
    the profile ``path``) into its ``points_n`` and ``sha256``; a history that states its
    points already (a run folder's resolved profile) is left as it is."""
    h = _at(data, HISTORY_KEY)
    if not isinstance(h, dict) or not isinstance(h.get("file"), str) or "points_n" in h:
        return
    file = Path(h["file"]).expanduser()
    file = file if file.is_absolute() else path.resolve().parent / file
    _, line, col = marks.get((*HISTORY_KEY, "file"), (label, 0, 0))
    if not file.is_file():
        raise InputError.single(label, f"the history file {file} does not exist; valid: a CSV "
                                "path, relative to the profile that names it (to the current "
                                "directory in --set)", "references.force.waveform."
                                "history.file", line, col)  # fmt: skip
    kind = h.get("kind", "turning-points")
    classes = int(h.get("classes", 200)) if str(h.get("classes", 200)).isdigit() else 200
    if kind not in ("turning-points", "time-series"):
        return  # the schema refuses it, at its line
    h["points_n"] = read_history(file, str(file), kind, classes).tolist()
    h["sha256"] = hashlib.sha256(file.read_bytes()).hexdigest()
