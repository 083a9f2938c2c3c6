"""The CSV mirror of the per-cycle table: for people and scripts, repaired from the journal.

``cycles.csv`` is appended and flushed cycle by cycle, after the journal's record. It is
never read back into the table (the journal and the parts are): on a resume it is made
to hold exactly the journal's rows again, by cutting a line a crash left half-written,
adding the rows the journal holds and it lacks, or, when it does not match at all,
rewriting it from the parts and the journal.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from ..spec.statistics import STATISTICS
from .files import atomic_writer, open_append, truncate

COLUMNS = list(STATISTICS)
#: how much of the file's end a repair reads
WINDOW = 1 << 16


def row_text(row: np.ndarray) -> str:
    """One row as the CSV holds it: exact (repr) floats, the cycle as an integer."""
    return ",".join(
        repr(int(v)) if c == "cycle" else repr(float(v)) for c, v in zip(COLUMNS, row, strict=True)
    )


def rewrite(path: Path, rows: Iterable[np.ndarray]) -> None:
    with atomic_writer(path) as f:
        f.write((",".join(COLUMNS) + "\n").encode())
        for row in rows:
            f.write((row_text(row) + "\n").encode())


def _last_complete_line(path: Path) -> tuple[int, bytes, bool]:
    """The byte length that keeps only complete lines, the last of them, and whether a
    line cut short had to be left out."""
    with open(path, "rb") as f:
        size = f.seek(0, os.SEEK_END)
        start = max(0, size - WINDOW)
        f.seek(start)
        window = f.read()
    keep, cut = size, False
    if window and not window.endswith(b"\n"):
        nl = window.rfind(b"\n")
        keep, cut = (start + nl + 1 if nl >= 0 else 0), True
    lines = window[: keep - start].splitlines() if keep > start else []
    return keep, (lines[-1] if lines else b""), cut


def repair(path: Path, last_cycle: int, tail: list[np.ndarray], all_rows: Iterator) -> list[str]:
    """Make ``path`` hold exactly rows 1..``last_cycle``; ``tail`` are the journal's last
    rows (up to ``last_cycle``), ``all_rows`` every row (for a rewrite). What was
    repaired, in words."""
    if not path.exists():
        rewrite(path, all_rows)
        return ["cycles.csv was missing: rewritten from the journal"]
    keep, last_line, cut = _last_complete_line(path)
    notes = ["cycles.csv: a line cut short by a crash was removed"] if cut else []
    try:
        csv_cycle = 0 if last_line.startswith(b"cycle") else int(last_line.split(b",")[0])
    except ValueError:
        csv_cycle = -1
    behind = last_cycle - csv_cycle
    if csv_cycle < 0 or behind < 0 or behind > len(tail):
        rewrite(path, all_rows)
        return [*notes, "cycles.csv did not match the journal: rewritten from it"]
    if keep != path.stat().st_size:  # (a whole file is not touched)
        truncate(path, keep)
    if behind:
        with open_append(path, binary=False) as f:
            f.writelines(row_text(r) + "\n" for r in tail[len(tail) - behind :])
        notes.append(f"cycles.csv: {behind} row(s) that the journal holds were added")
    return notes
