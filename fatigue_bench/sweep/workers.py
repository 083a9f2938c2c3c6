"""The life of a sweep's local worker process: stopped by a signal, never orphaned.

A worker forked by the sweep's pool runs variants one after the other. SIGINT or
SIGTERM (from a terminal's Ctrl-C, or passed on by the sweep's process) sets a flag:
the variant in progress ends after its current cycle, with every completed cycle
kept and its run folder resumable, and the variants the worker is given afterwards
do not start. On Linux the kernel sends SIGTERM to a worker whose sweep process has
died (kill -9 included); the worker then leaves at once when idle, or as soon as its
variant has stopped, instead of waiting for work that will never come.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>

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
    """The pool's initializer, run in each worker process as it starts."""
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
