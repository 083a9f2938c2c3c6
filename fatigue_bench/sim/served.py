"""The simulated plant as a device serves it, one period at a time.

The emulator (``emulator/server.py``) is the clock and speaks the link; what it runs
between two samples is this: the profile's plant under the command applied, its
sensors with their noise, the specimen's ageing, and the supply's fault when asked for.
The cycle kernel (``kernel.py``) runs the same compiled functions a whole cycle at once.
"""

from __future__ import annotations

import numpy as np

from ..campaign import assembly
from ..plant.integrator import advance
from ..plant.model import contact_force
from ..plant.params import P_KS, P_PS, X_V, X_Y
from ..plant.sensors import N_MEAS, measure, noise_stream
from ..plant.simulate import held_state
from ..profile.schema import Profile

NOISE_BLOCK = 10_000  # samples of sensor noise drawn at a time
#: the noise of a served plant is drawn from (seed, NOISE_STREAM + block), apart from
#: the simulated campaign's (seed, cycle)
NOISE_STREAM = 10_000_000


class ServedPlant:
    def __init__(self, profile: Profile, start_m: float):
        self.bench = assembly.plant_card(profile)
        self.p = self.bench.to_array()
        self.s = assembly.plant_sensors(profile).to_array()
        self.x = held_state(self.bench, start_m)
        self.dt, self.substeps = profile.control.sample_period_s, profile.control.substeps
        self.seed = profile.campaign.seed
        self.specimen = assembly.specimen(profile)
        self._block, self._noise = -1, np.zeros((0, N_MEAS))

    def warm(self) -> None:
        """Load the compiled plant now, not when the first sample is due (on a copy)."""
        x, meas = self.x.copy(), np.zeros(N_MEAS)
        measure(x, self.p, self.s, np.zeros(N_MEAS), meas)
        advance(x, 0.0, self.p.copy(), self.dt, self.substeps)
        contact_force(x[X_Y], x[X_V], self.p)

    def sense(self, k: int, out: np.ndarray) -> None:
        """The sensors at sample ``k`` into ``out`` (y, p_P, p_N, load)."""
        if k // NOISE_BLOCK != self._block:
            self._block = k // NOISE_BLOCK
            self._noise = noise_stream(self.seed, NOISE_STREAM + self._block, NOISE_BLOCK)
        measure(self.x, self.p, self.s, self._noise[k % NOISE_BLOCK], out)

    def step(self, u: float) -> None:
        """One period under the command ``u``, and the specimen's ageing."""
        advance(self.x, u, self.p, self.dt, self.substeps)
        if self.specimen.feel_one(contact_force(self.x[X_Y], self.x[X_V], self.p)):
            self.p[P_KS] = self.specimen.stiffness_n_m

    def drop_supply(self, to_pa: float) -> None:
        self.p[P_PS] = to_pa
