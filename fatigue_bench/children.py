"""Child processes and stop signals, in one place: the compile aside, the figures' pool
and a sweep's workers.

* :func:`start_aside` starts a helper in a session of its own (a Ctrl-C at the terminal
  stops the run, not the helper) and stops it when this process exits.
* :func:`forked_pool` is the figures' pool: forked workers that ignore Ctrl-C (the parent
  catches it and terminates them) and keep the default SIGTERM.
* A sweep's worker (:func:`start_worker`, :func:`variant_running`): SIGINT or SIGTERM sets
  a flag, the variant in progress ends after its current cycle with every completed
  cycle kept, and the variants it is given afterwards do not start. On Linux the kernel
  sends SIGTERM to a worker whose sweep process has died (kill -9 included); the worker
  then leaves at once when idle, or as soon as its variant has stopped.
  :func:`forwarding_stops` is the sweep's side: a stop signal is passed on to its
  workers.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # (subprocess is imported when a child is started: --help needs none)
    import subprocess

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def in_worker() -> bool:
    """Whether this process is a pool's worker (a sweep's, or the figures')."""
    import multiprocessing

    return multiprocessing.parent_process() is not None


# --- a helper aside ---------------------------------------------------------------------
def start_aside(argv: list[str]) -> subprocess.Popen | None:
    """``argv`` started in a session of its own, silent; None when it cannot start. A
    child still running when this process exits is stopped."""
    import atexit
    import subprocess

    try:
        child = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError:
        return None
    atexit.register(stop, child)
    return child


def stop(child: subprocess.Popen) -> None:
    """Kill ``child`` if it still runs, and reap it."""
    if child.poll() is None:
        child.kill()
        child.wait()


# --- the figures' pool ------------------------------------------------------------------
def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def forked_pool(n: int):
    """A pool of ``n`` forked workers that ignore Ctrl-C (Linux only)."""
    import multiprocessing
    import warnings

    for stream in (sys.stdout, sys.stderr):  # or each worker says again what waits in them
        stream.flush()
    with warnings.catch_warnings():
        # Python 3.12+ warns about fork in a process with threads (numpy's, arrow's); the
        # workers only draw with matplotlib and never touch those pools
        warnings.filterwarnings("ignore", message=".*fork.*", category=DeprecationWarning)
        with multiprocessing.get_context("fork").Pool(n, initializer=_ignore_interrupts) as pool:
            yield pool


# --- a sweep's workers ------------------------------------------------------------------
_STOP = {"flag": False}
_WORKER = {"parent": None, "busy": False}


def stop_requested() -> bool:
    return _STOP["flag"]


def request_stop() -> None:
    _STOP["flag"] = True


def clear_stop() -> None:
    _STOP["flag"] = False


def _orphaned() -> bool:
    return _WORKER["parent"] is not None and os.getppid() != _WORKER["parent"]


def _on_stop_signal(signum, frame) -> None:
    _STOP["flag"] = True
    if not _WORKER["busy"] and _orphaned():
        os._exit(0)  # idle, and nobody left to give it work or take its result


def start_worker() -> None:
    """A sweep pool's initializer, run in each worker process as it starts."""
    import ctypes

    _WORKER["parent"] = os.getppid()
    for s in STOP_SIGNALS:
        signal.signal(s, _on_stop_signal)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if _orphaned():  # the sweep died before the request above took
            os._exit(0)


@contextlib.contextmanager
def variant_running():
    """Around one variant in a worker; leaves the process afterwards if it is orphaned."""
    _WORKER["busy"] = True
    try:
        yield
    finally:
        _WORKER["busy"] = False
        if _orphaned() and threading.current_thread() is threading.main_thread():
            os._exit(0)


@contextlib.contextmanager
def forwarding_stops():
    """While a sweep's pool runs: SIGINT or SIGTERM sets the stop flag and is passed on to
    every worker as SIGTERM (each ends its variant after the cycle in progress)."""
    import multiprocessing

    def forward(signum, frame):
        request_stop()
        for child in multiprocessing.active_children():
            if child.pid is not None:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(child.pid, signal.SIGTERM)

    old = {s: signal.signal(s, forward) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        clear_stop()
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def sigterm_as_interrupt():
    """SIGTERM raises KeyboardInterrupt meanwhile (a Ctrl-C's way out, for a cluster)."""

    def to_interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, to_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
