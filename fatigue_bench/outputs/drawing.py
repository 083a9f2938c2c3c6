"""Figures drawn side by side: a report's figures are independent jobs, drawn by a pool
of forked processes on Linux (one per core the process may use), one after the other
elsewhere or when there is one core.

A job is a module-level figure function and its arguments (data, not paths to read:
the workers only draw), that writes one PNG and returns its path. The workers ignore
Ctrl-C and keep the default SIGTERM: the parent catches the interrupt and terminates
them, so an interrupted report leaves no process behind.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

from .. import children

Job = tuple[Callable[..., Path], tuple]

#: fewer jobs than this are drawn in the process itself (a pool costs more than it saves)
MIN_PARALLEL_JOBS = 3


def workers() -> int:
    """How many processes draw: the cores this process may run on."""
    return children.cores()


#: told after each figure: (figures drawn, figures in all)
Progress = Callable[[int, int], None]


def draw(jobs: dict[str, Job], progress: Progress | None = None) -> dict[str, Path]:
    """Run every job; their paths by the jobs' keys (in the jobs' order). ``progress``
    hears of each figure as it is drawn."""
    told = progress or (lambda done, total: None)
    total, out = len(jobs), {}
    n = min(workers(), total)
    if n < 2 or total < MIN_PARALLEL_JOBS or not sys.platform.startswith("linux"):
        for key, (func, args) in jobs.items():
            out[key] = func(*args)
            told(len(out), total)
        return out
    from .plots import _plt

    _plt()  # matplotlib imported once, before the fork, not by every worker
    with children.forked_pool(n) as pool:
        pending = {key: pool.apply_async(func, args) for key, (func, args) in jobs.items()}
        for key, result in pending.items():  # in order: a slow one holds back the count
            out[key] = result.get()
            told(len(out), total)
    return out
