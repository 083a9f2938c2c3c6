"""The hot loop: one cycle of plant, sensors, controller, compiled together.

Per control period: the sensors read the plant, the shared controller step
computes the command, the signals are recorded, the plant advances one period
under the held command. The plant state ``x`` and the controller state ``st``
carry over from one cycle to the next (one continuous experiment).
"""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys

import numba
import numpy as np
from numba import njit

from .._cache import is_warm
from ..control.record import K, record_sample, record_truth
from ..control.step import controller_step
from ..plant.integrator import advance
from ..plant.sensors import N_MEAS, measure

#: how long the run waits for the plant's step compiled aside before compiling it itself (s)
ASIDE_TIMEOUT_S = 120.0
_aside: subprocess.Popen | None = None


@njit(cache=True)
def run_cycle(x, st, p, s, c, p_nom, refs, noise, dt, substeps, rec) -> None:
    """Run one cycle in place on ``x`` (plant) and ``st`` (controller), filling ``rec``.

    Parameters
    ----------
    x : ndarray, shape (6,), plant state, advanced in place
    st : ndarray, shape (STATE.size,), controller state, advanced in place
    p, s, c : plant, sensor and controller constants
    p_nom : the nominal plant parameters the controller's model uses
    refs : ndarray, shape (n, REF.size), references and scheduled gains
    noise : ndarray, shape (n, N_MEAS), standard normal draws of this cycle
    rec : ndarray, shape (n, REC.size), output
    """
    meas = np.zeros(N_MEAS)
    for k in range(refs.shape[0]):
        measure(x, p, s, noise[k], meas)
        u = controller_step(st, meas, refs[k], c, p_nom)
        row = rec[k]
        record_truth(row, x, p)
        record_sample(row, meas, u, st, c)
        # the largest contact force until the next sample (impacts ring at hundreds of Hz)
        row[K.contact_peak_in_period_n] = max(
            advance(x, u, p, dt, substeps), row[K.contact_force_n]
        )


def compile_aside() -> None:
    """On an empty compile cache, start compiling the plant's step in a child process
    (:mod:`fatigue_bench.plant.precompile`): the first cycle's compile then takes two
    cores. Not in a worker process (a sweep's workers compile side by side already), not
    on one core, not with numba's JIT disabled."""
    global _aside
    if _aside is not None or numba.config.DISABLE_JIT or is_warm():
        return
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if (cores or 1) < 2 or multiprocessing.parent_process() is not None:
        return
    _aside = subprocess.Popen(
        [sys.executable, "-m", "fatigue_bench.plant.precompile"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def join_aside(x, st, p, s, c, p_nom, refs, noise, dt, substeps, rec) -> None:
    """Before the kernel's first call (with its arguments), when the plant's step compiles
    aside: compile what else the kernel calls here meanwhile (the controller's step, the
    sensors, the record), then wait for the plant's step, which the kernel's own compile
    then loads from the cache. A child that fails or hangs costs only the time it would
    have saved: the kernel compiles whatever the cache lacks."""
    global _aside
    child, _aside = _aside, None
    if child is None:
        return
    t, meas = numba.typeof, np.zeros(N_MEAS)
    try:
        controller_step.compile((t(st), t(meas), t(refs[0]), t(c), t(p_nom)))
        measure.compile((t(x), t(p), t(s), t(noise[0]), t(meas)))
        record_truth.compile((t(rec[0]), t(x), t(p)))
        record_sample.compile((t(rec[0]), t(meas), numba.float64, t(st), t(c)))
        child.wait(timeout=ASIDE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pass
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
