"""What the fit reads of a recorded experiment: the sensed signals through one zero-phase
low-pass filter, then differentiated, so that both sides of every equation carry the same
filter (an acceleration is balanced by forces filtered alike; a Savitzky-Golay derivative
would not be the derivative of its own smoothed signal, and the air springs' resonance
would leave a bias in the mass).

Only sensed signals are read (the encoder, the two pressures, the load cell, the command
sent), as on a real bench.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from ..control.record import K
from ..plant.params import BenchParams

#: the filter: Butterworth, this order and corner, forwards and backwards (zero phase)
ORDER = 4
CORNER_HZ = 20.0
#: what a segment's edges lose to the filter's start-up (s)
EDGE_S = 0.05


@dataclass(frozen=True)
class Signals:
    dt: float
    y: np.ndarray  # position (m), smoothed
    v: np.ndarray  # velocity (m/s)
    a: np.ndarray  # acceleration (m/s^2)
    pp: np.ndarray  # chamber P pressure (Pa), smoothed
    pn: np.ndarray
    dpp: np.ndarray  # its rate (Pa/s)
    dpn: np.ndarray
    load: np.ndarray  # load cell (N), smoothed; NaN without one
    xv: np.ndarray  # the spool opening (V) the card's valve lag makes of the command,
    #   unfiltered: the flow is not linear in it, so the model's rates are filtered after
    sos: np.ndarray  # the filter (second-order sections)
    mode: np.ndarray  # the acting law (0 position, 1 force)
    half: int  # samples a segment's edges lose to the filter

    @property
    def n(self) -> int:
        return self.y.size

    def low(self, x: np.ndarray) -> np.ndarray:
        """``x`` through the signals' own filter."""
        return signal.sosfiltfilt(self.sos, x)


def smooth(record: np.ndarray, dt: float, card: BenchParams) -> Signals:
    """The record's sensed signals, filtered and differentiated."""
    sos = signal.butter(ORDER, CORNER_HZ, fs=1.0 / dt, output="sos")

    def low(x):
        return signal.sosfiltfilt(sos, x)

    def rate(x):
        return np.gradient(x, dt)

    y, pp, pn = (low(record[:, c]) for c in (K.y_meas_m, K.p_p_meas_pa, K.p_n_meas_pa))
    load = record[:, K.load_meas_n]
    u = np.clip(record[:, K.u_v], -card.u_max_v, card.u_max_v)
    v = rate(y)
    return Signals(
        dt,
        y,
        v,
        rate(v),
        pp,
        pn,
        rate(pp),
        rate(pn),
        low(load) if np.isfinite(load).all() else np.full(y.size, np.nan),
        spool(u, dt, card),
        sos,
        record[:, K.mode],
        int(round(EDGE_S / dt)),
    )


def spool(u: np.ndarray, dt: float, card: BenchParams) -> np.ndarray:
    """The spool's opening under the command held each period: the card's second-order
    lag, discretised exactly for a held input (or the command itself without dynamics)."""
    if not card.valve_dynamics:
        return u.copy()
    w, z = card.valve_omega_rad_s, card.valve_damping
    a = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
    b = np.array([[0.0], [w * w]])
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, np.eye(2)[:1], np.zeros((1, 1))), dt)
    _, out, _ = signal.dlsim((ad, bd, cd, dd, dt), u[:, None], x0=np.array([u[0], 0.0]))
    return np.clip(out[:, 0], -card.u_max_v, card.u_max_v)
