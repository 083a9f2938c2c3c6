"""A run's per-cycle table as a CSV for a lab's tools: names, then units, then the data.

The second row holds each column's unit (``mm``, ``N``, ``-`` for a ratio or a count),
the layout that lab software (Origin, DIAdem, LabVIEW's measurement files) reads as a
units row; pandas reads it back with ``pd.read_csv(path, skiprows=[1])``.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from ..spec.statistics import STATISTICS
from ..store.files import write_atomic
from .run_data import load_run


def unit_row(columns: list[str]) -> list[str]:
    """Each column's unit, as the statistics' catalogue states it."""
    return [STATISTICS[c].unit if c in STATISTICS else "" for c in columns]


def export_csv(run_dir: Path, path: Path) -> tuple[Path, int]:
    """Write the run's cycles (those completed so far, for a run not ended) to ``path``;
    the path and how many cycles it holds."""
    table = load_run(run_dir).table
    columns = list(table.columns)
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    writer.writerow(unit_row(columns))
    table.to_csv(text, header=False, index=False, float_format="%.9g", lineterminator="\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, text.getvalue().encode())
    return path, len(table)
