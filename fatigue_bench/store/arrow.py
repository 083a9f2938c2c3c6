"""pyarrow, imported where a table or a trace is first written or read.

A run's start does not pay for it (about 0.2 s): its first cycle runs before the first
trace is written. pyarrow's long operations install a SIGINT/SIGTERM handler of their
own and raise ArrowCancelled when a signal arrives: a Ctrl-C during the final write
would then lose the run's summary. Stop signals belong to the runner, which finishes
the cycle in progress and writes everything before it stops, so pyarrow's handlers are
off from its import on.
"""

from __future__ import annotations

from functools import cache

import numpy as np


@cache
def arrow():
    """``(pyarrow, pyarrow.parquet)``, imported once, their signal handlers off."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    pa.enable_signal_handlers(False)
    return pa, pq


def table_of(columns: dict[str, np.ndarray]):
    """A pyarrow table of numpy columns (float or integer; NaN stays NaN), built on their
    buffers: ``pa.array`` would import pandas (0.4 s) to ask whether they are pandas'."""
    pa, _ = arrow()
    arrays = []
    for name, values in columns.items():
        v = np.asarray(values)
        if v.dtype.kind in "iub":
            v, kind = np.ascontiguousarray(v, dtype=np.int64), pa.int64()
        elif v.dtype.kind == "f":
            v, kind = np.ascontiguousarray(v, dtype=np.float64), pa.float64()
        else:
            raise TypeError(f"column {name!r} is {v.dtype}: a table holds numbers")
        arrays.append(pa.Array.from_buffers(kind, v.size, [None, pa.py_buffer(v)]))
    return pa.Table.from_arrays(arrays, names=list(columns))


def column_of(table, name: str) -> np.ndarray:
    """Column ``name`` of a pyarrow table as numpy, read from its buffers: ``to_numpy``
    imports pandas (0.4 s) for a question a column of numbers does not raise. A column
    with nulls (none of ours: NaN stays NaN) goes through ``to_numpy``."""
    col = table.column(name)
    kind = {"double": np.float64, "int64": np.int64}.get(str(col.type))
    if kind is None or col.null_count:
        return col.to_numpy()
    parts = [np.frombuffer(c.buffers()[1], dtype=kind, count=len(c), offset=c.offset * 8)
             for c in col.chunks]  # fmt: skip
    return np.concatenate(parts) if parts else np.zeros(0, kind)


def columns_of(path, names: list[str]) -> dict[str, np.ndarray]:
    """Columns ``names`` of a parquet file (:func:`column_of`)."""
    table = arrow()[1].ParquetFile(path).read(columns=names)
    return {name: column_of(table, name) for name in names}
