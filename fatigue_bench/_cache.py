"""Where numba keeps the compiled hot loop, keyed by the package's own source.

numba's on-disk cache checks only the source file of the function it compiled,
not the files of the functions it inlined: after an edit (or an upgrade) of the
plant or the controller, the campaign kernel would load stale machine code. The
cache therefore lives in a folder named by a hash of the source files of the
sub-packages with compiled code, under the user's cache directory (never inside
site-packages, which may be read-only). A NUMBA_CACHE_DIR set by the user is left
alone.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # (subprocess is imported when a child is started: --help needs none)
    import subprocess

_PACKAGE = Path(__file__).resolve().parent
_aside: subprocess.Popen | None = None


#: the sub-packages that hold compiled (numba) code or what it calls
COMPILED = ("plant", "control", "references", "campaign", "sim", "link", "emulator")


def source_hash() -> str:
    h = hashlib.sha256()
    for path in sorted(p for d in COMPILED for p in (_PACKAGE / d).rglob("*.py")):
        h.update(str(path.relative_to(_PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def configure() -> None:
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    os.environ["NUMBA_CACHE_DIR"] = str(Path(base) / "fatigue-bench" / f"numba-{source_hash()}")


def is_warm() -> bool:
    """Whether the campaign's kernel has been compiled into the cache already (a first
    run compiles it, which takes a while)."""
    folder = Path(os.environ.get("NUMBA_CACHE_DIR", ""))
    return folder.is_dir() and any(folder.glob("campaign_*/kernel.run_cycle-*.nbi"))


def compile_aside() -> None:
    """On an empty compile cache, start compiling the plant's step (with the sensors and
    the record) in a child process (``python -m fatigue_bench.sim.precompile``), so
    that a first run compiles on two cores (the kernel waits for it:
    ``sim/kernel.py:join_aside``). Cheap to call early: it imports neither numba
    nor the plant. Not in a worker process (a sweep's workers compile side by side
    already), not on one core, not with numba's JIT disabled. A Ctrl-C leaves the child
    compiling (the run ends its cycle in progress, and needs the step for it); a child
    still compiling when this process exits is stopped."""
    global _aside
    if _aside is not None or os.environ.get("NUMBA_DISABLE_JIT", "0") != "0" or is_warm():
        return
    import atexit
    import multiprocessing
    import subprocess

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if (cores or 1) < 2 or multiprocessing.parent_process() is not None or not sys.executable:
        return
    try:  # a session of its own: a Ctrl-C at the terminal stops the run, not the compile
        _aside = subprocess.Popen(
            [sys.executable, "-m", "fatigue_bench.sim.precompile"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError:  # no child: the run compiles everything itself, as on one core
        return
    atexit.register(stop_child, _aside)


def take_aside() -> subprocess.Popen | None:
    """The child that :func:`compile_aside` started, if any, now the caller's to wait for."""
    global _aside
    child, _aside = _aside, None
    return child


def stop_child(child: subprocess.Popen) -> None:
    """Kill ``child`` if it still runs, and reap it."""
    if child.poll() is None:
        child.kill()
        child.wait()
