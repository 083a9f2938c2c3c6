"""The plant's step compiled aside, on another core, while a first run starts.

:func:`compile_aside` starts ``python -m fatigue_bench.sim.precompile`` on an empty
compile cache; the kernel's first call waits for it (``kernel.join_aside``). Cheap to
call early: it imports neither numba nor the plant. Not in a worker process (a sweep's
workers compile side by side already), not on one core, not with numba's JIT disabled.
A Ctrl-C leaves the child compiling (the run ends its cycle in progress, and needs the
step for it); a child still compiling when this process exits is stopped.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

from .. import children
from .._cache import is_warm

if TYPE_CHECKING:
    import subprocess

_ASIDE: dict[str, subprocess.Popen | None] = {"child": None}
PRECOMPILE = "fatigue_bench.sim.precompile"


def compile_aside() -> None:
    if _ASIDE["child"] is not None or os.environ.get("NUMBA_DISABLE_JIT", "0") != "0":
        return
    if is_warm() or children.cores() < 2 or children.in_worker() or not sys.executable:
        return
    _ASIDE["child"] = children.start_aside([sys.executable, "-m", PRECOMPILE])


def take_aside() -> subprocess.Popen | None:
    """The child that :func:`compile_aside` started, if any, now the caller's to wait for."""
    child, _ASIDE["child"] = _ASIDE["child"], None
    return child
