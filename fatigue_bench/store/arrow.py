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


@cache
def arrow():
    """``(pyarrow, pyarrow.parquet)``, imported once, their signal handlers off."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    pa.enable_signal_handlers(False)
    return pa, pq
