"""The hot loop: one cycle of plant, sensors, controller, compiled together.

Per control period: the sensors read the plant, the shared controller step
computes the command, the signals are recorded, the plant advances one period
under the held command. The plant state ``x`` and the controller state ``st``
carry over from one cycle to the next (one continuous experiment).
"""

from __future__ import annotations

import subprocess

import numba
import numpy as np
from numba import njit

from .. import children
from ..control.record import K, record_sample, record_truth
from ..control.step import controller_step
from ..plant.integrator import advance
from ..plant.sensors import N_MEAS, measure
from .aside import take_aside

#: how long the run waits for the plant's step compiled aside before compiling it itself (s)
ASIDE_TIMEOUT_S = 120.0


@njit(cache=True, nogil=True)
def run_cycle(x, st, p, s, c, p_nom, refs, rng, dt, substeps, rec) -> None:
    """Run one cycle in place on ``x`` (plant) and ``st`` (controller), filling ``rec``
    (without the GIL: a thread of the process may import meanwhile, ``run_flow.preload_report``).

    Parameters
    ----------
    x : ndarray, shape (6,), plant state, advanced in place
    st : ndarray, shape (STATE.size,), controller state, advanced in place
    p, s, c : plant, sensor and controller constants
    p_nom : the nominal plant parameters the controller's model uses
    refs : ndarray, shape (n, REF.size), references and scheduled gains
    rng : the cycle's noise generator (``sensors.noise_generator``), ``N_MEAS`` standard
        normal draws a sample, drawn here
    rec : ndarray, shape (n, REC.size), output
    """
    meas, noise = np.zeros(N_MEAS), np.empty(N_MEAS)
    for k in range(refs.shape[0]):
        for j in range(N_MEAS):
            noise[j] = rng.standard_normal()
        measure(x, p, s, noise, meas)
        u = controller_step(st, meas, refs[k], c, p_nom)
        row = rec[k]
        record_truth(row, x, p)
        record_sample(row, meas, u, st, c)
        # the largest contact force until the next sample (impacts ring at hundreds of Hz)
        row[K.contact_peak_in_period_n] = max(
            advance(x, u, p, dt, substeps), row[K.contact_force_n]
        )


def join_aside(st, c, p_nom, refs) -> None:
    """Before the kernel's first call, when the plant's step compiles aside
    (``aside.compile_aside``, ``precompile.py``): compile the controller's step for the
    controller's arrays here meanwhile, then wait for the child, whose functions the
    kernel's own compile then loads from the cache. A child that fails or hangs costs
    only the time it would have saved: the kernel compiles what the cache lacks."""
    child = take_aside()
    if child is None:
        return
    t = numba.typeof
    try:
        controller_step.compile((t(st), t(np.zeros(N_MEAS)), t(refs[0]), t(c), t(p_nom)))
        child.wait(timeout=ASIDE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pass
    finally:
        children.stop(child)
