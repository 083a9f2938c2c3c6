"""Real-time scheduling and memory locking, where the operating system permits them.

A real-time loop on a general-purpose system wins most from two things: a fixed
priority above every ordinary process (``SCHED_FIFO``: a CPU-bound job beside it no
longer delays its wake-ups) and memory that is never paged out (``mlockall``). Both
need a privilege (root, ``CAP_SYS_NICE`` / ``CAP_IPC_LOCK``, or the ``rtprio`` and
``memlock`` limits of ``/etc/security/limits.conf``). Without it the loop runs at normal
priority, and says so: what was granted goes into the run's manifest.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

MCL_CURRENT, MCL_FUTURE = 1, 2
#: the device (the clock) above the host's loop, both above everything ordinary
DEVICE_PRIORITY, HOST_PRIORITY = 60, 50
HOW_TO = (
    "run as a user allowed real-time priority (e.g. 'rtprio 60' and 'memlock unlimited' "
    "in /etc/security/limits.conf, or CAP_SYS_NICE and CAP_IPC_LOCK)"
)


#: set to 1, no process of ours asks for real-time priority or locked memory (the C
#: device too): for tests and experiments beside a measurement that must have the machine's
#: real-time slots to itself
NO_REALTIME_ENV = "FATIGUE_BENCH_NO_REALTIME"


def _declined() -> bool:
    return os.environ.get(NO_REALTIME_ENV, "") not in ("", "0")


def realtime_thread(priority: int) -> str:
    """Give the calling thread ``SCHED_FIFO`` at ``priority``; what was granted, in words."""
    if _declined():
        return f"normal priority (not asked: {NO_REALTIME_ENV} is set)"
    if not hasattr(os, "sched_setscheduler"):
        return "normal priority (this system has no SCHED_FIFO)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        return f"normal priority (SCHED_FIFO refused: {exc.strerror or exc}; {HOW_TO})"
    return f"SCHED_FIFO priority {priority}"


def lock_memory() -> str:
    """Lock the process's memory, now and to come; what was granted, in words."""
    if _declined():
        return f"memory not locked (not asked: {NO_REALTIME_ENV} is set)"
    name = ctypes.util.find_library("c")
    if name is None:
        return "memory not locked (no C library found)"
    libc = ctypes.CDLL(name, use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        err = ctypes.get_errno()
        return f"memory not locked (mlockall refused: {os.strerror(err)}; {HOW_TO})"
    return "memory locked"
