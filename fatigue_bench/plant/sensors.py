"""Sensors as a real bench has them: quantised noisy position, noisy pressures, a load cell.

Noise is drawn per cycle from a generator seeded by ``(seed, cycle)`` so that any
cycle can be reproduced on its own (and a campaign resumed bit for bit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..profile.schema import Sensors
from ..spec.layout import Field, Layout
from .model import contact_force
from .params import X_PN, X_PP, X_V, X_Y

#: the sensors' parameters as the compiled code reads them (SensorParams.to_array)
SENSOR_PARAMS = Layout(
    "sensor_params",
    1,
    [
        Field("resolution", "the encoder's step (m)"),
        Field("sigma_y", "the position noise's standard deviation (m)"),
        Field("sigma_p", "the pressure transducers' noise (Pa)"),
        Field("sigma_f", "the load cell's noise (N)"),
        Field("load_cell", "1.0 with a load cell, else 0.0"),
    ],
)
_S = SENSOR_PARAMS.index
SENS_RES, SENS_SIG_Y, SENS_SIG_P, SENS_SIG_F, SENS_LOAD = _S
#: one measurement: what a real bench's sensors give the controller
MEASUREMENT = Layout(
    "measurement",
    1,
    [
        Field("y", "the encoder's position (m)"),
        Field("p_p", "chamber P's pressure (Pa)"),
        Field("p_n", "chamber N's pressure (Pa)"),
        Field("load", "the load cell's force (N), NaN without one"),
    ],
)
M_Y, M_PP, M_PN, M_F = MEASUREMENT.index
N_MEAS = MEASUREMENT.size


@dataclass(frozen=True)
class SensorParams:
    position_resolution_m: float
    position_noise_m: float
    pressure_noise_pa: float
    load_cell_noise_n: float
    load_cell: bool

    @classmethod
    def from_profile(cls, s: Sensors) -> SensorParams:
        return cls(
            s.position_resolution_m,
            s.position_noise_m,
            s.pressure_noise_pa,
            s.load_cell_noise_n,
            s.load_cell,
        )

    def to_array(self) -> np.ndarray:
        return np.array(
            [
                self.position_resolution_m,
                self.position_noise_m,
                self.pressure_noise_pa,
                self.load_cell_noise_n,
                1.0 if self.load_cell else 0.0,
            ]
        )


def noise_generator(seed: int, cycle: int) -> np.random.Generator:
    """The generator of cycle ``cycle``'s sensor noise: standard normal draws, ``N_MEAS``
    a sample in the order of the readings (the cycle kernel draws them one sample at a
    time, compiled; numba's PCG64 gives the very numbers numpy's does)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, cycle])))


def noise_stream(seed: int, cycle: int, n_samples: int) -> np.ndarray:
    """The same draws as an array, shape (n_samples, N_MEAS)."""
    return noise_generator(seed, cycle).standard_normal((n_samples, N_MEAS))


@njit(cache=True, forceinline=True)
def measure(x, p, s, noise_row, out) -> None:
    """Sensor readings of state ``x`` into ``out`` (shape (N_MEAS,)); NaN load without a cell."""
    y = x[X_Y] + s[SENS_SIG_Y] * noise_row[M_Y]
    res = s[SENS_RES]
    out[M_Y] = np.round(y / res) * res if res > 0.0 else y
    out[M_PP] = x[X_PP] + s[SENS_SIG_P] * noise_row[M_PP]
    out[M_PN] = x[X_PN] + s[SENS_SIG_P] * noise_row[M_PN]
    if s[SENS_LOAD] > 0.0:
        out[M_F] = contact_force(x[X_Y], x[X_V], p) + s[SENS_SIG_F] * noise_row[M_F]
    else:
        out[M_F] = np.nan
