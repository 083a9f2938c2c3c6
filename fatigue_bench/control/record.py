"""The signals recorded every control period, declared once, and the one place that fills them.

A cycle's record is an array of shape ``(n, REC.size)``. Every backend fills the sensed
and controller columns with :func:`record_sample`; a simulated bench also knows the
truth and fills the ``truth`` columns with :func:`record_truth` (a real bench leaves
them NaN: it only knows what its sensors say).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..plant.model import contact_force
from ..plant.params import X_PN, X_PP, X_V, X_XV, X_Y
from ..plant.sensors import M_F, M_PN, M_PP, M_Y
from ..spec.layout import Field, Layout
from .layout import S
from .step import force_eq7

REC = Layout(
    "recorded_signals",
    1,
    [
        Field("y_m", "carriage position (m)", kind="truth"),
        Field("v_m_s", "carriage velocity (m/s)", kind="truth"),
        Field("p_p_pa", "chamber P pressure (Pa)", kind="truth"),
        Field("p_n_pa", "chamber N pressure (Pa)", kind="truth"),
        Field("contact_force_n", "force between carriage and structure (N)", kind="truth"),
        Field("y_meas_m", "encoder position (m)", kind="sensed"),
        Field("p_p_meas_pa", "chamber P pressure (Pa)", kind="sensed"),
        Field("p_n_meas_pa", "chamber N pressure (Pa)", kind="sensed"),
        Field("load_meas_n", "load cell (N; NaN without one)", kind="sensed"),
        Field("u_v", "the command sent to the valves (V)", kind="controller"),
        Field("mode", "the acting law (0 position, 1 force)", kind="controller"),
        Field("force_est_n", "Eq. 7 force from the sensed pressures (N)", kind="controller"),
        Field("v_est_m_s", "velocity estimate (m/s)", kind="controller"),
        Field("unknown_force_est_n", "unknown-force estimate (N)", kind="controller"),
        Field("spool_v", "valve spool opening (V)", kind="truth"),
        Field("u_law_v", "the acting law's command (V)", kind="controller"),
        Field("u_offset_v", "bumpless-transfer offset (V)", kind="controller"),
        Field(
            "contact_peak_in_period_n",
            "largest contact force until the next sample (N; impacts ring fast)",
            kind="truth",
        ),
        Field("u_feedback_v", "feedback part of the acting law's command (V)", kind="controller"),
        Field("f_ref_n", "the force reference it tracked (N)", kind="controller"),
        Field("load_k", "samples since the load phase began at the sensed contact (-1: none)",
              kind="controller"),
    ],
)
K = REC.index
REC_NAMES = REC.names()
#: the columns only a simulation knows
TRUTH = tuple(f.name for f in REC.fields if f.kind == "truth")


@njit(cache=True, forceinline=True)
def record_sample(row, meas, u: float, st, c) -> None:
    """The sensed signals and what the controller made of them, into one record row."""
    row[K.y_meas_m] = meas[M_Y]
    row[K.p_p_meas_pa] = meas[M_PP]
    row[K.p_n_meas_pa] = meas[M_PN]
    row[K.load_meas_n] = meas[M_F]
    row[K.u_v] = u
    row[K.mode] = st[S.mode]
    row[K.force_est_n] = force_eq7(meas[M_PP], meas[M_PN], c)
    row[K.v_est_m_s] = st[S.v_hat]
    row[K.unknown_force_est_n] = st[S.d_hat]
    row[K.u_law_v] = st[S.u_law]
    row[K.u_offset_v] = st[S.u_offset]
    row[K.u_feedback_v] = st[S.u_feedback]
    row[K.f_ref_n] = st[S.f_ref]
    row[K.load_k] = st[S.load_k]


@njit(cache=True, forceinline=True)
def record_truth(row, x, p) -> None:
    """The simulated plant's true state at the sample, into one record row (the contact
    peak until the next sample is set once the plant has advanced)."""
    row[K.y_m] = x[X_Y]
    row[K.v_m_s] = x[X_V]
    row[K.p_p_pa] = x[X_PP]
    row[K.p_n_pa] = x[X_PN]
    row[K.contact_force_n] = contact_force(x[X_Y], x[X_V], p)
    row[K.spool_v] = x[X_XV]


def clear_truth(rec: np.ndarray) -> None:
    """A real bench's record: no true signal is known."""
    for name in TRUTH:
        rec[:, REC.offset(name)] = np.nan


def live_columns(t: np.ndarray, record: np.ndarray, every: int = 10) -> dict:
    """What ``watch`` draws of the last cycle: the sensed position and load, and the load
    asked (the force reference as the controller ran it), every ``every``-th sample."""
    names = ("y_meas_m", "load_meas_n", "f_ref_n")
    return {"t_s": t[::every], **{k: record[::every, REC_NAMES.index(k)] for k in names}}
