"""The hot loop: one cycle of plant, sensors, controller, compiled together.

Per control period: the sensors read the plant, the shared controller step
computes the command, the signals are recorded, the plant advances one period
under the held command. The plant state ``x`` and the controller state ``st``
carry over from one cycle to the next (one continuous experiment).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..control.step import (
    S_DH,
    S_MODE,
    S_OFF,
    S_UFB,
    S_ULAW,
    S_VH,
    controller_step,
    force_eq7,
)
from ..plant.integrator import advance
from ..plant.model import contact_force
from ..plant.params import N_STATE, X_PN, X_PP, X_V, X_XV, X_Y
from ..plant.sensors import M_F, M_PN, M_PP, M_Y, N_MEAS, measure

# recorded signals, one row a control period
(
    REC_Y,
    REC_V,
    REC_PP,
    REC_PN,
    REC_FC,
    REC_YM,
    REC_PPM,
    REC_PNM,
    REC_LOAD,
    REC_U,
    REC_MODE,
    REC_FEST,
    REC_VH,
    REC_DH,
    REC_SPOOL,
    REC_ULAW,
    REC_UOFF,
    REC_FCPK,
    REC_UFB,
) = range(19)
REC_NAMES = [
    "y_m",
    "v_m_s",
    "p_p_pa",
    "p_n_pa",
    "contact_force_n",
    "y_meas_m",
    "p_p_meas_pa",
    "p_n_meas_pa",
    "load_meas_n",
    "u_v",
    "mode",
    "force_est_n",
    "v_est_m_s",
    "unknown_force_est_n",
    "spool_v",
    "u_law_v",
    "u_offset_v",
    "contact_peak_in_period_n",
    "u_feedback_v",
]
N_REC = len(REC_NAMES)


def workspace() -> np.ndarray:
    return np.zeros((7, N_STATE))


@njit(cache=True)
def run_cycle(x, st, p, s, c, pn, refs, noise, dt, substeps, w, rec) -> None:
    """Run one cycle in place on ``x`` (plant) and ``st`` (controller), filling ``rec``.

    Parameters
    ----------
    x : ndarray, shape (6,), plant state, advanced in place
    st : ndarray, shape (N_S,), controller state, advanced in place
    p, s, c : plant, sensor and controller constants
    pn : the nominal plant parameters the controller's model uses
    refs : ndarray, shape (n, N_REF), references and scheduled gains
    noise : ndarray, shape (n, N_MEAS), standard normal draws of this cycle
    w : ndarray, integrator scratch
    rec : ndarray, shape (n, N_REC), output
    """
    meas = np.zeros(N_MEAS)
    for k in range(refs.shape[0]):
        measure(x, p, s, noise[k], meas)
        u = controller_step(st, meas, refs[k], c, pn)
        rec[k, REC_Y] = x[X_Y]
        rec[k, REC_V] = x[X_V]
        rec[k, REC_PP] = x[X_PP]
        rec[k, REC_PN] = x[X_PN]
        rec[k, REC_FC] = contact_force(x[X_Y], x[X_V], p)
        rec[k, REC_YM] = meas[M_Y]
        rec[k, REC_PPM] = meas[M_PP]
        rec[k, REC_PNM] = meas[M_PN]
        rec[k, REC_LOAD] = meas[M_F]
        rec[k, REC_U] = u
        rec[k, REC_MODE] = st[S_MODE]
        rec[k, REC_FEST] = force_eq7(meas[M_PP], meas[M_PN], c)
        rec[k, REC_VH] = st[S_VH]
        rec[k, REC_DH] = st[S_DH]
        rec[k, REC_SPOOL] = x[X_XV]
        rec[k, REC_ULAW] = st[S_ULAW]
        rec[k, REC_UOFF] = st[S_OFF]
        rec[k, REC_UFB] = st[S_UFB]
        # the largest contact force until the next sample (impacts ring at hundreds of Hz)
        rec[k, REC_FCPK] = max(advance(x, u, p, dt, substeps, w), rec[k, REC_FC])
