"""Figures drawn side by side: a report's figures are independent jobs, drawn by a pool
of forked processes on Linux (one per core the process may use), one after the other
elsewhere or when there is one core.

A job is a module-level figure function and its arguments (data, not paths to read:
the workers only draw), that writes one PNG and returns its path. The workers ignore
Ctrl-C and keep the default SIGTERM: the parent catches the interrupt and terminates
them, so an interrupted report leaves no process behind.
"""

from __future__ import annotations

import os
import signal
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

Job = tuple[Callable[..., Path], tuple]

#: fewer jobs than this are drawn in the process itself (a pool costs more than it saves)
MIN_PARALLEL_JOBS = 3


def workers() -> int:
    """How many processes draw: the cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return 1


def _worker_signals() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def draw(jobs: dict[str, Job]) -> dict[str, Path]:
    """Run every job; their paths by the jobs' keys (in the jobs' order)."""
    n = min(workers(), len(jobs))
    if n < 2 or len(jobs) < MIN_PARALLEL_JOBS or not sys.platform.startswith("linux"):
        return {key: func(*args) for key, (func, args) in jobs.items()}
    import multiprocessing

    from .plots import _plt

    _plt()  # matplotlib imported once, before the fork, not by every worker
    for stream in (sys.stdout, sys.stderr):  # or each worker says again what waits in them
        stream.flush()
    with warnings.catch_warnings():
        # Python 3.12+ warns about fork in a process with threads (numpy's, arrow's); the
        # workers only draw with matplotlib and never touch those pools
        warnings.filterwarnings("ignore", message=".*fork.*", category=DeprecationWarning)
        with multiprocessing.get_context("fork").Pool(n, initializer=_worker_signals) as pool:
            pending = {key: pool.apply_async(func, args) for key, (func, args) in jobs.items()}
            return {key: result.get() for key, result in pending.items()}
